"""Fig. 1's settings, analysis, runs and files (:mod:`experiments.fig1` says what is measured)."""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from experiments.common.convergence import converged_at
from experiments.common.files import predictions_frame, sampled_steps, write_run_outputs
from experiments.common.settings import (
    BEHAVIOUR_EPSILON,
    DemonSettings,
    Phase,
    TaskSettings,
    WheelSettings,
    check_in,
    check_positive_int,
    settings_record,
)
from experiments.common.simulated_log import record_to_log
from experiments.common.stats import t_half_width, t_quantile
from experiments.common.stream import StreamRecord, record_stream
from experiments.paths import DATA_DIR
from horde.logs import RobotLog, empirical_stopping_times, write_log
from horde.progress import progress
from horde.robot.behaviours import TaskQLearning
from horde.robot.encoding import FIG1_LEVEL, FIG1_MODE, FIG1_STATE, N_SEED_STATES, STOP, state_label
from horde.robot.truth import empirical_stopping_steps, visit_means
from horde.robot.wheel import LEVEL_EDGES_COUNTS_PER_S, SURFACES, WheelParams, WheelState

__all__ = ["AGREEMENT", "VALUES_FORMAT", "Fig1Settings", "PhaseResult", "main", "phase_result",
           "plotted_state_truth", "run_ablation", "run_alone", "run_fig1"]  # fmt: skip

#: Relative agreement the issue asks for between prediction and truth.
AGREEMENT = 0.05
#: Float format of the per-step value file: 5 significant digits keep data/fig1 small.
VALUES_FORMAT = "%.5g"


@dataclass(frozen=True)
class Fig1Settings:
    """Fig. 1: the time-to-stop demon on wood, then suspended; every surface for the table."""

    seed: int = 0
    """seed of the whole run (split into the robots' wheel, behaviour and action streams)"""
    n_seeds: int = 30
    """robots run at once, each its own seed stream (≥ 2: every interval is over the robots)"""
    alpha: float = 0.005
    """GQ(λ) step size α: small, because online accumulating traces bias the estimate of an
    aliased state visited n times in a row by about −α n²/2 steps (n ≈ 9 on suspended)"""
    eta: float = 0.0
    """GQ(λ) η; with λ = 1 the gradient-correction term γ(1 − λ)(wᵀe)φ̄ vanishes, so η is moot"""
    lam: float = 1.0
    """GQ(λ) λ = 1: a Monte-Carlo average, no bootstrapping through aliased states"""
    epsilon: float = BEHAVIOUR_EPSILON
    """the behaviour's exploration ε: STOP is greedy where the plotted state is visited; more
    exploration interrupts STOP runs and bootstraps them from the poorly known ROTATE-mode
    values"""
    behaviour_step_size: float = 0.5
    """the task Q-learner's step size"""
    wood_steps: int = 40_000
    """control steps on wood (10 Hz) from θ = 0 (convergence "from scratch"), before the robot
    is suspended"""
    suspended_steps: int = 20_000
    """control steps suspended (convergence "after the change")"""
    other_surface_steps: int = 60_000
    """control steps for each other surface of the model, run alone from θ = 0"""
    window_steps: int = 2_000
    """the convergence criterion's window, and the span over which the converged prediction
    (and its empirical truth) is averaged (the phase's last window)"""
    tolerance: float = 0.005
    """the convergence criterion's relative change between consecutive windows"""
    encoder_noise: float = 0.0
    """relative encoder noise of the simulated wheel"""
    record_every: int = 100
    """steps between rows of predictions.csv"""
    snapshot_every: int = 1_000
    """steps between rows of values.csv"""
    ablation: tuple[tuple[float, float, float], ...] = (
        (0.05, 1.0, 0.01),
        (0.02, 1.0, 0.01),
        (0.005, 1.0, 0.05),
        (0.005, 0.9, 0.01),
        (0.005, 1.0, 0.0),
    )
    """(α, λ, ε) run on suspended alone, to show why the defaults were chosen (empty: none)"""
    ablation_seeds: int = 10
    """robots per ablation run (≥ 2)"""
    ablation_steps: int = 20_000
    """control steps per ablation run"""
    out_dir: Path = DATA_DIR / "fig1"
    """where the data files are written"""

    def __post_init__(self) -> None:
        for name in ("n_seeds", "wood_steps", "suspended_steps", "other_surface_steps",
                     "window_steps", "record_every", "snapshot_every", "ablation_seeds",
                     "ablation_steps"):  # fmt: skip
            check_positive_int(name, getattr(self, name))
        for name in ("n_seeds", "ablation_seeds"):
            if (n := getattr(self, name)) < 2:
                raise ValueError(f"{name} must be >= 2 for a 95% band; got {n}")
        self.demon()  # checks α, η and λ
        check_in("epsilon", self.epsilon, "[0, 1]")
        check_in("tolerance", self.tolerance, "(0, 1)")
        for name in ("wood_steps", "suspended_steps", "other_surface_steps", "ablation_steps"):
            if (steps := getattr(self, name)) < 3 * self.window_steps:
                raise ValueError(f"{name} must be >= 3 * window_steps = {3 * self.window_steps} "
                                 f"(the criterion's windows); got {steps}")  # fmt: skip
        for alpha, lam, eps in self.ablation:  # each entry checked as the settings it runs
            replace(self, alpha=alpha, lam=lam, epsilon=eps, ablation=())

    def demon(self) -> DemonSettings:
        return DemonSettings(alpha=self.alpha, eta=self.eta, lam=self.lam)

    def wheel(self) -> WheelSettings:
        return WheelSettings(encoder_noise=self.encoder_noise)

    def task(self) -> TaskSettings:
        return TaskSettings()

    def phases(self) -> list[Phase]:
        return [Phase("wood", self.wood_steps), Phase("suspended", self.suspended_steps)]

    def behaviour(self) -> TaskQLearning:
        return TaskQLearning(step_size=self.behaviour_step_size, epsilon=self.epsilon)


