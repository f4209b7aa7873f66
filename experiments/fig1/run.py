"""Fig. 1's runs and the files they write (see :mod:`experiments.fig1` for what is measured)."""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from experiments.common.files import predictions_frame, sampled_steps, write_run_outputs
from experiments.common.settings import Phase, settings_record
from experiments.common.simulated_log import record_to_log
from experiments.common.stats import t_quantile
from experiments.common.stream import StreamRecord, record_stream
from experiments.fig1.analysis import PhaseResult, phase_result
from experiments.fig1.settings import AGREEMENT, VALUES_FORMAT, Fig1Settings
from horde.logs import RobotLog, empirical_stopping_times, write_log
from horde.progress import progress
from horde.robot.encoding import FIG1_LEVEL, FIG1_STATE, N_SEED_STATES, state_label
from horde.robot.wheel import LEVEL_EDGES_COUNTS_PER_S, SURFACES, WheelParams

__all__ = ["main", "run_ablation", "run_alone", "run_fig1"]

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
