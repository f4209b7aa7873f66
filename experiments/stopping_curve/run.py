"""The stopping-time curve T(v): steps under STOP until a zero reading, at every speed.

    python -m experiments.stopping_curve [--help]

On each surface, 30 robots follow :class:`.behaviour.RandomBursts` (the square wave's ROTATE
half, and in its STOP half random ROTATE bursts of 1 to ``max_burst_steps`` steps from rest,
every coast run to a zero reading; ε = 0.01) from θ = 0, and one GQ(λ) demon per robot
answers Fig. 1's question q = ⟨r = 1, z = 0, γ = 1{reading ≠ 0}, π = STOP⟩ over tile codes
of the velocity reading crossed with the desired mode, the previous action and the action
(:class:`ReadingTiles`, below). The curve is the demon's Q(x, STOP mode, a_{t−1}, STOP) at
the visits.

Which speeds the behaviour visits: in the STOP half the wheel coasts down from full speed to
rest, then, after each burst of L ROTATE steps from rest, from the spin-up's L-th speed
(``burst_end_speeds_rad_s`` in the summary), so the STOP-mode visits are the speeds of
``max_burst_steps`` + 1 different coasts, each visited about equally often, plus the burst
steps themselves. The ROTATE half's spin-up speeds are visited with the desired mode ROTATE
and are not on this curve. ``coverage`` in the results counts both.

Ground truth (no learning): the STOP-mode visits of the run's last ``window_steps`` are binned
by the wheel's speed v at the visit into ``n_speeds`` equal-width bins from 0 to the fastest
visit. In each bin, up to ``max_rollouts`` visits (a seeded sample) have their recorded wheel
state (speed, current, encoder phase) restored and STOP held until the reading is 0
(:func:`horde.robot.truth.empirical_stopping_steps`): ``empirical_steps`` is their mean. The
prediction at a bin is, at the same sampled visits, each robot's converged Q at its own visits'
(reading, previous action) (its θ at the end of the run), averaged per robot;
``predicted_steps`` ± ``predicted_ci95`` is the mean over the robots with a Student-t
interval. ``speed_rad_s`` is the mean speed of the bin's visits.

Outputs (``out_dir``, default ``data/stopping_curve``): ``curve.csv`` (tidy: surface, bin,
speed, predicted, interval, empirical, visits, rollouts), ``robots.csv`` (per surface, bin and
robot), ``coverage.csv`` (visits per speed bin and mode), ``metadata.json``, ``results.json``
(key ``stopping_curve``).

The demon's state: tile codes of the reading × the mode × the previous action.

The seed's state bins the reading into 8 levels, so the demon can answer only 8 numbers per
mode. Here the reading x (ticks per control step, clipped to [0, ``max_ticks``]) is tile coded
(:class:`horde.tiles.TileCoder`: ``n_tilings`` tilings of ``n_tiles`` tiles, one active per
tiling), and the code is crossed with the desired mode m and the previous action a_{t−1}:

    active state indices  (2 a_{t−1} + m) · F + tile_j(x),   j = 1 .. n_tilings,

F = coder.n_features, so ``n_states`` = 4F, and :class:`horde.robot.stopping.StoppingDemons` crosses
it with the action (8F features, n_tilings active). The previous action is there for the
reason of Fig. 1 from full speed: the reading is the mean speed over the last step, so after a
ROTATE step (the wheel accelerating) it lags the speed the wheel has now, and after a STOP step
it leads it; the same reading then stands for different stopping times.
Q(x, m, a_{t−1}, STOP) = Σ_j θ[STOP · 4F + (2 a_{t−1} + m) · F + tile_j(x)].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from experiments.common.files import write_run_outputs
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
from experiments.stopping_curve.behaviour import RandomBursts
from horde.progress import progress
from horde.robot.encoding import N_ACTIONS, N_MODES, ROTATE, STOP, stop_block
from horde.robot.truth import empirical_stopping_steps
from horde.robot.wheel import SURFACES, WheelBatch, WheelState, rest_state
from horde.tiles import TileCoder

__all__ = ["ReadingTiles", "StoppingCurveSettings", "burst_end_speeds", "main", "surface_curve"]


IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class ReadingTiles:
    """Tile codes of the reading × the desired mode × a_{t−1} (the stream's ``features=``)."""

    max_ticks: float = 1100.0
    """the top of the coded range [ticks per step]; every surface's full speed is below it"""
    n_tiles: int = 22
    """tiles across [0, max_ticks] per tiling (a tile is 50 ticks, ≈ 1.6 rad/s)"""
    n_tilings: int = 8
    """tilings (active features per state)"""
    coder: TileCoder = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "coder", TileCoder((0.0,), (self.max_ticks,), self.n_tiles, self.n_tilings)
        )

    @property
    def n_states(self) -> int:
        return N_ACTIONS * N_MODES * self.coder.n_features

    def encode(
        self, reading: IntArray, level: IntArray, mode: IntArray, previous_action: IntArray
    ) -> IntArray:
        tiles = self.coder.encode(np.asarray(reading, dtype=np.float64))
        n = tiles.shape[0]
        modes = np.broadcast_to(np.asarray(mode, dtype=np.int64), (n,))
        before = np.broadcast_to(np.asarray(previous_action, dtype=np.int64), (n,))
        block = (N_MODES * before + modes) * self.coder.n_features
        return np.asarray(tiles + block[:, None], np.int64)

    def stop_prediction(
        self,
        theta: NDArray[np.float64],
        reading: NDArray[np.float64],
        previous_action: NDArray[np.int64],
        mode: int = STOP,
    ) -> NDArray[np.float64]:
        """Q(x, m, a_{t−1}, STOP) of every robot row of θ (B, 8F) at each (reading, previous
        action) pair, (B, len(reading))."""
        n = len(reading)
        active = self.encode(
            np.asarray(reading), np.zeros(n, np.int64), np.full(n, mode), previous_action
        )
        block = stop_block(theta, self.n_states)  # (B, 4F)
        return np.asarray(block[:, active].sum(axis=2), np.float64)


