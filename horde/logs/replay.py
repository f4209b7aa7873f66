r"""Replay a robot's log through the seed's time-to-stop demon, and say how far to trust it.

    python -m horde.logs.replay LOG.csv [--alpha 0.005 --lam 1.0 --plot ...]   (or: horde-replay)

For each stretch of the log (:mod:`horde.logs.format`) on one surface, prints the demon's
prediction beside the stopping times measured from the log's own STOP segments, in steps and
seconds, and writes them as JSON (with the settings, horde's version and commit and the log's
SHA-256) to ``--output``. *Converged*: with W = min(``window``, half the stretch), the mean
predictions over the last W steps and the W before differ by < ``tolerance`` × max(|last
mean|, 1 step) and the n STOP visits to the state leave its starting value a weight (1 − α)ⁿ
≤ 5 %; *undetermined* when no STOP visit updates it in those 2W steps. When (1 − α)ⁿ > 5 % it
suggests α = min(1 − 0.05^(1/n), 1/L), capped because at λ = 1 the state's trace grows to about
L, its longest STOP run, and α · L ≥ 1 overshoots. Fewer than ``min_visits`` visits draw a
warning. A Q(s, STOP) non-finite or beyond the log's length T in steps (no stop in it can take
longer) is a divergence: exit status 3. A malformed input, or ``--plot`` without matplotlib
(``pip install 'horde[plot]'``), is one line on stderr naming file, line and column, and exit
status 1; status 2 is a usage error. Nothing is written on an error.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from horde import provenance
from horde.logs.demon import (
    PROBABILITY_SOURCES,
    ProbabilitySource,
    ReplayResult,
    empirical_stopping_times,
    learn_stopping_demon,
    stopping_steps,
)
from horde.logs.format import RobotLog, read_log
from horde.robot.encoding import N_SEED_STATES
from horde.robot.wheel import LEVEL_EDGES_COUNTS_PER_S, STOP

__all__ = ["DivergedError", "ReplaySettings", "main", "parse_args", "replay", "run", "stretches"]

PROG = "python -m horde.logs.replay"
EXIT_INPUT = 1  # a malformed log, a missing file, a bad setting
EXIT_DIVERGED = 3
INITIAL_WEIGHT = 0.05
"""the weight (1 − α)ⁿ of the initial guess at which the α rule aims"""


class DivergedError(ValueError):
    """The demon's prediction became non-finite or exceeded the log's length in steps."""


def _finite(x: object) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)


RULES: dict[str, tuple[Callable[[Any], bool], str]] = {
    "probabilities": (lambda x: x in PROBABILITY_SOURCES, f"one of {PROBABILITY_SOURCES}"),
    "alpha": (lambda x: _finite(x) and x > 0, "> 0 and finite"),
    "eta": (lambda x: _finite(x) and x >= 0, "a finite number >= 0"),
    "lam": (lambda x: _finite(x) and 0 <= x <= 1, "in [0, 1]"),
    "velocity_scale": (lambda x: _finite(x) and x > 0, "finite and > 0"),
    "level": (lambda x: isinstance(x, int) and 0 <= x <= 7, "an int in 0..7"),
    "mode": (lambda x: x in (0, 1), "0 (STOP) or 1 (ROTATE)"),
    "window": (lambda x: isinstance(x, int) and x >= 1, "a positive int"),
    "tolerance": (lambda x: _finite(x) and x > 0, "finite and > 0"),
    "min_visits": (lambda x: isinstance(x, int) and x >= 0, "an int >= 0"),
}
"""each setting's check, and what a value must be to pass it"""


@dataclass(frozen=True)
class ReplaySettings:
    """Replay a robot log through the seed's time-to-stop demon (GQ(λ)), with the log's own \
stopping times beside it."""

    log: Path
    alpha: float = 0.005
    eta: float = 0.0
    lam: float = 1.0
    probabilities: ProbabilitySource = "auto"
    velocity_scale: float = 1.0
    stopped_below: float = 0.0
    level: int = 7
    mode: int = 0
    window: int = 2000
    tolerance: float = 0.05
    min_visits: int = 30
    output: Path = Path("horde-replay/{log}.json")
    plot: bool = False

    def __post_init__(self) -> None:
        for name, (ok, rule) in RULES.items():
            if not ok(getattr(self, name)):
                raise ValueError(f"{name} must be {rule}; got {getattr(self, name)!r}")

    @property
    def state(self) -> int:
        """The seed's state index 2 · level + mode of the state reported."""
        return 2 * self.level + self.mode