def plotted_state_truth(
    rec: StreamRecord, surface: str, start: int, end: int, settings: Fig1Settings
) -> tuple[np.ndarray, np.ndarray, dict[int, int]]:
    """Per robot: the mean true stopping steps over its visits to the plotted state in
    [start, end) at which it took STOP, and the number of those visits; and over all robots,
    how many visits had each number of steps left.

    Each visit's wheel is restored in the simulator and STOP is held until the reading is 0.
    """
    sl = slice(start, end)
    hit = (rec.level[sl] == FIG1_LEVEL) & (rec.mode[sl] == FIG1_MODE) & (rec.action[sl] == STOP)
    t_idx, robot = np.nonzero(hit)
    before = rec.before(sl)
    batch_size = rec.level.shape[1]
    if t_idx.shape[0] == 0:
        return np.full(batch_size, np.nan), np.zeros(batch_size, dtype=np.int64), {}
    measured = empirical_stopping_steps(
        surface,
        WheelState(*(f[t_idx, robot] for f in before)),
        n_seeds=t_idx.shape[0],
        noise=settings.encoder_noise,
        control_period=settings.wheel().control_period_s,
        seed=settings.seed,
    )
    steps = np.asarray(measured.counts, dtype=np.float64)
    means, n = visit_means(steps, robot, batch_size)
    values, counts = np.unique(steps.astype(np.int64), return_counts=True)
    histogram = {int(v): int(c) for v, c in zip(values, counts, strict=True)}
    return means, n, histogram


@dataclass(frozen=True)
class PhaseResult:
    """One surface's converged prediction and truths, per robot and summarised."""

    surface: str
    start: int
    end: int
    converged_step: int | None
    predicted: np.ndarray
    empirical: np.ndarray
    visits: np.ndarray
    full_speed_steps: float
    visit_steps: dict[int, int]
    window_start: int

    def summary(self) -> dict[str, Any]:
        """The phase's numbers for results.json (booleans and numbers only)."""
        n = self.predicted.shape[0]
        mean = float(self.predicted.mean())
        half = t_half_width(self.predicted)
        empirical = float(np.nanmean(self.empirical))
        rel = mean / empirical - 1.0
        return {
            "predicted_steps": round(mean, 4),
            "predicted_ci95": round(half, 4),
            "empirical_steps": round(empirical, 4),
            "full_speed_steps": round(self.full_speed_steps, 4),
            "relative_error": round(rel, 4),
            "relative_error_vs_full_speed": round(mean / self.full_speed_steps - 1.0, 4),
            "agrees": bool(abs(rel) <= AGREEMENT),
            "n_seeds": n,
            "visits_per_seed": round(float(self.visits.mean()), 1),
            "converged": self.converged_step is not None,
            "converged_step": self.converged_step,
            "converged_after_steps": (
                None if self.converged_step is None else self.converged_step - self.start
            ),
            "phase_steps": self.end - self.start,
            "comparison_window": [self.window_start, self.end],
            "visit_steps_share": {
                str(k): round(c / sum(self.visit_steps.values()), 4)
                for k, c in self.visit_steps.items()
            },
        }


