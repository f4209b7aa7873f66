"""Fig. 1 with the previous action in the demon's state: the time to stop from full speed.

    python -m experiments.fig1_full_speed [--help]

The same run as Fig. 1 (``experiments.fig1``): the seed's learned task behaviour (ε-greedy
Q-learning on the 16 seed states), 30 robots from θ = 0, wood then suspended, and every other
surface alone for the table. Only the demon's features change: its state is the seed's state
and the previous action a_{t−1} (32 states, 64 features, one active; below), so the
state (level 7, desired STOP, a_{t−1} = ROTATE) is the first step of a stop, reached from the
steady full speed after the ROTATE half of the square wave, and no later step of that stop.

The plotted answer is Q((7, STOP, ROTATE), STOP). Its truth is the time from steady full speed
(:func:`horde.robot.truth.empirical_stopping_steps`, STOP held from the analytic steady ROTATE state
with a random encoder phase). As a check of what the state stands for, every visit to it in
the phase's last window at which STOP was taken is restored in the simulator and rolled out
too (``visit_empirical_steps``): exploratory ROTATEs in a STOP half also lead to it, from a
lower speed.

Outputs (``out_dir``, default ``data/fig1_full_speed``): ``predictions.csv`` (tidy: step,
time, surface, robot, predicted steps), ``truths.csv`` (per surface and robot),
``top_level.csv`` (the representation check of :func:`top_level_check`),
``alpha_study.csv`` (if ``alpha_study``), ``metadata.json`` and ``results.json`` (key
``fig1_full_speed``, merged into ``data/results.json``).

The demon's state: the seed's 16 states plus one bit: the previous action (32 states).

The seed's state s = 2 · level + m (:func:`horde.robot.encoding.seed_state`) cannot tell the step at
which STOP is first taken from steady full speed from the next steps of the same stop: the
wheel still reads level 7 (≥ 600 ticks per step) for 1 to 9 steps after STOP, depending on
the surface. The previous action a_{t−1} tells them apart: at the first step of a stop from
full speed a_{t−1} = ROTATE, at every later step of it a_{t−1} = STOP. The state becomes

    s' = N_SEED_STATES · a_{t−1} + s,   in 0 .. 2 · N_SEED_STATES − 1 = 31,

crossed with the two actions for 64 features, one active (:class:`StoppingDemons` with
``n_states = 32``). a_{−1} = STOP: the robot starts at rest.

The convergence criterion and the intervals are Fig. 1's (:mod:`experiments.fig1.run`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from experiments.common.convergence import converged_at
from experiments.common.files import predictions_frame, write_run_outputs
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
from experiments.common.stats import t_half_width
from experiments.common.stream import StreamObserver, StreamStep, run_stream
from experiments.paths import REPO_ROOT
from horde.progress import progress
from horde.robot.behaviours import TaskQLearning
from horde.robot.encoding import (
    FIG1_LEVEL,
    FIG1_MODE,
    N_ACTIONS,
    N_SEED_STATES,
    ROTATE,
    STOP,
    seed_state,
)
from horde.robot.truth import Trajectory, empirical_stopping_steps, hold, roll_out, visit_means
from horde.robot.wheel import (
    LEVEL_EDGES_COUNTS_PER_S,
    SURFACES,
    WheelBatch,
    WheelState,
    make_params,
    steady_state,
)

__all__ = [
    "AGREEMENT",
    "FULL_SPEED_STATE",
    "FullSpeedSettings",
    "PhaseResult",
    "main",
    "run_phases",
]

IntArray = NDArray[np.int64]

N_PREVIOUS_ACTION_STATES = N_ACTIONS * N_SEED_STATES
"""32 states: the seed's 16 × the previous action"""


def previous_action_state(level: object, mode: object, previous_action: object) -> IntArray:
    """s' = N_SEED_STATES · a_{t−1} + (2 · level + m); ``previous_action`` must be 0 or 1."""
    state = seed_state(level, mode)  # type: ignore[arg-type]
    action = np.asarray(previous_action)
    if action.dtype.kind not in "iu" or np.any((action < 0) | (action >= N_ACTIONS)):
        raise ValueError(
            f"previous_action must hold the ints 0 (STOP) or 1 (ROTATE); got "
            f"{np.unique(action).tolist()}"
        )
    return np.asarray(N_SEED_STATES * action.astype(np.int64) + state, dtype=np.int64)


@dataclass(frozen=True)
class PreviousActionFeatures:
    """The demon's 32 states: the seed's state and a_{t−1} (the stream's ``features=``)."""

    n_states: int = N_PREVIOUS_ACTION_STATES

    def encode(
        self, reading: IntArray, level: IntArray, mode: IntArray, previous_action: IntArray
    ) -> IntArray:
        return previous_action_state(level, mode, previous_action)