HELP = {
    "log": "the log: a CSV or CSV.gz file in the format of horde.logs.format",
    "alpha": "GQ(λ) step size α (the Fig. 1 default)",
    "eta": "GQ(λ) ratio η of w's step size to α (irrelevant at λ = 1)",
    "lam": "GQ(λ) trace decay λ (1: a Monte-Carlo average, no bootstrapping through aliased "
    "states)",
    "probabilities": "where b(a|s) comes from: log = the log's column; estimate = the log's "
    "counts of (s, a); estimate_given_previous = counts of (s, previous action, a), for "
    "behaviours that hold a command; auto = log if every row has one, else estimate",
    "velocity_scale": "encoder counts per second per unit of the log's velocity column",
    "stopped_below": "|velocity| at or below this (in the log's unit) reads as standing still",
    "level": "the velocity level of the state reported (7: full speed)",
    "mode": "the desired mode of the state reported (0: STOP, 1: ROTATE)",
    "window": "steps at the end of each stretch over which the prediction is averaged and its "
    "change measured (at most half the stretch)",
    "tolerance": "converged when the last two windows' mean predictions differ by less than "
    "this fraction",
    "min_visits": "warn when a stretch has fewer STOP steps than this in the reported state",
    "output": "the JSON summary to write; {log} stands for the log's name without .csv/.gz; a "
    "relative path is under the current directory",
    "plot": "also draw the prediction over time against the log's measured stopping times: a "
    "PNG beside the JSON, drawn from a CSV of the trace written there too (needs matplotlib: "
    "pip install 'horde[plot]')",
}
"""the help of each setting's option"""
CHOICES = {"probabilities": PROBABILITY_SOURCES, "level": range(8), "mode": range(2)}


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
        if isinstance(f.default, bool):
            kind = {"action": argparse.BooleanOptionalAction}
        flag = "--" + f.name.replace("_", "-")
        parser.add_argument(flag, default=f.default, help=HELP[f.name], **kind)
    return ReplaySettings(**vars(parser.parse_args(argv)))


def stretches(log: RobotLog) -> list[tuple[str, int, int]]:
    """(surface, first row, end row) of each run of rows with one surface label."""
    labels = log.surface if log.surface is not None else ("",) * len(log)
    out: list[tuple[str, int, int]] = []
    start = 0
    for i in range(1, len(log) + 1):
        if i == len(log) or labels[i] != labels[start]:
            out.append((labels[start] or "log", start, i))
            start = i
    return out


def _rounded(x: float) -> float | None:
    return None if math.isnan(x) else round(float(x), 4)


def check_divergence(result: ReplayResult, n_rows: int) -> None:
    """Raise :class:`DivergedError` if any Q(s, STOP) is non-finite or exceeds ``n_rows``."""
    values = result.stop_values
    bad = ~np.isfinite(values) | (np.abs(values) > n_rows)
    if bad.any():
        t, s = (int(i[0]) for i in np.nonzero(bad))
        raise DivergedError(
            f"the demon diverged: Q(state {s}, STOP) = {float(values[t, s]):.6g} after update "
            f"{t} (non-finite, or beyond the log's {n_rows} steps, which no stop in it can "
            "take); try a smaller --alpha (e.g. a tenth)"
        )


def suggested_alpha(alpha: float, visits: int, longest_run: int) -> float | None:
    """min(1 − w^(1/n), 1/L) when (1 − α)ⁿ > w = :data:`INITIAL_WEIGHT`, else None: n the STOP
    visits to the state, L the longest run of consecutive STOP steps in it."""
    if visits < 1 or (1.0 - alpha) ** visits <= INITIAL_WEIGHT:
        return None
    return round(min(1.0 - INITIAL_WEIGHT ** (1.0 / visits), 1.0 / max(longest_run, 1)), 6)


def replay(log: RobotLog, settings: ReplaySettings) -> dict[str, Any]:
    """Learn the demon from ``log`` and measure its stopping times: the summary (raises
    :class:`DivergedError`)."""
    return _replay(log, settings)[0]


