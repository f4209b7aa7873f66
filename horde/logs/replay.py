r"""Replay a robot's log through the seed's time-to-stop demon, and say how far to trust it.

    python -m horde.logs.replay LOG.csv [--alpha auto --lam 1.0 --trace retrace --plot ...]
    (or: horde-replay)

The demon is GQ(λ) whose trace decays by λ κ_t: by default (``--trace retrace``) Retrace's
κ_t = min(1, ρ_t) = 1{a_t = STOP} (the target π = STOP is deterministic), so b(a|s) is not
needed; ``--trace importance`` is κ_t = ρ_t = π/b (GQ(λ) as in the seed). ``--alpha auto``
(the default) is min(0.005, 1/E), E the log's largest trace, so that no update overshoots
(:mod:`horde.logs.stepsize`); the α used and E are printed and written to the JSON.

For each stretch of the log (:mod:`horde.logs.format`) on one surface, prints the demon's
prediction beside the stopping times measured from the log's own STOP segments, in steps and
seconds, and writes them as JSON (with the settings, horde's version and commit and the log's
SHA-256) to ``--output``. *Agrees*: the prediction (the mean over the last W steps, the
window below) is within ``agreement`` of the measured time and every prediction of that window
lies in [0, the longest stop measured in the log]; otherwise the first criterion that fails is
the reason given. *Converged*: with W = min(``window``, half the stretch), the mean
predictions over the last W steps and the W before differ by < ``tolerance`` × max(|last
mean|, 1 step) and the n STOP visits to the state leave its starting value a weight (1 − α)ⁿ
≤ 5 %; *undetermined* when no STOP visit updates it in those 2W steps. When (1 − α)ⁿ > 5 % it
suggests α = min(1 − 0.05^(1/n), 1/L) (:func:`horde.logs.advice.suggested_alpha`), capped
because at λ = 1 the trace grows to L, the larger of the state's longest STOP run and the
log's largest trace E, and α · L > 1 overshoots. Fewer than ``min_visits`` visits draw a
warning. A Q(s, STOP) non-finite or beyond the log's length T in steps (no stop in it can take
longer) is a divergence: exit status 3, with its likely cause and fix
(:func:`horde.logs.stepsize.divergence_cause`). Without b(a|s) on every row, b is estimated
from the log's counts of (state, previous action, action), as a note on stderr says (only
``--trace importance`` learns with it). The velocity levels (:mod:`horde.logs.levels`) are
printed in the log's unit with their steps. A malformed input, or ``--plot`` without
matplotlib (``pip install 'horde[plot]'``), is one line on stderr naming file, line and
column, and exit status 1; status 2 is a usage error. Nothing is written on an error.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from horde import provenance
from horde.logs.advice import (
    INITIAL_WEIGHT,
    DivergedError,
    agreement,
    check_divergence,
    suggested_alpha,
)
from horde.logs.critterbot import critterbot_wheel_log, is_critterbot_log, read_critterbot_log
from horde.logs.demon import (
    PROBABILITY_SOURCES,
    TRACES,
    ProbabilitySource,
    StopSteps,
    TraceKind,
    behaviour_probabilities,
    learn_stopping_demon,
    seed_states,
)
from horde.logs.format import RobotLog, read_log
from horde.logs.help import HELP
from horde.logs.levels import (
    check_edges,
    level_counts,
    level_edges,
    level_warnings,
    parse_edges,
)
from horde.logs.plot import draw_trace, new_figure
from horde.logs.stepsize import divergence_cause, resolve_alpha
from horde.logs.table import report
from horde.robot.encoding import N_SEED_STATES
from horde.robot.wheel import STOP

__all__ = [
    "DivergedError",
    "ReplaySettings",
    "check_divergence",
    "main",
    "parse_args",
    "replay",
    "run",
    "stretches",
    "suggested_alpha",
]

PROG = "python -m horde.logs.replay"
EXIT_INPUT = 1  # a malformed log, a missing file, a bad setting
EXIT_DIVERGED = 3


def _finite(x: object) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


RULES: dict[str, tuple[Callable[[Any], bool], str]] = {
    "probabilities": (lambda x: x in PROBABILITY_SOURCES, f"one of {PROBABILITY_SOURCES}"),
    "alpha": (lambda x: x == "auto" or (_finite(x) and x > 0), "'auto' or > 0 and finite"),
    "trace": (lambda x: x in TRACES, f"one of {TRACES}"),
    "eta": (lambda x: _finite(x) and x >= 0, "a finite number >= 0"),
    "lam": (lambda x: _finite(x) and 0 <= x <= 1, "in [0, 1]"),
    "velocity_scale": (lambda x: _finite(x) and x > 0, "finite and > 0"),
    "level_edges": (check_edges, "None or 6 finite positive increasing speeds"),
    "level": (lambda x: isinstance(x, int) and 0 <= x <= 7, "an int in 0..7"),
    "wheel": (lambda x: x in (0, 1, 2), "0, 1 or 2"),
    "mode": (lambda x: x in (0, 1), "0 (STOP) or 1 (ROTATE)"),
    "window": (lambda x: isinstance(x, int) and x >= 1, "a positive int"),
    "tolerance": (lambda x: _finite(x) and x > 0, "finite and > 0"),
    "agreement": (lambda x: _finite(x) and x > 0, "finite and > 0"),
    "min_visits": (lambda x: isinstance(x, int) and x >= 0, "an int >= 0"),
}
"""each setting's check, and what a value must be to pass it"""