def top_level_check(surfaces: list[str], control_period_s: float = 0.1) -> dict[str, Any]:
    """Could one more velocity level, placed at the free-running speed, tell the first step of
    a stop from full speed apart from the next ones on every surface?

    Per surface: the reading at steady full speed (the first STOP step's state) and the
    reading after one step of STOP (the second step's state). A top-level edge e separates
    them iff second < e ≤ steady; one edge serves every surface iff the intervals
    (second, steady] intersect. Also, per surface, how many steps of its stop from full
    speed still read level 7 (the seed's top level, which the previous-action bit splits).
    """
    out: dict[str, Any] = {}
    top_edge = float(LEVEL_EDGES_COUNTS_PER_S[-1]) * control_period_s
    for surface in surfaces:
        params = make_params(surface, control_period_s=control_period_s)
        wheel = WheelBatch(surface, 1, control_period_s=control_period_s)
        start = steady_state(params, 1)
        spin = Trajectory()
        roll_out(wheel, start, hold(1 - STOP, 1), max_steps=1, observe=spin)
        coast = Trajectory()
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


AGREEMENT = 0.05
"""the relative agreement the issue asks for, against the time from steady full speed"""
FULL_SPEED_STATE = int(previous_action_state(FIG1_LEVEL, FIG1_MODE, ROTATE))
"""(level 7, desired STOP, a_{t−1} = ROTATE) = 30: the first step of a stop from full speed"""


@dataclass(frozen=True)
class FullSpeedSettings:
    """Fig. 1 with the previous action in the state: wood, then suspended; every surface alone.

    Fig. 1's settings, but for α and 32 000 steps in each phase.
    """

    seed: int = 0
    """seed of the whole run (split into the robots' wheel, behaviour and action streams)"""
    n_seeds: int = 30
    """robots run at once, each its own seed stream (≥ 2: every interval is over the robots)"""
    alpha: float = 0.015
    """GQ(λ) step size α. Fig. 1's 0.005 is too slow here: the full-speed state is visited once
    per 10 s period, so θ closes (1 − α) of its gap per period, a time constant of 1/α = 200
    periods; 0.015 gives 67. Its cost is the online accumulating-trace bias, −α Σ m over the
    m-th repeated visits to the aliased states that follow (about −α n²/2, n the steps the
    wheel still reads level 7 after STOP), measured in the report's α table"""
    eta: float = 0.0
    """GQ(λ) η; with λ = 1 the gradient-correction term γ(1 − λ)(wᵀe)φ̄ vanishes, so η is moot"""
    lam: float = 1.0
    """GQ(λ) λ = 1: a Monte-Carlo average, no bootstrapping through aliased states"""
    epsilon: float = BEHAVIOUR_EPSILON
    """the behaviour's exploration ε (Fig. 1's)"""
    behaviour_step_size: float = 0.5
    """the task Q-learner's step size"""
    wood_steps: int = 32_000
    """control steps on wood from θ = 0, before the robot is suspended"""
    suspended_steps: int = 32_000
    """control steps suspended"""
    other_surface_steps: int = 32_000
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
    alpha_study: tuple[float, ...] = ()
    """other α run on suspended alone (``alpha_study_steps``, ``alpha_study_seed``) for the
    step-size table; empty: none"""
    alpha_study_steps: int = 30_000
    """control steps of each α-study run"""
    alpha_study_seed: int = 1
    """seed of the α study (not the reported seed, so α is not tuned on the reported run)"""
    out_dir: Path = REPO_ROOT / "data" / "fig1_full_speed"
    """where the data files are written"""

    def __post_init__(self) -> None:
        for name in ("n_seeds", "wood_steps", "suspended_steps", "other_surface_steps",
                     "window_steps", "record_every", "alpha_study_steps"):  # fmt: skip
            check_positive_int(name, getattr(self, name))
        if self.n_seeds < 2:
            raise ValueError(f"n_seeds must be >= 2 for a 95% band; got {self.n_seeds}")
        for alpha in (self.alpha, *self.alpha_study):
            self.demon(alpha)  # checks α, η and λ
        check_in("epsilon", self.epsilon, "[0, 1]")
        check_in("tolerance", self.tolerance, "(0, 1)")
        for name in ("wood_steps", "suspended_steps", "other_surface_steps", "alpha_study_steps"):
            if (steps := getattr(self, name)) < 3 * self.window_steps:
                raise ValueError(f"{name} must be >= 3 * window_steps = {3 * self.window_steps} "
                                 f"(the criterion's windows); got {steps}")  # fmt: skip

    def demon(self, alpha: float | None = None) -> DemonSettings:
        """The demon's settings at step size ``alpha`` (default: this run's α)."""
        return DemonSettings(self.alpha if alpha is None else alpha, self.eta, self.lam)

    def wheel(self) -> WheelSettings:
        return WheelSettings(encoder_noise=self.encoder_noise)

    def task(self) -> TaskSettings:
        return TaskSettings()

    def phases(self) -> list[Phase]:
        return [Phase("wood", self.wood_steps), Phase("suspended", self.suspended_steps)]

    def behaviour(self) -> TaskQLearning:
        return TaskQLearning(step_size=self.behaviour_step_size, epsilon=self.epsilon)


