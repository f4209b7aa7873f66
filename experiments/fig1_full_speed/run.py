"""Fig. 1 with the previous action in the demon's state: the time to stop from full speed.

The run is Fig. 1's (:mod:`experiments.fig1.run`: the same behaviour, criterion and intervals);
only the demon's state changes, to the seed's state and a_{t−1} (a_{−1} = STOP, at rest):

    s' = N_SEED_STATES · a_{t−1} + s,   in 0 .. 31,

so (level 7, STOP, a_{t−1} = ROTATE) is the first step of a stop from steady full speed and no
later step of it. Its truth is the time from steady full speed; ``visit_empirical_steps`` rolls
out the wheel of every STOP visit to it in the phase's last window.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd
import tyro
from numpy.typing import NDArray

from experiments.common.convergence import converged_at
from experiments.common.files import predictions_frame, write_run_outputs
from experiments.common.stats import t_half_width
from experiments.common.stream import DemonSettings, Phase, StreamRecord, settings_record
from experiments.fig1.run import (
    AGREEMENT,
    OTHER_SURFACES,
    Fig1Base,
    phase_spans,
    say_if_not_converged,
)
from experiments.paths import REPO_ROOT
from horde.progress import progress
from horde.robot.encoding import (
    FIG1_LEVEL,
    FIG1_MODE,
    N_ACTIONS,
    N_SEED_STATES,
    ROTATE,
    STOP,
    seed_state,
)
from horde.robot.truth import Trajectory, hold, roll_out
from horde.robot.wheel import (
    LEVEL_EDGES_COUNTS_PER_S,
    SURFACES,
    WheelBatch,
    make_params,
    steady_state,
)

IntArray = NDArray[np.int64]


def previous_action_state(level: object, mode: object, previous_action: object) -> IntArray:
    """s' = N_SEED_STATES · a_{t−1} + (2 · level + m); ``previous_action`` must be 0 or 1."""
    state = seed_state(level, mode)  # type: ignore[arg-type]
    action = np.asarray(previous_action)
    if action.dtype.kind not in "iu" or np.any((action < 0) | (action >= N_ACTIONS)):
        raise ValueError(f"previous_action must hold the ints 0 (STOP) or 1 (ROTATE); got "
                         f"{np.unique(action).tolist()}")  # fmt: skip
    return np.asarray(N_SEED_STATES * action.astype(np.int64) + state, dtype=np.int64)


@dataclass(frozen=True)
class PreviousActionFeatures:
    """The demon's 32 states: the seed's state and a_{t−1} (the stream's ``features=``)."""

    n_states: int = N_ACTIONS * N_SEED_STATES

    def encode(
        self, reading: IntArray, level: IntArray, mode: IntArray, previous_action: IntArray
    ) -> IntArray:
        return previous_action_state(level, mode, previous_action)


#: (level 7, desired STOP, a_{t−1} = ROTATE) = 30: the first step of a stop from full speed
FULL_SPEED_STATE = int(previous_action_state(FIG1_LEVEL, FIG1_MODE, ROTATE))


def top_level_check(surfaces: list[str], control_period_s: float = 0.1) -> dict[str, Any]:
    """Could one more velocity level tell the first step of a stop from full speed from the
    next ones on every surface? An edge e separates them iff (reading after one STOP step) <
    e ≤ (reading at steady full speed); one edge serves all iff those intervals intersect.
    Also the steps of each stop from full speed that still read level 7."""
    out: dict[str, Any] = {}
    top_edge = float(LEVEL_EDGES_COUNTS_PER_S[-1]) * control_period_s
    for surface in surfaces:
        params = make_params(surface, control_period_s=control_period_s)
        wheel = WheelBatch(surface, 1, control_period_s=control_period_s)
        start = steady_state(params, 1)
        spin, coast = Trajectory(), Trajectory()
        roll_out(wheel, start, hold(1 - STOP, 1), max_steps=1, observe=spin)
        roll_out(wheel, start, hold(STOP, 1), max_steps=2000,
                 terminal=lambda ticks: ticks == 0, observe=coast)  # fmt: skip
        ticks = coast.array("ticks")[:, 0]
        out[surface] = {
            "steady_ticks": int(spin.array("ticks")[0, 0]),
            "after_one_stop_ticks": int(ticks[0]),
            "free_speed_rad_s": round(params.free_speed_rad_s, 4),
            "level7_steps_after_stop": int(1 + np.sum(ticks >= top_edge)),
        }
    low = max(v["after_one_stop_ticks"] for v in out.values())
    high = min(v["steady_ticks"] for v in out.values())
    out["common_top_edge_exists"] = bool(low < high)
    out["highest_after_one_stop_ticks"] = low
    out["lowest_steady_ticks"] = high
    return out


@dataclass(frozen=True)
class FullSpeedSettings(Fig1Base):
    """Fig. 1 with the previous action in the state: wood, then suspended; every surface alone."""

    alpha: float = 0.015
    """GQ(λ) step size α: the full-speed state is visited once per 10 s period, so Fig. 1's
    0.005 (a time constant of 200 periods) is too slow; the cost is the −α n²/2 bias"""
    wood_steps: int = 32_000
    """control steps on wood from θ = 0, before the robot is suspended"""
    suspended_steps: int = 32_000
    """control steps suspended"""
    other_surface_steps: int = 32_000
    """control steps for each other surface of the model, run alone from θ = 0"""
    alpha_study: tuple[float, ...] = ()
    """other α run on suspended alone for the step-size table; empty: none"""
    alpha_study_steps: int = 30_000
    """control steps of each α-study run"""
    alpha_study_seed: int = 1
    """seed of the α study (not the reported seed, so α is not tuned on the reported run)"""
    out_dir: Path = REPO_ROOT / "data" / "fig1_full_speed"
    """where the data files are written"""

    RUN_STEPS: ClassVar[tuple[str, ...]] = ("alpha_study_steps",)

    def __post_init__(self) -> None:
        super().__post_init__()
        for alpha in self.alpha_study:
            self.demon(alpha)

    def demon(self, alpha: float | None = None) -> DemonSettings:
        """The demon's settings at step size ``alpha`` (default: this run's α)."""
        return DemonSettings(self.alpha if alpha is None else alpha, self.eta, self.lam)


