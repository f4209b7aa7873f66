"""Physical ground truths, measured by restoring recorded wheel states in a
:class:`~horde.robot.wheel.WheelBatch` and rolling them forward (no learning).

:func:`roll_out` is the one rollout loop (a policy π, an observer, a terminal condition);
:func:`stopping_steps` is it with π = STOP until the first zero reading, the return of the
seed's q = ⟨r = 1, z = 0, γ = 1{reading ≠ 0}, π = STOP⟩; a new question records a rollout with
:class:`Trajectory` and reduces it with :func:`discounted_returns`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde._checks import check_positive_int
from horde._types import FloatArray, IntArray
from horde.robot.wheel import (
    ROTATE,
    STOP,
    Surface,
    WheelBatch,
    WheelState,
    rest_state,
    steady_state,
)

ActionPolicy = Callable[[int, IntArray, IntArray], ArrayLike]
"""π for a rollout: ``(k, ticks_k, levels_k) → actions`` for step k (ticks/levels of the
reading before it; zeros at k = 0, as after :meth:`WheelBatch.reset`)."""
StepObserver = Callable[[int, IntArray, IntArray, dict[str, FloatArray]], None]
"""Called after rollout step k with ``(k, ticks, levels, {"wheel_speed", "current"})``; the
arrays are the wheel's own buffers: copy what you keep."""


def hold(action: int, n: int) -> ActionPolicy:
    """The constant policy that takes ``action`` on every one of ``n`` wheels."""
    actions = np.full(n, action, np.int64)
    return lambda k, ticks, levels: actions


def roll_out(
    wheels: WheelBatch,
    start: WheelState,
    policy: ActionPolicy,
    *,
    max_steps: int,
    terminal: Callable[[IntArray], NDArray[np.bool_]] | None = None,
    observe: StepObserver | None = None,
) -> IntArray:
    """Restore ``start`` in ``wheels`` and follow ``policy`` for up to ``max_steps`` steps.

    Returns per wheel the step k ≥ 1 at which ``terminal(ticks)`` first held, −1 if never. With
    a ``terminal`` it ends once every wheel met it (a RuntimeError if not within ``max_steps``).
    """
    check_positive_int("max_steps", max_steps)
    wheels.reset(start)
    n = wheels.batch_size
    ended = np.full(n, -1, np.int64)
    ticks: IntArray = np.zeros(n, np.int64)
    levels: IntArray = np.zeros(n, np.int64)
    for k in range(1, max_steps + 1):
        ticks, levels, info = wheels.step(policy(k - 1, ticks, levels))
        if observe is not None:
            observe(k - 1, ticks, levels, info)
        if terminal is not None:
            ended[(ended < 0) & terminal(ticks)] = k
            if np.all(ended > 0):
                return ended
    if terminal is not None:
        raise RuntimeError(
            f"a wheel on {wheels.params.surface.name!r} did not reach the terminal condition "
            f"within max_steps={max_steps}"
        )
    return ended


def stopping_steps(wheels: WheelBatch, start: WheelState, max_steps: int = 10_000) -> IntArray:
    """Per wheel: the steps k ≥ 1 to the first zero reading with STOP held from ``start``."""
    stop = hold(STOP, wheels.batch_size)
    return roll_out(wheels, start, stop, max_steps=max_steps, terminal=lambda ticks: ticks == 0)


@dataclass
class Trajectory:
    """A :data:`StepObserver` that keeps every step of a rollout; arrays (K, n) on demand."""

    ticks: list[IntArray] = field(default_factory=list)
    levels: list[IntArray] = field(default_factory=list)
    wheel_speed: list[FloatArray] = field(default_factory=list)
    current: list[FloatArray] = field(default_factory=list)

    def __call__(self, k: int, ticks: IntArray, levels: IntArray, info: dict[str, Any]) -> None:
        self.ticks.append(ticks.copy())
        self.levels.append(levels.copy())
        self.wheel_speed.append(np.array(info["wheel_speed"]))
        self.current.append(np.array(info["current"]))

    def array(self, name: str) -> NDArray[Any]:
        """One recorded field as a (K, n) array."""
        return np.stack(getattr(self, name))