class _Watch(StreamObserver):
    """Keeps the plotted prediction at every step, and the wheel states of the STOP visits to
    the plotted state inside each phase's last window."""

    def __init__(self, windows: list[tuple[int, int]]) -> None:
        self.windows = windows
        self.prediction = np.zeros((0, 0))
        self.visits: list[tuple[int, np.ndarray, WheelState]] = []

    def on_start(self, total_steps: int, batch_size: int, n_states: int) -> None:
        self.prediction = np.zeros((total_steps, batch_size))

    def on_step(self, step: StreamStep) -> None:
        self.prediction[step.t] = step.demons.stop_values()[:, FULL_SPEED_STATE]
        if any(a <= step.t < b for a, b in self.windows):
            hit = (step.demon_state == FULL_SPEED_STATE) & (step.action == STOP)
            if hit.any():
                robots = np.flatnonzero(hit)
                state = WheelState(*(np.array(f)[robots] for f in step.before))
                self.visits.append((step.t, robots, state))


@dataclass(frozen=True)
class PhaseResult:
    """One surface's converged prediction and its truths."""

    surface: str
    converged_after_steps: int | None
    predicted: np.ndarray
    """each robot's mean prediction over the phase's last window"""
    full_speed_steps: float
    visit_empirical: np.ndarray
    """each robot's mean truth over its STOP visits in the last window (NaN: none)"""
    visits: np.ndarray

    def summary(self) -> dict[str, Any]:
        mean = float(self.predicted.mean())
        rel = mean / self.full_speed_steps - 1.0
        return {
            "predicted_steps": round(mean, 4),
            "predicted_ci95": round(t_half_width(self.predicted), 4),
            "empirical_steps": round(self.full_speed_steps, 4),
            "relative_error": round(rel, 4),
            "agrees": bool(abs(rel) <= AGREEMENT),
            "n_seeds": int(self.predicted.shape[0]),
            "converged_after_steps": self.converged_after_steps,
            "visit_empirical_steps": round(float(np.nanmean(self.visit_empirical)), 4),
            "visits_per_seed": round(float(self.visits.mean()), 1),
        }


def run_phases(
    phases: list[Phase], settings: FullSpeedSettings, *, seed: int, alpha: float
) -> tuple[np.ndarray, list[PhaseResult]]:
    """Run ``phases`` for ``settings.n_seeds`` robots; the (T, B) predictions and per phase
    its result."""
    ends = np.cumsum([p.steps for p in phases])
    windows = [(int(e) - settings.window_steps, int(e)) for e in ends]
    watch = _Watch(windows)
    run_stream(
        settings.behaviour(),
        phases,
        batch_size=settings.n_seeds,
        seed=seed,
        demon=settings.demon(alpha),
        wheel=settings.wheel(),
        task=settings.task(),
        features=PreviousActionFeatures(),
        observers=[watch],
    )
    results = []
    for phase, end, (w0, w1) in zip(phases, ends, windows, strict=True):
        start = int(end) - phase.steps
        local = converged_at(watch.prediction[start:end].mean(axis=1), settings.window_steps,
                             settings.tolerance)  # fmt: skip
        inside = [(t, r, s) for t, r, s in watch.visits if w0 <= t < w1]
        visit_empirical, visits = _visit_truth(phase.surface, inside, settings, seed)
        results.append(
            PhaseResult(
                surface=phase.surface,
                converged_after_steps=local,
                predicted=watch.prediction[w0:w1].mean(axis=0),
                full_speed_steps=_full_speed(phase.surface, settings, seed),
                visit_empirical=visit_empirical,
                visits=visits,
            )
        )
    return watch.prediction, results


def _full_speed(surface: str, settings: FullSpeedSettings, seed: int) -> float:
    return empirical_stopping_steps(
        surface,
        n_seeds=settings.n_seeds,
        noise=settings.encoder_noise,
        control_period=settings.wheel().control_period_s,
        seed=seed,
    ).mean


