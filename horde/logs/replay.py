"""Replay a robot's log through the seed's time-to-stop demon, and say how far to trust it.

    python -m horde.logs.replay LOG.csv [--alpha 0.005 --lam 1.0 --plot ...]   (or: horde-replay)

The log is a CSV (or ``.csv.gz``) in the format of :mod:`horde.logs.format`: one row per control
step with the time, the measured wheel velocity, the commanded action and, if known, the
behaviour's probability of it, the desired mode and the surface. The command runs the seed's demon
q = ⟨r = 1, z = 0, γ = 1{v_wheel ≠ 0}, π = STOP⟩ over it with GQ(λ), measures the empirical
stopping times from the log's own STOP segments, and prints both for each stretch of the log on
one surface (the whole log if it has no ``surface`` column), in steps and in seconds. It writes
the same as JSON (with the settings, the horde version and commit, and the SHA-256 of the log)
to ``--output``, by default ``horde-replay/<log name>.json`` under the current directory.

How far to trust the prediction
-------------------------------
* **Convergence.** With W = min(``window``, half the stretch), the demon has converged on a
  stretch when the mean prediction over its last W steps differs from the mean over the W steps
  before by less than ``tolerance`` × max(|last mean|, 1 step), *and* the stretch's n STOP
  visits to the state have brought the weight (1 − α)ⁿ of its starting value (0, or the
  previous stretch's answer) to at most 5 %: a slowly creeping prediction changes little
  between windows without having converged. It is *undetermined* (and
  warned about) when the state gets no STOP visit in those 2W steps: a prediction that nothing
  updates is flat without having converged.
* **Divergence** is an error: if any Q(s, STOP) becomes non-finite or larger in magnitude than
  the log's length T in steps (no stop measured in a log of T steps can take longer), the
  command prints one line and exits with status 3, writing nothing.
* **Too few visits.** A stretch whose reported state gets fewer than ``min_visits`` STOP steps
  draws a warning: the prediction rests on few samples.
* **α for short logs.** With a constant α, each visit moves the estimate a fraction α of the way
  to its sample, so after n visits the initial guess (0) still weighs about (1 − α)ⁿ. When that
  exceeds 5 % the command suggests α = min(1 − 0.05^(1/n), 1/L): the smallest α at which the
  weight falls to 5 %, capped because at λ = 1 the state's trace grows to about L, the longest
  run of STOP steps in it, and α · L ≥ 1 overshoots. A suggestion at or below the α used says
  that the log is too short for this state at any stable α.

Errors
------
Every malformed input (an empty or header-only file, an extra field, a bad or blank value,
time going backwards, an action other than 0/1, a truncated or non-gzip ``.gz``, a directory,
a missing path) prints one line on stderr naming the file and, where there is one, its 1-based
line and column, and exits with status 1; nothing is written. So does ``--plot`` without
matplotlib, which horde installs only with its plot extra (``pip install 'horde[plot]'``).
Exit status 2 is a usage error (an unknown option), 3 a diverged demon.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from horde.encoding import N_SEED_STATES
from horde.logs.demon import (
    PROBABILITY_SOURCES,
    ProbabilitySource,
    ReplayResult,
    empirical_stopping_times,
    learn_stopping_demon,
    stopping_steps,
)
from horde.logs.format import RobotLog, read_log
from horde.logs.plot import draw_trace, new_figure
from horde.provenance import (
    REPO_ROOT,
    atomic_write,
    atomic_write_json,
    file_sha256,
    machine_facts,
    run_metadata,
)
from horde.wheel import LEVEL_EDGES_COUNTS_PER_S, STOP

__all__ = ["DivergedError", "ReplaySettings", "main", "parse_args", "replay", "run", "stretches"]

PROG = "python -m horde.logs.replay"
EXIT_INPUT = 1
"""exit status of a rejected input (a malformed log, a missing file, a bad setting)"""
EXIT_DIVERGED = 3
"""exit status when the demon diverges"""
INITIAL_WEIGHT = 0.05
"""the weight (1 − α)ⁿ of the initial guess at which the α rule aims"""


class DivergedError(ValueError):
    """The demon's prediction became non-finite or exceeded the log's length in steps."""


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
        if self.probabilities not in PROBABILITY_SOURCES:
            raise ValueError(
                f"probabilities must be one of {PROBABILITY_SOURCES}; got {self.probabilities!r}"
            )
        for name in ("alpha", "eta", "lam"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0; got {value!r}")
        if not 0 < self.alpha:
            raise ValueError(f"alpha must be > 0; got {self.alpha!r}")
        if not self.lam <= 1:
            raise ValueError(f"lam must be in [0, 1]; got {self.lam!r}")
        if not (math.isfinite(self.velocity_scale) and self.velocity_scale > 0):
            raise ValueError(f"velocity_scale must be finite and > 0; got {self.velocity_scale!r}")
        if not (isinstance(self.level, int) and 0 <= self.level <= 7):
            raise ValueError(f"level must be an int in 0..7; got {self.level!r}")
        if self.mode not in (0, 1):
            raise ValueError(f"mode must be 0 (STOP) or 1 (ROTATE); got {self.mode!r}")
        if not (isinstance(self.window, int) and self.window >= 1):
            raise ValueError(f"window must be a positive int; got {self.window!r}")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise ValueError(f"tolerance must be finite and > 0; got {self.tolerance!r}")
        if not (isinstance(self.min_visits, int) and self.min_visits >= 0):
            raise ValueError(f"min_visits must be an int >= 0; got {self.min_visits!r}")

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
"""what each field of :class:`ReplaySettings` means: the help of its option"""
CHOICES: dict[str, Sequence[Any]] = {
    "probabilities": PROBABILITY_SOURCES,
    "level": range(8),
    "mode": range(2),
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


def suggested_alpha(
    alpha: float, visits: int, longest_run: int, weight: float = INITIAL_WEIGHT
) -> float | None:
    """min(1 − weight^(1/n), 1/L) when (1 − α)ⁿ > weight (the log is short for α), else None.

    n is the number of STOP visits to the state, L the longest run of consecutive STOP steps
    in it: at λ = 1 the trace of the state grows to about L over such a run, and α · L ≥ 1
    would overshoot.
    """
    if visits < 1 or (1.0 - alpha) ** visits <= weight:
        return None
    return round(min(1.0 - weight ** (1.0 / visits), 1.0 / max(longest_run, 1)), 6)


def _longest_run(mask: np.ndarray) -> int:
    """The length of the longest run of True in a 1-D boolean array."""
    padded = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return int((edges[1::2] - edges[::2]).max()) if edges.size else 0


def replay(log: RobotLog, settings: ReplaySettings) -> dict[str, Any]:
    """Learn the demon from ``log`` and measure its stopping times; the summary as a dict.

    Raises:
        DivergedError: the demon diverged (see the module docstring).
    """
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
    summary = {
        "state": {"level": settings.level, "mode": settings.mode, "index": settings.state},
        "probability_source": result.probability_source,
        "rows": len(log),
        "step_s": round(step_s, 6),
        "stretches": [
            _stretch_summary(log, part, prediction, visit, edges, step_s, settings)
            for part in stretches(log)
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
            "surface": [s for s, a, b in stretches(log) for _ in range(a, b)],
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
    run = _longest_run(visit[start:end])
    return {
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
        **_convergence(prediction, visit, start, last, settings),
    }


def _convergence(
    prediction: np.ndarray, visit: np.ndarray, start: int, last: int, settings: ReplaySettings
) -> dict[str, Any]:
    w = min(settings.window, (last - start) // 2)
    n = int(visit[start:last].sum())
    weight = (1.0 - settings.alpha) ** n if settings.alpha < 1 else 0.0
    out: dict[str, Any] = {
        "converged": None,
        "window_steps": max(w, 0),
        "relative_change": None,
        "initial_weight": round(weight, 6),
        "undetermined": None,
    }
    if w < 1:
        out["undetermined"] = "the stretch has under 2 updates"
    elif not visit[last - 2 * w : last].any():
        # a prediction that nothing updates is flat, not converged
        out["undetermined"] = "no STOP visits to the state in the last two windows"
    else:
        recent = float(np.mean(prediction[last - w : last]))
        before = float(np.mean(prediction[last - 2 * w : last - w]))
        change = abs(recent - before) / max(abs(recent), 1.0)
        out["relative_change"] = round(change, 6)
        out["converged"] = change < settings.tolerance and weight <= INITIAL_WEIGHT
    return out


def _steps(steps: float | None, step_s: float) -> str:
    return "–" if steps is None else f"{steps:.2f} ({steps * step_s:.3g} s)"


def report(summary: dict[str, Any], settings: ReplaySettings) -> tuple[str, list[str]]:
    """The printed table and the warnings (each one line) of a summary."""
    s, step_s = summary["state"], summary["step_s"]
    tol, w0 = 100 * settings.tolerance, INITIAL_WEIGHT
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
            f"{name:<12}{_steps(p['predicted_steps'], step_s):>22}"
            f"{_steps(p['empirical_steps'], step_s):>22}{p['empirical_visits']:>8}"
            f"{p['censored_visits']:>9}  {verdict}"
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


def run(settings: ReplaySettings) -> dict[str, Any]:
    """Read the log, replay it, print the table and warnings, and write the outputs.

    Returns the summary written as JSON. Raises what :func:`horde.logs.format.read_log` raises
    for a malformed log, :class:`DivergedError`, and an ImportError for ``--plot`` without
    matplotlib; in each case nothing is written.
    """
    fig = new_figure() if settings.plot else None  # before the work: a missing extra fails fast
    log = read_log(settings.log)
    summary, trace = _replay(log, settings)
    table, warnings = report(summary, settings)
    name = settings.log.name.removesuffix(".gz").removesuffix(".csv")
    output = Path.cwd() / Path(str(settings.output).replace("{log}", name))
    record = {
        **summary,
        "log": {"path": str(settings.log), "sha256": file_sha256(settings.log)},
        "metadata": {**run_metadata(settings, None, root=REPO_ROOT), **machine_facts()},
    }
    written: list[Path] = []
    try:  # all the outputs or none: each file is atomic, and a failure removes the others
        if fig is not None:
            trace_path = output.with_suffix(".trace.csv")
            written.append(
                atomic_write(trace_path, lambda tmp: trace.to_csv(tmp, index=False, na_rep=""))
            )
            written.append(draw_trace(fig, trace_path, summary, output.with_suffix(".png")))
        written.append(atomic_write_json(output, record))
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