@dataclass(frozen=True)
class ReplaySettings:
    """Replay a robot log through the seed's time-to-stop demon (GQ(λ)), with the log's own \
stopping times beside it."""

    log: Path
    alpha: float | str = "auto"
    eta: float = 0.0
    lam: float = 1.0
    trace: TraceKind = "retrace"
    probabilities: ProbabilitySource = "auto"
    velocity_scale: float = 1.0
    level_edges: tuple[float, ...] | None = None
    wheel: int = 0
    stopped_below: float = 0.0
    level: int = 7
    mode: int = 0
    window: int = 2000
    tolerance: float = 0.05
    agreement: float = 0.10
    min_visits: int = 30
    output: Path = Path("horde-replay/{log}.json")
    plot: bool = False

    def __post_init__(self) -> None:
        for name, (ok, rule) in RULES.items():
            if not ok(getattr(self, name)):
                raise ValueError(f"{name} must be {rule}; got {getattr(self, name)!r}")
        if self.level_edges is not None and self.velocity_scale != 1.0:
            raise ValueError("give level_edges (in the log's unit) or velocity_scale, not both")

    @property
    def edges(self) -> np.ndarray:
        """The level edges in the log's unit (:func:`horde.logs.levels.level_edges`)."""
        return level_edges(self.velocity_scale, self.level_edges)

    @property
    def state(self) -> int:
        """The seed's state index 2 · level + mode of the state reported."""
        return 2 * self.level + self.mode


CHOICES = {
    "probabilities": PROBABILITY_SOURCES,
    "trace": TRACES,
    "level": range(8),
    "mode": range(2),
    "wheel": range(3),
}