def _visit_truth(
    surface: str,
    visits: list[tuple[int, np.ndarray, WheelState]],
    settings: FullSpeedSettings,
    seed: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Per robot: the mean true stopping steps from its visits' wheel states, and their count."""
    if not visits:
        return np.full(settings.n_seeds, np.nan), np.zeros(settings.n_seeds, np.int64)
    robots = np.concatenate([r for _, r, _ in visits])
    start = WheelState(*(np.concatenate(f) for f in zip(*(s for _, _, s in visits), strict=True)))
    measured = empirical_stopping_steps(
        surface,
        start,
        n_seeds=robots.shape[0],
        noise=settings.encoder_noise,
        control_period=settings.wheel().control_period_s,
        seed=seed,
    )
    means, counts = visit_means(np.asarray(measured.counts, np.float64), robots, settings.n_seeds)
    return means, counts


def _truths(results: list[PhaseResult]) -> pd.DataFrame:
    """truths.csv: per surface and robot, the prediction and both truths."""
    return pd.DataFrame(
        [
            {
                "surface": r.surface,
                "robot": i,
                "predicted_steps": r.predicted[i],
                "full_speed_steps": r.full_speed_steps,
                "visit_empirical_steps": r.visit_empirical[i],
                "visits": int(r.visits[i]),
            }
            for r in results
            for i in range(r.predicted.shape[0])
        ]
    )


def run_alpha_study(settings: FullSpeedSettings) -> list[dict[str, Any]]:
    """Suspended alone at each α of ``alpha_study``, on the study's own seed."""
    study = []
    for alpha in progress(settings.alpha_study, desc="fig1_full_speed α study", unit="run"):
        _, (r,) = run_phases([Phase("suspended", settings.alpha_study_steps)], settings,
                             seed=settings.alpha_study_seed, alpha=alpha)  # fmt: skip
        study.append({"alpha": alpha, **r.summary()})
    return study


def _results(settings: FullSpeedSettings, results: list[PhaseResult], check: dict[str, Any],
             study: list[dict[str, Any]]) -> dict[str, Any]:  # fmt: skip
    """results.json's ``fig1_full_speed``: numbers and booleans only."""
    by_surface = {r.surface: r for r in results}
    out: dict[str, Any] = {s: by_surface[s].summary() for s in SURFACES}
    out["plotted_state"] = FULL_SPEED_STATE
    out["n_states"] = PreviousActionFeatures().n_states
    out["n_features"] = 2 * PreviousActionFeatures().n_states
    out["agreement"] = AGREEMENT
    out["n_surfaces"] = len(SURFACES)
    out["surfaces_within_agreement"] = sum(bool(out[s]["agrees"]) for s in SURFACES)
    out["surfaces_converged"] = sum(r.converged_after_steps is not None for r in results)
    out["surface_change_step"] = settings.wood_steps
    out["top_level"] = check
    out["alpha_study"] = study
    out["settings"] = settings_record(settings)
    return out


def main(settings: FullSpeedSettings) -> dict[str, Any]:
    """Run wood then suspended, every other surface alone and the α study; write the data."""
    others = [s for s in SURFACES if s not in ("wood", "suspended")]
    bar = progress(total=1 + len(others), desc="fig1_full_speed runs", unit="run")
    phases = settings.phases()
    prediction, results = run_phases(phases, settings, seed=settings.seed, alpha=settings.alpha)
    bar.update()
    surface_of = np.repeat([p.surface for p in phases], [p.steps for p in phases])
    predictions = predictions_frame(prediction, surface_of, settings.record_every,
                                    settings.wheel().control_period_s)  # fmt: skip
    for surface in others:
        bar.set_postfix_str(surface)
        results += run_phases([Phase(surface, settings.other_surface_steps)], settings,
                              seed=settings.seed, alpha=settings.alpha)[1]  # fmt: skip
        bar.update()
    bar.close()
    not_converged = [r.surface for r in results if r.converged_after_steps is None]
    if not_converged:  # kept in the results (and the report says so), not hidden
        print(f"the demon did not meet the convergence criterion on {not_converged}")
    study = run_alpha_study(settings)
    check = top_level_check(list(SURFACES), settings.wheel().control_period_s)
    out = _results(settings, results, check, study)
    top = pd.DataFrame([{"surface": s, **check[s]} for s in SURFACES])
    tables = {"predictions.csv": predictions, "truths.csv": _truths(results), "top_level.csv": top}
    if study:
        tables["alpha_study.csv"] = pd.DataFrame(study)
    write_run_outputs(settings, "fig1_full_speed", out, tables, seed=settings.seed,
                      n_robots=settings.n_seeds)  # fmt: skip
    for s in SURFACES:
        r = out[s]
        print(
            f"{s:<13} predicted {r['predicted_steps']:6.2f} ± {r['predicted_ci95']:.2f}  "
            f"from full speed {r['empirical_steps']:5.1f}  error {100 * r['relative_error']:+.1f}%"
            f"  converged after {r['converged_after_steps']}"
        )
    return out