def phase_result(
    rec: StreamRecord, surface: str, start: int, end: int, settings: Fig1Settings
) -> PhaseResult:
    """Apply the convergence criterion to one phase and measure its truths.

    The prediction and the empirical truth are both taken over the phase's last window,
    [end − window_steps, end), which the criterion never places before convergence.
    """
    prediction = rec.stop_values[start:end, :, FIG1_STATE]
    local = converged_at(prediction.mean(axis=1), settings.window_steps, settings.tolerance)
    converged = None if local is None else start + local
    window_start = end - settings.window_steps
    empirical, visits, histogram = plotted_state_truth(rec, surface, window_start, end, settings)
    full = empirical_stopping_steps(
        surface,
        n_seeds=settings.n_seeds,
        noise=settings.encoder_noise,
        control_period=settings.wheel().control_period_s,
        seed=settings.seed,
    )
    return PhaseResult(
        surface=surface,
        start=start,
        end=end,
        converged_step=converged,
        predicted=prediction[-settings.window_steps :].mean(axis=0),
        empirical=empirical,
        visits=visits,
        full_speed_steps=full.mean,
        visit_steps=histogram,
        window_start=window_start,
    )


ABLATION_KEYS = ("predicted_steps", "predicted_ci95", "empirical_steps", "relative_error",
                 "converged", "converged_step", "n_seeds")  # fmt: skip


def _stream(settings: Fig1Settings, phases: list[Phase]) -> StreamRecord:
    return record_stream(
        settings.behaviour(),
        phases,
        batch_size=settings.n_seeds,
        seed=settings.seed,
        demon=settings.demon(),
        wheel=settings.wheel(),
        task=settings.task(),
    )


def _say_if_not_converged(result: PhaseResult, label: str) -> None:
    """The one-line warning, as soon as a phase is known not to meet the criterion."""
    if result.converged_step is None:
        print(
            f"fig1: {label} on {result.surface!r} did not meet the convergence criterion "
            f"within {result.end - result.start} steps; its numbers are written but are not "
            "converged (lengthen the phases: --wood-steps, --suspended-steps, "
            "--other-surface-steps, --ablation-steps)",
            file=sys.stderr,
        )


def run_fig1(settings: Fig1Settings) -> tuple[StreamRecord, list[PhaseResult]]:
    """The figure's run (wood, then suspended) and its two phase results."""
    phases = settings.phases()
    rec = _stream(settings, phases)
    ends = np.cumsum([p.steps for p in phases])
    results = [
        phase_result(rec, p.surface, int(e - p.steps), int(e), settings)
        for p, e in zip(phases, ends, strict=True)
    ]
    for r in results:
        _say_if_not_converged(r, "the figure's run")
    return rec, results


def run_alone(surface: str, settings: Fig1Settings) -> PhaseResult:
    """One surface from θ = 0, for the table."""
    rec = _stream(settings, [Phase(surface, settings.other_surface_steps)])
    result = phase_result(rec, surface, 0, settings.other_surface_steps, settings)
    _say_if_not_converged(result, "the run alone")
    return result


def run_ablation(settings: Fig1Settings) -> list[dict[str, Any]]:
    """Suspended alone under each (α, λ, ε) of ``settings.ablation``: prediction vs truth."""
    rows = []
    for alpha, lam, eps in progress(settings.ablation, desc="fig1 ablation", unit="run"):
        varied = replace(
            settings, alpha=alpha, lam=lam, epsilon=eps, n_seeds=settings.ablation_seeds
        )
        rec = _stream(varied, [Phase("suspended", settings.ablation_steps)])
        summary = phase_result(rec, "suspended", 0, settings.ablation_steps, varied).summary()
        rows.append({"alpha": alpha, "lam": lam, "epsilon": eps,
                     **{k: summary[k] for k in ABLATION_KEYS}})  # fmt: skip
    return rows


def _state_columns(values: np.ndarray) -> dict[str, np.ndarray]:
    """``q_level{l}_mode{m}`` columns from (..., 16) Q(s, STOP) values."""
    return {state_label(s): values[..., s].ravel() for s in range(N_SEED_STATES)}