def _replay(log: RobotLog, settings: ReplaySettings) -> tuple[dict[str, Any], pd.DataFrame]:
    """The summary of :func:`replay` and the per-step trace behind ``--plot``."""
    edges = LEVEL_EDGES_COUNTS_PER_S / settings.velocity_scale
    try:
        result = learn_stopping_demon(
            log,
            settings.alpha,
            settings.eta,
            settings.lam,
            probabilities=settings.probabilities,
            edges=edges,
            stopped_below=settings.stopped_below,
        )
    except FloatingPointError as error:  # GQ(λ) refuses to go on once θ is non-finite
        raise DivergedError(
            f"the demon diverged: {error}; try a smaller --alpha (e.g. a tenth)"
        ) from None
    check_divergence(result, len(log))
    prediction = result.stop_values[:, settings.state]
    step_s = float(np.median(np.diff(log.time_s)))
    visit = (result.states == settings.state) & (np.asarray(log.action) == STOP)
    whole = empirical_stopping_times(log, None, edges, settings.stopped_below)
    parts = stretches(log)
    summary = {
        "state": {"level": settings.level, "mode": settings.mode, "index": settings.state},
        "probability_source": result.probability_source,
        "rows": len(log),
        "step_s": round(step_s, 6),
        "stretches": [
            _stretch_summary(log, part, prediction, visit, edges, step_s, settings)
            for part in parts
        ],
        "states": [  # the demon's final answer: its values after the last update
            {
                "state": s,
                "level": s // 2,
                "mode": s % 2,
                "final_prediction": round(float(result.stop_values[-1, s]), 4),
                "empirical_steps": _rounded(whole[s].every_visit_mean),
                "visits": whole[s].every_visit_n,
            }
            for s in range(N_SEED_STATES)
        ],
    }
    k = stopping_steps(log, edges, settings.stopped_below)
    trace = pd.DataFrame(
        {
            "time_s": log.time_s,
            "predicted_steps": np.append(prediction, np.nan),  # the last row has no update
            "measured_steps": np.where(visit, k, np.nan),
            "surface": [s for s, a, b in parts for _ in range(a, b)],
        }
    )
    return summary, trace