@dataclass(frozen=True)
class StoppingCurveSettings:
    """T(v): the steps to a zero reading under STOP, learned over tile codes of the reading.

    Every surface's robots get the same seed streams.
    """

    seed: int = 0
    """seed of the whole run (split into the robots' wheel, behaviour and action streams)"""
    n_seeds: int = 30
    """robots run at once, each its own seed stream (≥ 2: every interval is over the robots)"""
    steps: int = 20_000
    """control steps on each surface"""
    alpha: float = 0.02
    """GQ(λ) step size per state (divided by ``n_tilings`` for the learner, since that many
    features are active)"""
    eta: float = 0.0
    """GQ(λ) η; with λ = 1 the gradient-correction term γ(1 − λ)(wᵀe)φ̄ vanishes, so η is moot"""
    lam: float = 1.0
    """GQ(λ) λ = 1: a Monte-Carlo average, no bootstrapping through aliased states"""
    epsilon: float = BEHAVIOUR_EPSILON
    """the behaviour's exploration ε (Fig. 1's): the planned action has probability 1 − ε/2"""
    max_burst_steps: int = 4
    """the longest ROTATE burst from rest in the STOP half (:mod:`.behaviour`): 4 steps from
    rest reach at least 95% of full speed on every surface, so the bursts' end speeds span the
    spin-up from rest to about full speed"""
    n_tiles: int = 22
    """tiles across the reading range per tiling (50 ticks, ≈ 1.6 rad/s, each: the coast from
    full speed on wood moves 150 ticks per step)"""
    n_tilings: int = 8
    """tilings"""
    max_ticks: float = 1100.0
    """the top of the tile-coded reading range [ticks per step]"""
    window_steps: int = 4_000
    """the last steps of each run, whose STOP-mode visits give the curve's points"""
    n_speeds: int = 12
    """grid points per surface: equal-width speed bins from 0 to the fastest visit"""
    max_rollouts: int = 300
    """visits per grid point whose wheel states are restored and rolled out under STOP"""
    encoder_noise: float = 0.0
    """relative encoder noise of the simulated wheel"""
    min_visits: int = 20
    """points with fewer visits are drawn but not judged"""
    agreement: float = 0.10
    """the relative agreement the issue asks for at a judged point"""
    out_dir: Path = REPO_ROOT / "data" / "stopping_curve"
    """where the data files are written"""

    def __post_init__(self) -> None:
        for name in ("n_seeds", "steps", "max_burst_steps", "n_tiles", "n_tilings",
                     "window_steps", "n_speeds", "max_rollouts", "min_visits"):  # fmt: skip
            check_positive_int(name, getattr(self, name))
        if self.n_seeds < 2:
            raise ValueError(f"n_seeds must be >= 2 for a 95% band; got {self.n_seeds}")
        self.demon()  # checks α, η and λ
        check_in("epsilon", self.epsilon, "[0, 1]")
        check_in("max_ticks", self.max_ticks, "> 0")
        check_in("agreement", self.agreement, "(0, 1)")
        if self.window_steps > self.steps:
            raise ValueError(f"window_steps must be <= steps; got {self.window_steps}")
        if self.n_speeds < 10:
            raise ValueError(f"n_speeds must be >= 10 (the issue's grid); got {self.n_speeds}")

    def features(self) -> ReadingTiles:
        return ReadingTiles(self.max_ticks, self.n_tiles, self.n_tilings)

    def demon(self) -> DemonSettings:
        """The learner's settings: the step size per state shared by the ``n_tilings`` active
        features."""
        return DemonSettings(self.alpha / self.n_tilings, self.eta, self.lam)

    def wheel(self) -> WheelSettings:
        return WheelSettings(encoder_noise=self.encoder_noise)

    def task(self) -> TaskSettings:
        return TaskSettings()

    def behaviour(self) -> RandomBursts:
        return RandomBursts(self.max_burst_steps, self.epsilon)


