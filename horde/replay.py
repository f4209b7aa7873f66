"""Replay a robot's log through the seed's time-to-stop demon, and say how far to trust it.

    python -m horde.replay LOG.csv [--alpha 0.005 --lam 1.0 --plot ...]   (or: horde-replay)

The log is a CSV (or ``.csv.gz``) in the format of :mod:`horde.logs`: one row per control step
with the time, the measured wheel velocity, the commanded action and, if known, the behaviour's
probability of it, the desired mode and the surface. The command runs the seed's demon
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
line and column, and exits with status 1; nothing is written. Exit status 2 is a usage error
(an unknown option), 3 a diverged demon.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import pandas as pd
import tyro

from horde.logs import (
    PROBABILITY_SOURCES,
    ReplayResult,
    RobotLog,
    empirical_stopping_times,
    learn_stopping_demon,
    read_log,
    stopping_steps,
)
from horde.provenance import (
    REPO_ROOT,
    atomic_write,
    atomic_write_json,
    file_sha256,
    machine_facts,
    run_metadata,
)
from horde.robot.encoding import N_SEED_STATES, STOP
from horde.robot.wheel import LEVEL_EDGES_COUNTS_PER_S

__all__ = [
    "EXIT_DIVERGED",
    "EXIT_INPUT",
    "DivergedError",
    "ReplaySettings",
    "main",
    "replay",
    "run",
    "stretches",
]

EXIT_INPUT = 1
"""exit status of a rejected input (a malformed log, a missing file, a bad setting)"""
EXIT_DIVERGED = 3
"""exit status when the demon diverges"""
INITIAL_WEIGHT = 0.05
"""the weight (1 − α)ⁿ of the initial guess at which the α rule aims"""
DEFAULT_OUTPUT = Path("horde-replay/{log}.json")


class DivergedError(ValueError):
    """The demon's prediction became non-finite or exceeded the log's length in steps."""


@dataclass(frozen=True)
class ReplaySettings:
    """Replay a robot log through the seed's time-to-stop demon (GQ(λ)), with the log's own \
stopping times beside it."""

    log: Annotated[Path, tyro.conf.Positional]
    """the log: a CSV or CSV.gz file in the format of horde.logs"""
    alpha: float = 0.005
    """GQ(λ) step size α (the Fig. 1 default)"""
    eta: float = 0.0
    """GQ(λ) ratio η of w's step size to α (irrelevant at λ = 1)"""
    lam: float = 1.0
    """GQ(λ) trace decay λ (1: a Monte-Carlo average, no bootstrapping through aliased states)"""
    probabilities: Literal["auto", "log", "estimate", "estimate_given_previous"] = "auto"
    """where b(a|s) comes from: log = the log's column; estimate = the log's counts of (s, a); \
estimate_given_previous = counts of (s, previous action, a), for behaviours that hold a command; \
auto = log if every row has one, else estimate"""
    velocity_scale: float = 1.0
    """encoder counts per second per unit of the log's velocity column"""
    stopped_below: float = 0.0
    """|velocity| at or below this (in the log's unit) reads as standing still"""
    level: Literal[0, 1, 2, 3, 4, 5, 6, 7] = 7
    """the velocity level of the state reported (7: full speed)"""
    mode: Literal[0, 1] = 0
    """the desired mode of the state reported (0: STOP, 1: ROTATE)"""
    window: int = 2000
    """steps at the end of each stretch over which the prediction is averaged and its change \
measured (at most half the stretch)"""
    tolerance: float = 0.05
    """converged when the last two windows' mean predictions differ by less than this fraction"""
    min_visits: int = 30
    """warn when a stretch has fewer STOP steps than this in the reported state"""
    output: Path = DEFAULT_OUTPUT
    """the JSON summary to write; {log} stands for the log's name without .csv/.gz; a relative \
path is under the current directory"""
    plot: bool = False
    """also draw the prediction over time against the log's measured stopping times: a PNG \
beside the JSON, drawn from a CSV of the trace written there too"""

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

    def output_path(self) -> Path:
        """``output`` with ``{log}`` filled in, under the current directory if relative."""
        name = self.log.name.removesuffix(".gz").removesuffix(".csv")
        return Path.cwd() / Path(str(self.output).replace("{log}", name))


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