def run_phases(
    settings: FullSpeedSettings, phases: list[Phase]
) -> tuple[StreamRecord, list[dict[str, Any]], pd.DataFrame]:
    """One stream through ``phases``: its record, each phase's summary and the truths rows."""
    rec = settings.stream(phases, features=PreviousActionFeatures())
    before = np.vstack([np.full((1, settings.n_seeds), STOP), rec.action[:-1]])
    states = previous_action_state(rec.level, rec.mode, before)
    summaries, truths = [], []
    for surface, start, end in phase_spans(phases):
        w0 = end - settings.window_steps
        prediction = rec.stop_values[:, :, FULL_SPEED_STATE]
        local = converged_at(prediction[start:end].mean(axis=1), settings.window_steps,
                             settings.tolerance)  # fmt: skip
        say_if_not_converged("fig1_full_speed", surface, end - start, local is not None)
        visit, visits, _ = settings.visit_truth(rec, states, FULL_SPEED_STATE, surface, w0, end)
        predicted = prediction[w0:end].mean(axis=0)
        full = settings.full_speed_steps(surface)
        mean = float(predicted.mean())
        rel = mean / full - 1.0
        summaries.append({
            "predicted_steps": round(mean, 4),
            "predicted_ci95": round(t_half_width(predicted), 4),
            "empirical_steps": round(full, 4),
            "relative_error": round(rel, 4),
            "agrees": bool(abs(rel) <= AGREEMENT),
            "n_seeds": int(predicted.shape[0]),
            "converged_after_steps": local,
            "visit_empirical_steps": round(float(np.nanmean(visit)), 4),
            "visits_per_seed": round(float(visits.mean()), 1),
        })  # fmt: skip
        truths.append(pd.DataFrame({"surface": surface, "robot": np.arange(settings.n_seeds),
                                    "predicted_steps": predicted, "full_speed_steps": full,
                                    "visit_empirical_steps": visit, "visits": visits}))  # fmt: skip
    return rec, summaries, pd.concat(truths, ignore_index=True)


def main(settings: FullSpeedSettings) -> dict[str, Any]:
    """Run wood then suspended, every other surface alone and the α study; write the data."""
    phases = settings.phases()
    rec, summaries, first = run_phases(settings, phases)
    surface_of = np.repeat([p.surface for p in phases], [p.steps for p in phases])
    period = settings.wheel().control_period_s
    plotted = rec.stop_values[:, :, FULL_SPEED_STATE]
    predictions = predictions_frame(plotted, surface_of, settings.record_every, period)
    del rec
    truths = [first]
    for surface in progress(OTHER_SURFACES, desc="fig1_full_speed surfaces alone", unit="run"):
        _, (summary,), frame = run_phases(settings, [Phase(surface, settings.other_surface_steps)])
        summaries.append(summary)
        truths.append(frame)
    study = []
    for alpha in progress(settings.alpha_study, desc="fig1_full_speed α study", unit="run"):
        varied = replace(settings, alpha=alpha, seed=settings.alpha_study_seed, alpha_study=())
        _, (r,), _ = run_phases(varied, [Phase("suspended", settings.alpha_study_steps)])
        study.append({"alpha": alpha, **r})
    check = top_level_check(list(SURFACES), settings.wheel().control_period_s)
    by_surface = dict(zip(["wood", "suspended", *OTHER_SURFACES], summaries, strict=True))
    out: dict[str, Any] = {s: by_surface[s] for s in SURFACES}
    n_states = PreviousActionFeatures().n_states
    out |= {
        "plotted_state": FULL_SPEED_STATE,
        "n_states": n_states,
        "n_features": 2 * n_states,
        "agreement": AGREEMENT,
        "n_surfaces": len(SURFACES),
        "surfaces_within_agreement": sum(bool(out[s]["agrees"]) for s in SURFACES),
        "surfaces_converged": sum(r["converged_after_steps"] is not None for r in summaries),
        "surface_change_step": settings.wood_steps,
        "top_level": check,
        "alpha_study": study,
        "settings": settings_record(settings),
    }
    tables = {
        "predictions.csv": predictions,
        "truths.csv": pd.concat(truths, ignore_index=True),
        "top_level.csv": pd.DataFrame([{"surface": s, **check[s]} for s in SURFACES]),
    }
    if study:
        tables["alpha_study.csv"] = pd.DataFrame(study)
    write_run_outputs(settings, "fig1_full_speed", out, tables, seed=settings.seed,
                      n_robots=settings.n_seeds)  # fmt: skip
    for s in SURFACES:
        r = out[s]
        print(f"{s:<13} predicted {r['predicted_steps']:6.2f} ± {r['predicted_ci95']:.2f}  "
              f"from full speed {r['empirical_steps']:5.1f}  "
              f"error {100 * r['relative_error']:+.1f}%")  # fmt: skip
    return out


def console(args: list[str] | None = None) -> None:
    """``python -m experiments.fig1_full_speed``: parse the command line (``args``) and run."""
    main(tyro.cli(FullSpeedSettings, prog="python -m experiments.fig1_full_speed", args=args))