def discounted_returns(cumulants: ArrayLike, continuations: ArrayLike) -> FloatArray:
    """G = Σ_k (Π_{j<k} γ_j) c_k per column of (K, n) cumulants c_k and continuations γ_k
    (γ_k follows step k's cumulant; c = 1, γ_k = 1{reading_k ≠ 0} gives the stopping count)."""
    c = np.asarray(cumulants, dtype=np.float64)
    g = np.asarray(continuations, dtype=np.float64)
    if c.shape != g.shape or c.ndim != 2:
        raise ValueError(
            f"cumulants and continuations must be (K, n) of one shape; got {c.shape}, {g.shape}"
        )
    weight = np.vstack([np.ones((1, c.shape[1])), np.cumprod(g, axis=0)[:-1]])
    return np.asarray((weight * c).sum(axis=0), dtype=np.float64)


def visit_means(
    values: ArrayLike,
    robot: ArrayLike,
    n_robots: int,
    state: ArrayLike | None = None,
    n_states: int = 1,
) -> tuple[FloatArray, IntArray]:
    """Per robot (and state): the mean of ``values`` over its visits (NaN if none) and the
    visit counts, (n_robots, n_states), or (n_robots,) with ``state`` None. The every-visit
    Monte-Carlo target of a λ = 1 demon; one entry per visit in each argument."""
    robot_arr = np.asarray(robot, dtype=np.int64)
    cell = robot_arr if state is None else robot_arr * n_states + np.asarray(state, np.int64)
    size = n_robots * n_states
    sums = np.bincount(cell, weights=np.asarray(values, dtype=np.float64), minlength=size)
    counts = np.bincount(cell, minlength=size)
    with np.errstate(invalid="ignore", divide="ignore"):
        means = sums / counts
    if state is None:
        return means, counts
    return means.reshape(n_robots, n_states), counts.reshape(n_robots, n_states)


@dataclass(frozen=True)
class StoppingTime:
    """Empirical stopping steps over sensor-noise seeds (the demon's return)."""

    surface: str
    mean: float
    std: float
    counts: tuple[int, ...]
    """Per seed: steps k ≥ 1 from taking STOP to the first zero reading, counting it."""
    control_period_s: float


def empirical_stopping_steps(
    surface: str | Surface = "wood",
    start: WheelState | None = None,
    *,
    n_seeds: int = 10,
    noise: float = 0.0,
    control_period: float = 0.1,
    seed: int = 0,
    max_steps: int = 10_000,
    **overrides: Any,
) -> StoppingTime:
    """Per seed, the steps k ≥ 1 to the first zero reading with STOP held (:func:`stopping_steps`).

    From ``start`` ((1,) or (n_seeds,); default the analytic steady ROTATE speed with each
    seed's encoder phase uniform in [0, 1)); seeds differ in phase and encoder noise (``noise``,
    the relative std). ``overrides`` go to :func:`horde.robot.wheel.make_params`.
    """
    if int(n_seeds) != n_seeds or n_seeds < 1:
        raise ValueError(f"n_seeds must be a positive integer, got {n_seeds!r}")
    rng = np.random.default_rng(seed)
    batch = WheelBatch(
        surface, n_seeds, rng=rng, control_period_s=control_period, encoder_noise=noise, **overrides
    )
    params = batch.params
    if start is None:
        s = steady_state(params, n_seeds)
        s = s._replace(encoder_residual=rng.uniform(0.0, 1.0, n_seeds))
    else:
        s = WheelState(
            *(np.broadcast_to(np.asarray(f, dtype=np.float64), (n_seeds,)).copy() for f in start)
        )
    counts = stopping_steps(batch, s, max_steps)
    return StoppingTime(
        surface=params.surface.name,
        mean=float(counts.mean()),
        std=float(counts.std()),
        counts=tuple(int(c) for c in counts),
        control_period_s=control_period,
    )


def reachable_levels(surface: str, control_period_s: float = 0.1) -> list[int]:
    """The levels, sorted with 0, seen spinning up from rest (200 steps of ROTATE) and stopping
    from the steady full speed (STOP until the reading is 0)."""
    wheel = WheelBatch(surface, 1, control_period_s=control_period_s)
    seen = Trajectory()
    roll_out(wheel, rest_state(1), hold(ROTATE, 1), max_steps=200, observe=seen)
    start = steady_state(wheel.params, 1)
    roll_out(wheel, start, hold(STOP, 1), max_steps=2000, terminal=lambda t: t == 0, observe=seen)
    return sorted({0, *(int(level[0]) for level in seen.levels)})