def _stretch_summary(
    log: RobotLog,
    part: tuple[str, int, int],
    prediction: np.ndarray,
    visit: np.ndarray,
    edges: np.ndarray,
    step_s: float,
    settings: ReplaySettings,
) -> dict[str, Any]:
    """The prediction at the end of one surface's rows ``start:end``, the stopping times
    measured in their last half, and the trust criteria (see the module docstring)."""
    surface, start, end = part
    last = min(end, len(prediction))  # the last row has no update
    first = max(start, last - settings.window)
    measured = empirical_stopping_times(
        log, slice(start + (end - start) // 2, end), edges, settings.stopped_below
    )[settings.state]
    predicted = float(np.mean(prediction[first:last])) if last > first else math.nan
    visits = int(visit[start:end].sum())
    edge = np.flatnonzero(np.diff(np.concatenate([[0], visit[start:end], [0]]).astype(np.int8)))
    run = int((edge[1::2] - edge[::2]).max()) if edge.size else 0  # the longest STOP run
    w = min(settings.window, (last - start) // 2)
    n = int(visit[start:last].sum())
    weight = (1.0 - settings.alpha) ** n if settings.alpha < 1 else 0.0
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
        "suggested_alpha": suggested_alpha(settings.alpha, visits, run),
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
    return out


def report(summary: dict[str, Any], settings: ReplaySettings) -> tuple[str, list[str]]:
    """The printed table and the warnings (each one line) of a summary."""
    s, step_s = summary["state"], summary["step_s"]
    tol, w0 = 100 * settings.tolerance, INITIAL_WEIGHT

    def steps(k: float | None) -> str:
        return "–" if k is None else f"{k:.2f} ({k * step_s:.3g} s)"

    lines = [
        f"{settings.log.name}: {summary['rows']} steps of {step_s:.4g} s (median); state: level "
        f"{s['level']}, mode {s['mode']}; b(a|s) from {summary['probability_source']}",
        f"{'surface':<12}{'predicted steps':>22}{'measured steps':>22}{'visits':>8}"
        f"{'censored':>9}  converged",
    ]
    warnings = []
    for p in summary["stretches"]:
        name, n, change = p["surface"], p["stop_visits"], p["relative_change"]
        if p["converged"] is None:
            verdict = f"undetermined ({p['undetermined']})"
            warnings.append(f"{name}: convergence undetermined: {p['undetermined']}")
        else:
            verdict = "yes" if p["converged"] else "NO"
            verdict += f" ({100 * change:.2g}% change over the last {p['window_steps']})"
        lines.append(
            f"{name:<12}{steps(p['predicted_steps']):>22}{steps(p['empirical_steps']):>22}"
            f"{p['empirical_visits']:>8}{p['censored_visits']:>9}  {verdict}"
        )
        if p["converged"] is False:
            warnings.append(
                f"{name}: not converged: the last two windows' mean predictions differ by "
                f"{100 * change:.2g}% (criterion < {tol:.2g}%) and the stretch's starting value "
                f"still weighs (1 − α)^n = {p['initial_weight']:.2g} (criterion ≤ {w0:g})"
            )
        if p["too_few_visits"]:
            warnings.append(
                f"{name}: only {n} STOP step(s) in the reported state (fewer than --min-visits "
                f"{settings.min_visits}): the prediction rests on few samples"
            )
        if p["suggested_alpha"] is not None:
            warnings.append(
                f"{name}: short log for this α: after n = {n} visits the initial guess still "
                f"weighs (1 − α)^n > {w0:g}; suggested --alpha {p['suggested_alpha']:g} = "
                f"min(1 − {w0:g}^(1/n), 1/L), L = {p['longest_stop_run']} the longest STOP run"
            )
    lines.append(
        "steps are the log's control steps; seconds are at its median step. Measured: the "
        "log's own STOP segments in the last half of each stretch. Converged: the last two "
        f"windows' mean predictions differ by < {tol:.2g}% and the stretch's starting value "
        f"weighs (1 − α)^n ≤ {w0:g} after its n visits."
    )
    return "\n".join(lines), warnings


def new_figure() -> Any:
    """An empty matplotlib figure (imported only here); without it, an ImportError naming the
    plot extra."""
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise ImportError(
            "--plot draws with matplotlib, which is not installed: pip install 'horde[plot]'"
        ) from None
    return Figure(figsize=(7.5, 4.3), layout="constrained")


def draw_trace(fig: Any, trace_path: Path, summary: dict[str, Any], png: Path) -> Path:
    """Draw the trace CSV at ``trace_path`` and the summary's measured means of each stretch on
    ``fig``, and save it as ``png``, atomically."""
    trace = pd.read_csv(trace_path)
    time_s, step_s = trace["time_s"], summary["step_s"]
    ax = fig.add_subplot()
    measured = trace.dropna(subset=["measured_steps"])
    label = "measured in the log (each STOP step)"
    x, y = measured["time_s"], measured["measured_steps"]
    ax.scatter(x, y, s=6, color="tab:gray", alpha=0.5, label=label, zorder=1)
    label = "demon's prediction"
    ax.plot(time_s, trace["predicted_steps"], color="tab:blue", lw=1.6, zorder=3, label=label)
    mean_style = {"color": "tab:orange", "lw": 2.0, "ls": (0, (4, 2)), "zorder": 4}
    name_style = {"xycoords": ("data", "axes fraction"), "textcoords": "offset points"}
    for i, p in enumerate(summary["stretches"]):
        start, end = p["rows"]
        if p["empirical_steps"] is not None:
            label = "measured mean (last half of each stretch)" if i == 0 else "_nolegend_"
            half, last = time_s.iloc[start + (end - start) // 2], time_s.iloc[end - 1]
            ax.hlines(p["empirical_steps"], half, last, label=label, **mean_style)
        if start > 0:
            ax.axvline(time_s.iloc[start], color="black", lw=0.8, ls="--")
        at = (time_s.iloc[start], 1.0)
        ax.annotate(p["surface"], at, xytext=(4, -4), va="top", **name_style)
    s = summary["state"]
    ax.set_xlabel("time in the log [s]")
    ax.set_ylabel(f"steps to stop from level {s['level']}, mode {s['mode']} [steps]")
    seconds = ax.secondary_yaxis("right", functions=(lambda k: k * step_s, lambda t: t / step_s))
    seconds.set_ylabel(f"seconds to stop (at {step_s:.3g} s per step)")
    ax.set_ylim(bottom=min(0.0, float(trace["predicted_steps"].min())))
    fig.legend(loc="outside lower center", ncols=3, fontsize="small", frameon=False)
    return provenance.atomic_write(png, lambda tmp: fig.savefig(tmp, format="png", dpi=150))


def run(settings: ReplaySettings) -> dict[str, Any]:
    """Read the log, replay it, print the table and warnings, and write the outputs: the summary
    written as JSON. Raises what :func:`horde.logs.format.read_log` raises,
    :class:`DivergedError`, or an ImportError for ``--plot`` without matplotlib, and then writes
    nothing."""
    fig = new_figure() if settings.plot else None  # before the work: a missing extra fails fast
    log = read_log(settings.log)
    summary, trace = _replay(log, settings)
    table, warnings = report(summary, settings)
    name = settings.log.name.removesuffix(".gz").removesuffix(".csv")
    output = Path.cwd() / Path(str(settings.output).replace("{log}", name))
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
                    trace_path, lambda tmp: trace.to_csv(tmp, index=False, na_rep="")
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