def _figure_data(rec: StreamRecord, settings: Fig1Settings) -> dict[str, pd.DataFrame]:
    """predictions.csv (the plotted state, every robot) and values.csv (every state)."""
    batch_size = rec.action.shape[1]
    surface = np.asarray(rec.surface)
    period = settings.wheel().control_period_s
    plotted = rec.stop_values[:, :, FIG1_STATE]
    predictions = predictions_frame(plotted, surface, settings.record_every, period)
    snaps = sampled_steps(rec.action.shape[0], settings.snapshot_every)
    values = pd.DataFrame(
        {
            "step": np.repeat(snaps, batch_size),
            "surface": np.repeat(surface[snaps], batch_size),
            "robot": np.tile(np.arange(batch_size), snaps.shape[0]),
            **_state_columns(rec.stop_values[snaps]),
        }
    )
    return {"predictions.csv": predictions, "values.csv": values}


def _finite_or_none(x: float) -> float | None:
    return None if math.isnan(x) else round(float(x), 4)


def _log_side(rec: StreamRecord, log: RobotLog, settings: Fig1Settings) -> dict[str, Any]:
    """Robot 0's log, measured as the replay command measures a log: per surface stretch, the
    log's own stopping times of the plotted state over the stretch's second half, beside the
    stream's prediction over the stretch's last window. (Replaying the log gives the stream's
    demon bit for bit, ``tests/test_replay.py``, so it is not learnt a second time here.)"""
    out: dict[str, Any] = {}
    surface = np.asarray(rec.surface)
    for name in dict.fromkeys(rec.surface):
        rows = np.flatnonzero(surface == name)
        start, end = int(rows[0]), int(rows[-1]) + 1
        last = min(end, len(log) - 1)  # a log's last row has no update
        first = max(start, last - settings.window_steps)
        half = slice(start + (end - start) // 2, end)
        measured = empirical_stopping_times(log, half, LEVEL_EDGES_COUNTS_PER_S, 0.0)[FIG1_STATE]
        out[name] = {
            "stream_predicted_steps": round(
                float(rec.stop_values[first:last, 0, FIG1_STATE].mean()), 4
            ),
            "log_empirical_steps": _finite_or_none(measured.every_visit_mean),
            "log_visits": measured.every_visit_n,
            "log_censored_visits": measured.censored_n,
            "log_segment_start_steps": _finite_or_none(measured.segment_start_mean),
            "log_segment_starts": measured.segment_start_n,
        }
    return out


def _robot0_files(rec: StreamRecord, settings: Fig1Settings) -> dict[str, Any]:
    """Robot 0's whole stream as a log (with its extra columns) and every state's value."""
    log = record_to_log(rec, 0, settings.wheel())
    steps = np.arange(rec.action.shape[0])
    values = pd.DataFrame({"step": steps, "time_s": steps * settings.wheel().control_period_s,
                           **_state_columns(rec.stop_values[:, 0, :])})  # fmt: skip
    extra = {
        "level": rec.level[:, 0],
        "rho": rec.rho[:, 0],
        "delta": rec.delta[:, 0],
        "curiosity": rec.curiosity[:, 0],
        "task_reward": rec.task_reward[:, 0],
        "predicted_steps": rec.stop_values[:, 0, FIG1_STATE],
    }
    return {"log": log, "extra": extra, "values": values, "log_side": _log_side(rec, log, settings)}


def _truths(results: list[PhaseResult]) -> pd.DataFrame:
    """truths.csv: per surface and robot, the prediction and both truths."""
    return pd.DataFrame(
        [
            {
                "surface": r.surface,
                "robot": i,
                "predicted_steps": r.predicted[i],
                "empirical_steps": r.empirical[i],
                "visits": int(r.visits[i]),
                "full_speed_steps": r.full_speed_steps,
            }
            for r in results
            for i in range(r.predicted.shape[0])
        ]
    )


def _model(settings: Fig1Settings) -> dict[str, Any]:
    """The wheel model's and the task's numbers the report quotes."""
    wheel, params = settings.wheel(), WheelParams()
    return {
        "supply_voltage_v": params.supply_voltage_v,
        "encoder_counts_per_rev": round(params.counts_per_rev),
        "control_period_s": wheel.control_period_s,
        "control_rate_hz": round(1.0 / wheel.control_period_s, 6),
        "level_edges_counts_per_s": [round(float(e)) for e in LEVEL_EDGES_COUNTS_PER_S],
        "top_level_edge_ticks": round(float(LEVEL_EDGES_COUNTS_PER_S[-1]) * wheel.control_period_s),
        "plotted_level": FIG1_LEVEL,
        "desired_mode_period_steps": settings.task().period_steps,
    }


def _results(
    settings: Fig1Settings, results: list[PhaseResult], log_side: dict[str, Any],
    ablation: list[dict[str, Any]],
) -> dict[str, Any]:  # fmt: skip
    """results.json's ``fig1``: numbers and booleans only."""
    by_surface = {r.surface: r for r in results}
    period_steps = settings.task().period_steps
    fig1: dict[str, Any] = {s: by_surface[s].summary() for s in SURFACES}
    for s in SURFACES:
        fig1[s]["visits_per_period"] = round(
            fig1[s]["visits_per_seed"] * period_steps / settings.window_steps, 1
        )
    fig1["model"] = _model(settings)
    fig1["behaviour_discount"] = settings.behaviour().discount
    fig1["values_significant_digits"] = int(VALUES_FORMAT.strip("%g."))
    fig1["window_periods"] = round(settings.window_steps / period_steps, 6)
    fig1["ci_quantile"] = round(t_quantile(settings.n_seeds), 4)
    fig1["surface_change_step"] = settings.wood_steps
    fig1["settings"] = settings_record(settings)
    fig1["agreement"] = AGREEMENT
    fig1["n_surfaces"] = len(SURFACES)
    fig1["surfaces_within_agreement"] = sum(bool(fig1[s]["agrees"]) for s in SURFACES)
    fig1["all_converged"] = all(r.converged_step is not None for r in results)
    fig1["replay"] = log_side
    fig1["ablation"] = ablation
    return fig1


def _write(settings: Fig1Settings, frames: dict[str, pd.DataFrame], robot0: dict[str, Any],
           fig1: dict[str, Any], runtime_s: float) -> list[Path]:  # fmt: skip
    """Every file of data/fig1; results.json last (the make target)."""
    # no wall time in the metadata: a rebuild reproduces every committed file byte for byte
    print(f"fig1: ran in {runtime_s:.0f} s")

    def write_robot0_log(path: Path) -> Path:
        metadata = {"settings": "see metadata.json",
                    "plotted_state": f"level {FIG1_LEVEL}, mode STOP"}  # fmt: skip
        return write_log(path, robot0["log"], extra_columns=robot0["extra"], metadata=metadata)

    return write_run_outputs(
        settings,
        "fig1",
        fig1,
        {**frames, "values_robot0.csv.gz": robot0["values"]},
        seed=settings.seed,
        float_formats={"values_robot0.csv.gz": VALUES_FORMAT},
        other_files={"log_robot0.csv.gz": write_robot0_log},
        n_robots=settings.n_seeds,
    )


def print_summary(fig1: dict[str, Any], paths: list[Path]) -> None:
    """A short table of the results, with units, and the files written."""
    print(f"{'surface':<13} {'predicted [steps]':>18} {'empirical [steps]':>18} {'error':>7} "
          f"{'from full speed [steps]':>24}  converged after")  # fmt: skip
    for s in SURFACES:
        r = fig1[s]
        after = "not converged" if not r["converged"] else f"{r['converged_after_steps']} steps"
        print(f"{s:<13} {r['predicted_steps']:>11.2f} ± {r['predicted_ci95']:<4.2f} "
              f"{r['empirical_steps']:>18.2f} {100 * r['relative_error']:>+6.1f}% "
              f"{r['full_speed_steps']:>24.1f}  {after}")  # fmt: skip
    print("wrote " + ", ".join(str(p) for p in paths))


def main(settings: Fig1Settings) -> dict[str, Any]:
    """Run Fig. 1 (wood then suspended, every other surface alone, the ablation); write data."""
    started = time.perf_counter()
    others = [s for s in SURFACES if s not in ("wood", "suspended")]
    bar = progress(total=1 + len(others), desc="fig1 runs", unit="run")
    rec, results = run_fig1(settings)
    bar.update()
    frames = {**_figure_data(rec, settings), "truths.csv": pd.DataFrame()}
    robot0 = _robot0_files(rec, settings)
    del rec
    for surface in others:
        bar.set_postfix_str(surface)
        results.append(run_alone(surface, settings))
        bar.update()
    bar.close()
    ablation = run_ablation(settings)
    frames["truths.csv"] = _truths(results)
    fig1 = _results(settings, results, robot0["log_side"], ablation)
    paths = _write(settings, frames, robot0, fig1, time.perf_counter() - started)
    print_summary(fig1, paths)
    return fig1