class _Visits(StreamObserver):
    """The last window's visits: robot, mode, the reading the demon saw, and the wheel state."""

    def __init__(self, window_start: int) -> None:
        self.window_start = window_start
        self.rows: list[dict[str, np.ndarray]] = []
        self._reading = np.zeros(0, np.int64)
        self._action = np.zeros(0, np.int64)

    def on_start(self, total_steps: int, batch_size: int, n_states: int) -> None:
        self._reading = np.zeros(batch_size, np.int64)
        self._action = np.full(batch_size, STOP, np.int64)

    def on_step(self, step: StreamStep) -> None:
        if step.t >= self.window_start:
            self.rows.append(
                {
                    "robot": np.arange(step.level.shape[0]),
                    "mode": np.array(step.mode),
                    "reading": self._reading.copy(),
                    "previous_action": self._action.copy(),
                    "speed": np.array(step.before.wheel_speed),
                    "current": np.array(step.before.current),
                    "residual": np.array(step.before.encoder_residual),
                }
            )
        self._reading = np.array(step.reading)
        self._action = np.array(step.action)

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame({k: np.concatenate([r[k] for r in self.rows]) for k in self.rows[0]})


def burst_end_speeds(surface: str, settings: StoppingCurveSettings) -> list[float]:
    """The wheel's speed after L = 1, …, ``max_burst_steps`` ROTATE steps from rest: where the
    behaviour's coasts after a burst start (the simulator, no noise)."""
    wheel = WheelBatch(surface, 1, control_period_s=settings.wheel().control_period_s)
    wheel.reset(rest_state(1))
    speeds = []
    for _ in range(settings.max_burst_steps):
        wheel.step(np.array([ROTATE]))
        speeds.append(round(float(wheel.wheel_speed[0]), 4))
    return speeds


def _visits(surface: str, settings: StoppingCurveSettings) -> tuple[np.ndarray, pd.DataFrame]:
    """One surface's run: the demons' final θ and the last window's visits."""
    watch = _Visits(settings.steps - settings.window_steps)
    demons = run_stream(
        settings.behaviour(),
        [Phase(surface, settings.steps)],
        batch_size=settings.n_seeds,
        seed=settings.seed,
        demon=settings.demon(),
        wheel=settings.wheel(),
        task=settings.task(),
        features=settings.features(),
        observers=[watch],
    )
    return demons.learner.theta, watch.frame()


def _point(surface: str, here: pd.DataFrame, theta: np.ndarray, settings: StoppingCurveSettings,
           rng: np.random.Generator) -> tuple[dict[str, Any], pd.Series]:  # fmt: skip
    """One speed bin's point: up to ``max_rollouts`` of its visits rolled out under STOP from
    their wheel states, and each robot's mean prediction at those visits."""
    take = here if len(here) <= settings.max_rollouts else here.iloc[
        np.sort(rng.choice(len(here), settings.max_rollouts, replace=False))]  # fmt: skip
    start = WheelState(*(take[c].to_numpy(np.float64) for c in ("speed", "current",
                                                                  "residual")))  # fmt: skip
    measured = empirical_stopping_steps(
        surface, start, n_seeds=len(take), noise=settings.encoder_noise,
        control_period=settings.wheel().control_period_s, seed=settings.seed,
    )  # fmt: skip
    predicted = settings.features().stop_prediction(
        theta, take["reading"].to_numpy(np.float64), take["previous_action"].to_numpy()
    )
    mine = predicted[take["robot"].to_numpy(), np.arange(len(take))]
    per_robot = pd.Series(mine).groupby(take["robot"].to_numpy()).mean()
    mean = float(per_robot.mean())
    half = t_half_width(per_robot.to_numpy()) if len(per_robot) >= 2 else float("nan")
    empirical = float(np.mean(measured.counts))
    point = {
        "speed_rad_s": round(float(here["speed"].mean()), 4),
        "predicted_steps": round(mean, 4),
        "predicted_ci95": round(half, 4),
        "empirical_steps": round(empirical, 4),
        "visits": len(here),
        "rollouts": len(take),
        "robots": len(per_robot),
        "relative_error": round(mean / empirical - 1.0, 4),
    }
    return point, per_robot