def step_seconds(log: RobotLog) -> float:
    """The log's step in seconds: the median difference of ``time_s``."""
    return float(np.median(np.diff(log.time_s)))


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


def _convergence(
    prediction: np.ndarray,
    visit: np.ndarray,
    start: int,
    last: int,
    settings: ReplaySettings,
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


def longest_run(mask: np.ndarray) -> int:
    """The length of the longest run of True in a 1-D boolean array."""
    padded = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return int((edges[1::2] - edges[::2]).max()) if edges.size else 0


def replay(log: RobotLog, settings: ReplaySettings) -> dict[str, Any]:
    """Learn the demon from ``log`` and measure its stopping times; the summary as a dict.

    Raises:
        DivergedError: the demon diverged (see the module docstring).
    """
    summary, _ = _replay(log, settings)
    return summary


def _replay(log: RobotLog, settings: ReplaySettings) -> tuple[dict[str, Any], pd.DataFrame]:
    """The summary of :func:`replay` and the per-step trace behind ``--plot``."""
    edges = LEVEL_EDGES_COUNTS_PER_S / settings.velocity_scale
    result = _learn(log, settings, edges)
    state = settings.state
    prediction = result.stop_values[:, state]
    step_s = step_seconds(log)
    visit = (result.states == state) & (np.asarray(log.action) == STOP)
    summary = {
        "state": {"level": settings.level, "mode": settings.mode, "index": state},
        "probability_source": result.probability_source,
        "rows": len(log),
        "step_s": round(step_s, 6),
        "criteria": _criteria(settings),
        "stretches": [
            _stretch_summary(log, surface, start, end, prediction, visit, edges, settings)
            for surface, start, end in stretches(log)
        ],
        "states": _state_summaries(log, result, edges, settings),
    }
    k = stopping_steps(log, edges, settings.stopped_below)
    trace = pd.DataFrame(
        {
            "time_s": log.time_s,
            "predicted_steps": np.append(prediction, np.nan),
            "measured_steps": np.where(visit, k, np.nan),
            "surface": [s for s, a, b in stretches(log) for _ in range(a, b)],
        }
    )
    return summary, trace


def _learn(log: RobotLog, settings: ReplaySettings, edges: np.ndarray) -> ReplayResult:
    """:func:`horde.logs.learn_stopping_demon` with the settings; a diverged demon raises
    :class:`DivergedError`."""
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
    return result


def _stretch_summary(
    log: RobotLog,
    surface: str,
    start: int,
    end: int,
    prediction: np.ndarray,
    visit: np.ndarray,
    edges: np.ndarray,
    settings: ReplaySettings,
) -> dict[str, Any]:
    """The prediction at the end of rows ``start:end`` (one surface), the stopping times
    measured in their last half, and the trust criteria (see the module docstring)."""
    step_s = step_seconds(log)
    last = min(end, len(prediction))  # the last row has no update
    first = max(start, last - settings.window)
    measured = empirical_stopping_times(
        log, slice(start + (end - start) // 2, end), edges, settings.stopped_below
    )[settings.state]
    predicted = float(np.mean(prediction[first:last])) if last > first else math.nan
    visits = int(visit[start:end].sum())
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
        "longest_stop_run": longest_run(visit[start:end]),
        "suggested_alpha": suggested_alpha(settings.alpha, visits, longest_run(visit[start:end])),
        **_convergence(prediction, visit, start, last, settings),
    }


def _state_summaries(
    log: RobotLog, result: ReplayResult, edges: np.ndarray, settings: ReplaySettings
) -> list[dict[str, Any]]:
    """Every state's final prediction beside its stopping time measured over the whole log."""
    whole = empirical_stopping_times(log, None, edges, settings.stopped_below)
    return [
        {
            "state": s,
            "level": s // 2,
            "mode": s % 2,
            "final_prediction": round(float(result.stop_values[-1, s]), 4),
            "empirical_steps": _rounded(whole[s].every_visit_mean),
            "visits": whole[s].every_visit_n,
        }
        for s in range(N_SEED_STATES)
    ]


def _criteria(settings: ReplaySettings) -> dict[str, Any]:
    """The trust criteria in words, with the settings' thresholds."""
    return {
        "converged": "the mean prediction over the last W steps of a stretch differs from "
        "the mean over the W steps before by less than tolerance × max(|last mean|, 1), "
        f"W = min(window, half the stretch), and (1 − α)^n ≤ {INITIAL_WEIGHT} for the n "
        "STOP visits to the state in the stretch",
        "tolerance": settings.tolerance,
        "diverged": "some Q(s, STOP) non-finite or beyond the log's length in steps",
        "min_visits": settings.min_visits,
        "suggested_alpha": f"min(1 − {INITIAL_WEIGHT}^(1/n), 1/L) for n STOP visits and "
        f"a longest run of L STOP steps in the state, when (1 − α)^n > {INITIAL_WEIGHT}",
    }


def _fmt(steps: float | None, step_s: float) -> str:
    if steps is None:
        return "–"
    return f"{steps:.2f} ({steps * step_s:.3g} s)"


def report(summary: dict[str, Any], log_name: str) -> tuple[str, list[str]]:
    """The printed table and the warnings (each one line) of a summary."""
    s, step_s = summary["state"], summary["step_s"]
    lines = [
        f"{log_name}: {summary['rows']} steps of {step_s:.4g} s (median); state: level "
        f"{s['level']}, mode {s['mode']}; b(a|s) from {summary['probability_source']}",
        f"{'surface':<12}{'predicted steps':>22}{'measured steps':>22}{'visits':>8}"
        f"{'censored':>9}  converged",
    ]
    warnings = []
    tol = summary["criteria"]["tolerance"]
    for p in summary["stretches"]:
        if p["converged"] is None:
            verdict = f"undetermined ({p['undetermined']})"
            warnings.append(f"{p['surface']}: convergence undetermined: {p['undetermined']}")
        else:
            change = f"{100 * p['relative_change']:.2g}% change over the last {p['window_steps']}"
            verdict = ("yes" if p["converged"] else "NO") + f" ({change})"
        lines.append(
            f"{p['surface']:<12}{_fmt(p['predicted_steps'], step_s):>22}"
            f"{_fmt(p['empirical_steps'], step_s):>22}{p['empirical_visits']:>8}"
            f"{p['censored_visits']:>9}  {verdict}"
        )
        if p["converged"] is False:
            warnings.append(
                f"{p['surface']}: not converged: the last two windows' mean predictions differ "
                f"by {100 * p['relative_change']:.2g}% (criterion < {100 * tol:.2g}%) and the "
                f"stretch's starting value still weighs (1 − α)^n = {p['initial_weight']:.2g} "
                f"(criterion ≤ {INITIAL_WEIGHT:g})"
            )
        if p["too_few_visits"]:
            warnings.append(
                f"{p['surface']}: only {p['stop_visits']} STOP step(s) in the reported state "
                f"(fewer than --min-visits {summary['criteria']['min_visits']}): the prediction "
                "rests on few samples"
            )
        if p["suggested_alpha"] is not None:
            warnings.append(
                f"{p['surface']}: short log for this α: after n = {p['stop_visits']} visits the "
                f"initial guess still weighs (1 − α)^n > {INITIAL_WEIGHT:g}; suggested --alpha "
                f"{p['suggested_alpha']:g} = min(1 − {INITIAL_WEIGHT:g}^(1/n), 1/L), L = "
                f"{p['longest_stop_run']} the longest STOP run in the state"
            )
    lines.append(
        "steps are the log's control steps; seconds are at its median step. Measured: the "
        "log's own STOP segments in the last half of each stretch. Converged: the last two "
        f"windows' mean predictions differ by < {100 * tol:.2g}% and the stretch's starting "
        f"value weighs (1 − α)^n ≤ {INITIAL_WEIGHT:g} after its n visits."
    )
    return "\n".join(lines), warnings


def _plot(trace_path: Path, png: Path, summary: dict[str, Any]) -> None:
    """The prediction over time against the measured stopping times, drawn from the trace CSV."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    trace = pd.read_csv(trace_path)
    step_s = summary["step_s"]
    fig = Figure(figsize=(7.5, 4.3), layout="constrained")
    ax = fig.add_subplot()
    measured = trace.dropna(subset=["measured_steps"])
    ax.scatter(
        measured["time_s"],
        measured["measured_steps"],
        s=6,
        color="tab:gray",
        alpha=0.5,
        label="measured in the log (each STOP step)",
        zorder=1,
    )
    ax.plot(
        trace["time_s"],
        trace["predicted_steps"],
        color="tab:blue",
        lw=1.6,
        label="demon's prediction",
        zorder=3,
    )
    for i, p in enumerate(summary["stretches"]):
        start, end = p["rows"]
        half = trace["time_s"].iloc[start + (end - start) // 2]
        stop = trace["time_s"].iloc[end - 1]
        if p["empirical_steps"] is not None:
            ax.hlines(
                p["empirical_steps"],
                half,
                stop,
                color="tab:orange",
                lw=2.0,
                ls=(0, (4, 2)),
                label="measured mean (last half of each stretch)" if i == 0 else "_nolegend_",
                zorder=4,
            )
        if start > 0:
            ax.axvline(trace["time_s"].iloc[start], color="black", lw=0.8, ls="--")
        ax.annotate(
            p["surface"],
            (trace["time_s"].iloc[start], 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(4, -4),
            textcoords="offset points",
            va="top",
        )
    s = summary["state"]
    ax.set_xlabel("time in the log [s]")
    ax.set_ylabel(f"steps to stop from level {s['level']}, mode {s['mode']} [steps]")
    seconds = ax.secondary_yaxis("right", functions=(lambda k: k * step_s, lambda t: t / step_s))
    seconds.set_ylabel(f"seconds to stop (at {step_s:.3g} s per step)")
    ax.set_ylim(bottom=min(0.0, float(trace["predicted_steps"].min())))
    fig.legend(loc="outside lower center", ncols=3, fontsize="small", frameon=False)
    atomic_write(png, lambda tmp: fig.savefig(tmp, format="png", dpi=150))


def run(settings: ReplaySettings) -> dict[str, Any]:
    """Read the log, replay it, print the table and warnings, and write the outputs.

    Returns the summary written as JSON. Raises what :func:`horde.logs.read_log` raises for a
    malformed log and :class:`DivergedError`; in either case nothing is written.
    """
    log = read_log(settings.log)
    summary, trace = _replay(log, settings)
    table, warnings = report(summary, settings.log.name)
    output = settings.output_path()
    record = {
        **summary,
        "log": {"path": str(settings.log), "sha256": file_sha256(settings.log)},
        "metadata": {**run_metadata(settings, None, root=REPO_ROOT), **machine_facts()},
    }
    written: list[Path] = []
    try:  # all the outputs or none: each file is atomic, and a failure removes the others
        if settings.plot:
            trace_path = output.with_suffix(".trace.csv")
            written.append(
                atomic_write(trace_path, lambda tmp: trace.to_csv(tmp, index=False, na_rep=""))
            )
            png = output.with_suffix(".png")
            _plot(trace_path, png, summary)
            written.append(png)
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


def main(argv: Sequence[str] | None = None, prog: str = "python -m horde.replay") -> int:
    """The command line: parse ``argv``, :func:`run`, and turn a bad input into one line."""
    try:
        settings = tyro.cli(ReplaySettings, args=argv, prog=prog)
        run(settings)
    except DivergedError as error:
        print(f"{prog}: error: {error}", file=sys.stderr)
        return EXIT_DIVERGED
    except (ValueError, OSError) as error:
        message = " ".join(str(error).split())
        print(f"{prog}: error: {message}", file=sys.stderr)
        return EXIT_INPUT
    return 0


def console() -> None:
    """The ``horde-replay`` console script."""
    sys.exit(main(prog="horde-replay"))


if __name__ == "__main__":
    sys.exit(main())