def parse_args(argv: Sequence[str] | None = None, prog: str = PROG) -> ReplaySettings:
    """The settings from the command line (``--help`` lists every option, its allowed values
    and its default); a malformed option exits with status 2, as argparse does."""
    parser = argparse.ArgumentParser(
        prog=prog,
        description=ReplaySettings.__doc__,
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("log", type=Path, help=HELP["log"])
    for f in dataclasses.fields(ReplaySettings)[1:]:
        kind: dict[str, Any] = {"type": type(f.default), "choices": CHOICES.get(f.name)}
        if f.name == "alpha":
            kind = {"type": alpha_arg, "metavar": "{auto,ALPHA}"}
        elif f.name == "level_edges":
            kind = {"type": parse_edges, "metavar": "E1,...,E6"}
        elif f.name == "output":
            kind = {"type": output_path}
        elif isinstance(f.default, bool):
            kind = {"action": argparse.BooleanOptionalAction}
        flag = "--" + f.name.replace("_", "-")
        parser.add_argument(flag, default=f.default, help=HELP[f.name], **kind)
    return ReplaySettings(**vars(parser.parse_args(argv)))


def alpha_arg(text: str) -> float | str:
    """``--alpha``: ``auto`` or a number."""
    if text == "auto":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'auto' or a number; got {text!r}") from None


def output_path(text: str) -> Path:
    """``--output``: a path ending in a separator (``DIR/``) is the folder of ``{log}.json``."""
    path = Path(text)
    return path / "{log}.json" if text.endswith(("/", os.sep)) else path


def stretches(log: RobotLog) -> list[tuple[str, int, int]]:
    """(surface, first row, end row) of each run of rows with one surface label: ``log`` for
    the whole of a log without surfaces, ``(no surface)`` for a run of blank labels."""
    if log.surface is None:
        return [("log", 0, len(log))]
    labels = np.asarray(log.surface, dtype=object)
    ends = [*(np.flatnonzero(labels[1:] != labels[:-1]) + 1).tolist(), len(log)]
    out: list[tuple[str, int, int]] = []
    start = 0
    for i in ends:
        out.append((labels[start].strip() or "(no surface)", start, i))
        start = i
    return out


def _rounded(x: float) -> float | None:
    return None if math.isnan(x) else round(float(x), 4)


def replay(log: RobotLog, settings: ReplaySettings) -> dict[str, Any]:
    """Learn the demon from ``log`` and measure its stopping times: the summary (raises
    :class:`DivergedError`)."""
    return _replay(log, settings)[0]


def _replay(
    log: RobotLog, settings: ReplaySettings
) -> tuple[dict[str, Any], Callable[[], pd.DataFrame], ReplaySettings]:
    """The summary of :func:`replay`, a function that builds the per-step trace behind
    ``--plot``, and the settings with ``alpha`` resolved (:func:`resolve_alpha`)."""
    settings, alpha_info = resolve_alpha(log, settings)
    edges, alpha = settings.edges, float(settings.alpha)
    try:
        result = learn_stopping_demon(
            log,
            alpha,
            settings.eta,
            settings.lam,
            probabilities=settings.probabilities,
            edges=edges,
            stopped_below=settings.stopped_below,
            record=[settings.state],  # a long log's result stays small
            trace=settings.trace,
        )
    except FloatingPointError as error:  # GQ(λ) refuses to go on once θ is non-finite
        states = seed_states(log, edges, settings.stopped_below)
        b, source = behaviour_probabilities(log, states, settings.probabilities)
        advice = divergence_cause(log, b, source, alpha_info)
        raise DivergedError(f"the demon diverged: {error}; {advice}") from None
    b, source = result.behaviour_probability, result.probability_source
    check_divergence(result, len(log), divergence_cause(log, b, source, alpha_info))
    prediction = result.stop_values[:, 0]
    final = result.final_stop_values
    assert final is not None
    step_s = float(np.median(np.diff(log.time_s)))
    visit = (result.states == settings.state) & (np.asarray(log.action) == STOP)
    stops = StopSteps.of(log, edges, settings.stopped_below)
    whole, k = stops.times(), stops.k
    longest = float(np.nanmax(k)) if np.isfinite(k).any() else None  # the log's longest stop
    parts, bound = stretches(log), alpha_info["largest_trace"]
    summary = {
        "state": {"level": settings.level, "mode": settings.mode, "index": settings.state},
        "probability_source": result.probability_source,
        "trace": settings.trace,
        "alpha": alpha_info,
        "rows": len(log),
        "step_s": round(step_s, 6),
        "levels": {
            "edges": [float(e) for e in edges],
            "steps": level_counts(log, edges, settings.stopped_below),
        },
        "stretches": [
            _stretch_summary(log, p, prediction, visit, stops, step_s, longest, settings, bound)
            for p in parts
        ],
        "states": [  # the demon's final answer: its values after the last update
            {
                "state": s,
                "level": s // 2,
                "mode": s % 2,
                "final_prediction": round(float(final[s]), 4),
                "empirical_steps": _rounded(whole[s].every_visit_mean),
                "visits": whole[s].every_visit_n,
            }
            for s in range(N_SEED_STATES)
        ],
    }

    def trace() -> pd.DataFrame:  # built only for --plot: a long log's would be large
        names = np.array([name for name, _, _ in parts], dtype=object)
        return pd.DataFrame(
            {
                "time_s": log.time_s,
                "predicted_steps": np.append(prediction, np.nan),  # the last row: no update
                "measured_steps": np.where(visit, k, np.nan),
                "surface": np.repeat(names, [b - a for _, a, b in parts]),
            }
        )

    return summary, trace, settings


def _stretch_summary(
    log: RobotLog,
    part: tuple[str, int, int],
    prediction: np.ndarray,
    visit: np.ndarray,
    stops: StopSteps,
    step_s: float,
    longest: float | None,
    settings: ReplaySettings,
    largest_trace: float = 0.0,
) -> dict[str, Any]:
    """The prediction at the end of one surface's rows ``start:end`` (its mean over the last W
    rows, the window the convergence test measures), the stopping times measured in their last
    half, and the trust criteria (see the module docstring); ``longest`` is the longest stop
    measured anywhere in the log (None: none); a suggested α is capped at 1/L, L the larger of
    the stretch's longest STOP run and the log's ``largest_trace`` (so that α · trace ≤ 1,
    :mod:`horde.logs.stepsize`)."""
    surface, start, end = part
    last = min(end, len(prediction))  # the last row has no update
    w = min(settings.window, (last - start) // 2)
    first = max(start, last - max(w, 1))
    measured = stops.times(slice(start + (end - start) // 2, end))[settings.state]
    predicted = float(np.mean(prediction[first:last])) if last > first else math.nan
    visits = int(visit[start:end].sum())
    edge = np.flatnonzero(np.diff(np.concatenate([[0], visit[start:end], [0]]).astype(np.int8)))
    run = int((edge[1::2] - edge[::2]).max()) if edge.size else 0  # the longest STOP run
    n = int(visit[start:last].sum())
    alpha = float(settings.alpha)
    weight = (1.0 - alpha) ** n if alpha < 1 else 0.0
    out = {
        "surface": surface,
        "rows": [start, end],
        "seconds": round(float(log.time_s[end - 1] - log.time_s[start]), 4),
        "predicted_steps": _rounded(predicted),
        "predicted_s": _rounded(predicted * step_s),
        "empirical_steps": _rounded(measured.every_visit_mean),
        "empirical_s": _rounded(measured.every_visit_mean * step_s),
        "empirical_visits": measured.every_visit_n,
        "censored_visits": measured.censored_n,
        "segment_start_steps": _rounded(measured.segment_start_mean),
        "segment_starts": measured.segment_start_n,
        "stop_visits": visits,
        "too_few_visits": visits < settings.min_visits,
        "longest_stop_run": run,
        "alpha_cap_length": (cap := max(run, math.ceil(largest_trace))),
        "suggested_alpha": suggested_alpha(alpha, visits, cap),
        "converged": None,
        "window_steps": max(w, 0),
        "relative_change": None,
        "initial_weight": round(weight, 6),
        "undetermined": None,
    }
    if w < 1:
        out["undetermined"] = "the stretch has under 2 updates"
    elif not visit[last - 2 * w : last].any():  # what nothing updates is flat, not converged
        out["undetermined"] = "no STOP visits to the state in the last two windows"
    else:
        recent = float(np.mean(prediction[last - w : last]))
        before = float(np.mean(prediction[last - 2 * w : last - w]))
        change = abs(recent - before) / max(abs(recent), 1.0)
        out["relative_change"] = round(change, 6)
        out["converged"] = change < settings.tolerance and weight <= INITIAL_WEIGHT
    out.update(agreement(out, prediction[first:last], longest, settings.agreement))
    return out


def read_replay_log(path: Path, wheel: int = 0) -> RobotLog:
    """The log at ``path``: a Critterbot log's ``wheel`` (by its name, .crtrlog[.gz]:
    :func:`horde.logs.critterbot.critterbot_wheel_log`), else :func:`read_log`."""
    if is_critterbot_log(path):
        return critterbot_wheel_log(read_critterbot_log(path), wheel)
    return read_log(path)


def run(settings: ReplaySettings) -> dict[str, Any]:
    """Read the log, replay it, print the table and warnings, and write the outputs: the summary
    written as JSON. Raises what :func:`horde.logs.format.read_log` raises,
    :class:`DivergedError`, or an ImportError for ``--plot`` without matplotlib, and then writes
    nothing."""
    fig = new_figure() if settings.plot else None  # before the work: a missing extra fails fast
    log = read_replay_log(settings.log, settings.wheel)
    if settings.probabilities == "auto" and not log.has_probabilities:
        used = (
            "the learning uses it (--trace importance)"
            if settings.trace == "importance"
            else "the learning does not need it (--trace retrace)"
        )
        print(
            "note: the log has no behaviour_probability on every row: b(a|s) is estimated from "
            "its counts of (state, previous action, action) (--probabilities "
            f"estimate_given_previous); {used}",
            file=sys.stderr,
        )
    summary, trace, resolved = _replay(log, settings)
    a = summary["alpha"]
    if a["given"] == "auto":
        print(
            f"note: --alpha auto: α = {a['value']:g} (the largest trace over a STOP run is "
            f"{a['largest_trace']:g}; α times it: {a['alpha_times_largest_trace']:g} ≤ 1)",
            file=sys.stderr,
        )
    table, warnings = report(summary, resolved)
    level, mode = settings.level, settings.mode
    warnings[:0] = level_warnings(log, settings.edges, level, mode, settings.velocity_scale)
    name = settings.log.name.removesuffix(".gz").removesuffix(".csv").removesuffix(".crtrlog")
    if is_critterbot_log(settings.log):
        name += f"-wheel{settings.wheel}"
    output = Path.cwd() / Path(str(settings.output).replace("{log}", name))
    if output.is_dir():  # an existing folder holds the JSON
        output = output / f"{name}.json"
    record = {
        **summary,
        "log": {"path": str(settings.log), "sha256": provenance.file_sha256(settings.log)},
        "metadata": {
            **provenance.run_metadata(settings, None, root=provenance.REPO_ROOT),
            **provenance.machine_facts(),
        },
    }
    written: list[Path] = []
    try:  # all the outputs or none: each file is atomic, and a failure removes the others
        if fig is not None:
            trace_path = output.with_suffix(".trace.csv")
            written.append(
                provenance.atomic_write(
                    trace_path, lambda tmp: trace().to_csv(tmp, index=False, na_rep="")
                )
            )
            written.append(draw_trace(fig, trace_path, summary, output.with_suffix(".png")))
        written.append(provenance.atomic_write_json(output, record))
    except BaseException:
        for path in written:
            path.unlink(missing_ok=True)
        raise
    print(table)
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    for path in written:
        print(f"wrote {path}")
    return record


def main(argv: Sequence[str] | None = None, prog: str = PROG) -> int:
    """The command line: parse ``argv``, :func:`run`, and turn a bad input into one line."""
    try:
        run(parse_args(argv, prog))
        sys.stdout.flush()  # a closed pipe fails here, not at exit
    except BrokenPipeError:  # the reader of stdout left (--help | head): stop without a word
        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_INPUT
    except DivergedError as error:
        print(f"{prog}: error: {error}", file=sys.stderr)
        return EXIT_DIVERGED
    except (ValueError, OSError, ImportError) as error:
        message = " ".join(str(error).split())
        print(f"{prog}: error: {message}", file=sys.stderr)
        return EXIT_INPUT
    return 0


def console() -> None:
    """The ``horde-replay`` console script."""
    sys.exit(main(prog="horde-replay"))


if __name__ == "__main__":
    sys.exit(main())