def _summary(
    surface: str,
    points: list[dict[str, Any]],
    visits: pd.DataFrame,
    coverage: pd.DataFrame,
    settings: StoppingCurveSettings,
) -> dict[str, Any]:
    """One surface's counts: points judged and within the agreement, visits per mode."""
    judged = [p for p in points if p["visits"] >= settings.min_visits]
    good = [p for p in judged if abs(p["relative_error"]) <= settings.agreement]
    return {
        "n_points": len(points),
        "n_grid": settings.n_speeds,
        "judged_points": len(judged),
        "points_within_agreement": len(good),
        "share_within_agreement": round(len(good) / len(judged), 4) if judged else None,
        "top_speed_rad_s": round(float(visits["speed"].max()), 4),
        "stop_mode_visits": int((visits["mode"] == STOP).sum()),
        "rotate_mode_visits": int((visits["mode"] != STOP).sum()),
        "empty_bins_stop_mode": int(
            (coverage[STOP] == 0).sum() if STOP in coverage else settings.n_speeds
        ),
        "fewest_stop_mode_visits_moving": int(coverage[STOP].iloc[1:].min()),
        "burst_end_speeds_rad_s": burst_end_speeds(surface, settings),
    }


def surface_curve(surface: str, settings: StoppingCurveSettings) -> dict[str, Any]:
    """One surface's run and curve: points, per-robot predictions and coverage."""
    theta, visits = _visits(surface, settings)
    edges = np.linspace(0.0, float(visits["speed"].max()), settings.n_speeds + 1)
    visits["bin"] = np.clip(np.digitize(visits["speed"], edges[1:-1]), 0, settings.n_speeds - 1)
    coverage = (
        visits.groupby(["mode", "bin"]).size().unstack(0, fill_value=0)
        .reindex(range(settings.n_speeds), fill_value=0)
    )  # fmt: skip
    stop_visits = visits[visits["mode"] == STOP].reset_index(drop=True)
    rng = np.random.default_rng(settings.seed)
    points, robots = [], []
    for b in range(settings.n_speeds):
        here = stop_visits[stop_visits["bin"] == b]
        if here.empty:
            continue
        point, per_robot = _point(surface, here, theta, settings, rng)
        points.append({**point, "bin_low_rad_s": round(float(edges[b]), 4),
                       "bin_high_rad_s": round(float(edges[b + 1]), 4)})  # fmt: skip
        robots += [{"bin": b, "robot": int(r), "predicted_steps": float(v)}
                   for r, v in zip(per_robot.index.to_numpy(), per_robot.to_numpy(),
                                   strict=True)]  # fmt: skip
    return {
        "points": points,
        "robots": robots,
        "coverage": coverage,
        "summary": _summary(surface, points, visits, coverage, settings),
    }


def main(settings: StoppingCurveSettings) -> dict[str, Any]:
    out: dict[str, Any] = {}
    curves, robots, coverage = [], [], []
    for surface in progress(list(SURFACES), desc="stopping_curve surfaces", unit="surface"):
        curve = surface_curve(surface, settings)
        out[surface] = curve["points"]
        out[f"{surface}_summary"] = curve["summary"]
        curves += [{"surface": surface, **p} for p in curve["points"]]
        robots += [{"surface": surface, **r} for r in curve["robots"]]
        cov = curve["coverage"]
        for b in cov.index:
            row = cov.loc[b]
            coverage.append({"surface": surface, "bin": int(b),
                             "stop_mode_visits": int(row.get(0, 0)),
                             "rotate_mode_visits": int(row.get(1, 0))})  # fmt: skip
    features = settings.features()
    out["n_features"] = 2 * features.n_states
    out["n_active"] = settings.n_tilings
    out["agreement"] = settings.agreement
    out["min_visits"] = settings.min_visits
    out["control_period_s"] = settings.wheel().control_period_s
    out["tile_width_ticks"] = round(settings.max_ticks / settings.n_tiles, 4)
    out["settings"] = settings_record(settings)
    tables = {
        "curve.csv": pd.DataFrame(curves),
        "robots.csv": pd.DataFrame(robots),
        "coverage.csv": pd.DataFrame(coverage),
    }
    write_run_outputs(settings, "stopping_curve", out, tables, seed=settings.seed,
                      n_robots=settings.n_seeds)  # fmt: skip
    for surface in SURFACES:
        s = out[f"{surface}_summary"]
        print(f"{surface:<13} {s['points_within_agreement']}/{s['judged_points']} judged points "
              f"within {100 * settings.agreement:.0f}% ({s['n_points']} points)")  # fmt: skip
    return out
