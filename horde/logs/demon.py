r"""The seed's time-to-stop demon learnt from a robot's log, and the log's own stopping times.

What the demon learns from a log
--------------------------------
Row t gives the state s_t = 2 · level(velocity_t) + m_t (the seed's 16-bit state), the action
a_t and b(a_t|s_t); row t + 1 gives the next reading and s_{t+1}. The demon answers
q = ⟨r = 1, z = 0, γ = 1{v_wheel ≠ 0}, π = STOP⟩ with GQ(λ)
(:class:`horde.stopping.StoppingDemons`), so a log of T rows gives T − 1 updates. Where b
is unknown it is estimated from the log's own counts, b̂(a|s) = (n(s, a) + 1) / (n(s) + 2)
(Laplace's rule; see :func:`estimate_behaviour_probabilities`): ρ is then only as good as
that estimate.

Empirical stopping times from the log
-------------------------------------
For every step t at which STOP was sent, the log itself says how long the wheel took to stop if
STOP was then held: the k ≥ 1 with a_t = … = a_{t+k−1} = STOP and the first zero reading at
t + k (:func:`stopping_steps`). A STOP run that is broken by ROTATE, or by the end of the log,
before a zero reading is *censored* and gives no time. Averaged over every STOP step in state s
this is the every-visit Monte-Carlo estimate of Q(s, STOP), which is what a λ = 1 demon learns;
averaged over the first step of each STOP segment only, it is the stopping time from the
situation in which the STOP command began (:func:`empirical_stopping_times`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.encoding import N_SEED_STATES
from horde.logs.format import RobotLog
from horde.progress import progress
from horde.stopping import StoppingDemons
from horde.wheel import LEVEL_EDGES_COUNTS_PER_S, STOP

__all__ = [
    "ReplayResult",
    "StoppingTimes",
    "empirical_stopping_times",
    "estimate_behaviour_probabilities",
    "learn_stopping_demon",
    "stopping_steps",
    "velocity_levels",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
ProbabilitySource = Literal["auto", "log", "estimate", "estimate_given_previous"]
PROBABILITY_SOURCES: tuple[str, ...] = get_args(ProbabilitySource)


def velocity_levels(
    velocity: ArrayLike, edges: ArrayLike = LEVEL_EDGES_COUNTS_PER_S, stopped_below: float = 0.0
) -> IntArray:
    """The seed's velocity level 0..7 of each reading.

    Level 0 iff |velocity| ≤ ``stopped_below`` (the wheel is seen to stand still); otherwise
    1 + the number of ``edges`` (increasing, in the log's velocity unit; default the simulated
    wheel's, in counts/s) that |velocity| reaches. With the defaults this equals
    :func:`horde.wheel.velocity_level` of the simulator's readings.
    """
    e = np.asarray(edges, dtype=np.float64)
    if e.shape != (len(LEVEL_EDGES_COUNTS_PER_S),) or np.any(np.diff(e) <= 0) or e[0] <= 0:
        raise ValueError(
            f"edges must be {len(LEVEL_EDGES_COUNTS_PER_S)} positive increasing speeds; got {e}"
        )
    if not (math.isfinite(stopped_below) and 0.0 <= stopped_below < e[0]):
        raise ValueError(
            f"stopped_below must be in [0, {e[0]:g}) (below the first edge); got {stopped_below!r}"
        )
    speed = np.abs(np.asarray(velocity, dtype=np.float64))
    level = 1 + np.searchsorted(e, speed, side="right")
    return np.where(speed <= stopped_below, 0, level).astype(np.int64)


def seed_states(
    log: RobotLog, edges: ArrayLike = LEVEL_EDGES_COUNTS_PER_S, stopped_below: float = 0.0
) -> IntArray:
    """s_t = 2 · level(velocity_t) + m_t for every row (m_t = 0 without a desired mode)."""
    level = velocity_levels(log.velocity, edges, stopped_below)
    mode = np.zeros_like(level) if log.desired_mode is None else log.desired_mode
    return 2 * level + np.asarray(mode, dtype=np.int64)


def estimate_behaviour_probabilities(
    states: ArrayLike,
    actions: ArrayLike,
    n_states: int = N_SEED_STATES,
    prior: float = 1.0,
    given_previous_action: bool = False,
) -> FloatArray:
    """b̂(a_t|s_t) for every row from the log's counts: (n(s, a) + prior) / (n(s) + 2 · prior).

    The counts are over the whole log (an offline estimate of a stationary behaviour); with
    ``prior`` = 1 this is Laplace's rule, which keeps every estimate in (0, 1). With
    ``given_previous_action`` the counts are also split by a_{t−1} (none at t = 0): the right
    model of a behaviour that holds a command for many steps, whose b(STOP|s) is near 1 once
    it has begun to stop and near 0 before, where the plain counts would give a ρ that grows
    without bound over a STOP run.
    """
    s = np.asarray(states, dtype=np.int64)
    a = np.asarray(actions, dtype=np.int64)
    if s.shape != a.shape or s.ndim != 1:
        raise ValueError(f"states and actions must be 1-D of one shape; got {s.shape}, {a.shape}")
    if not (math.isfinite(prior) and prior > 0):
        raise ValueError(f"prior must be finite and > 0; got {prior!r}")
    context, n_context = s, n_states
    if given_previous_action:
        previous = np.concatenate([[2], a[:-1]])  # 2: no previous action
        context, n_context = 3 * s + previous, 3 * n_states
    counts = np.zeros((n_context, 2))
    np.add.at(counts, (context, a), 1.0)
    b_hat = (counts + prior) / (counts.sum(axis=1, keepdims=True) + 2.0 * prior)
    return np.asarray(b_hat[context, a], dtype=np.float64)


@dataclass(frozen=True)
class ReplayResult:
    """What the demon learnt from a log of T rows (T − 1 updates)."""

    states: IntArray
    """s_t for every row, (T,)"""
    stop_values: FloatArray
    """Q(s, STOP) for all 16 states after the update of step t, (T − 1, 16); the last row is
    the demon's final answer"""
    delta: FloatArray
    """δ_t, (T − 1,)"""
    rho: FloatArray
    """ρ_t = π(a_t|s_t) / b(a_t|s_t), (T − 1,)"""
    behaviour_probability: FloatArray
    """the b(a_t|s_t) used, (T − 1,)"""
    probability_source: str
    """``log`` (the log's own column) or ``estimate`` (from counts)"""


def learn_stopping_demon(
    log: RobotLog,
    alpha: float,
    eta: float,
    lam: float,
    *,
    probabilities: ProbabilitySource = "auto",
    edges: ArrayLike = LEVEL_EDGES_COUNTS_PER_S,
    stopped_below: float = 0.0,
) -> ReplayResult:
    """Run the seed's time-to-stop demon (GQ(λ), value function initially 0) over ``log``.

    Args:
        log: the robot's log.
        alpha, eta, lam: GQ(λ)'s α, η and λ.
        probabilities: where b(a_t|s_t) comes from: ``log`` (the column; every row must have
            one), ``estimate`` (:func:`estimate_behaviour_probabilities`),
            ``estimate_given_previous`` (the same, split by the previous action), or ``auto``
            (the log's if every row has one, else ``estimate``).
        edges, stopped_below: the velocity levels (see :func:`velocity_levels`).
    """
    if probabilities not in PROBABILITY_SOURCES:
        raise ValueError(
            f"probabilities must be one of {PROBABILITY_SOURCES}; got {probabilities!r}"
        )
    states = seed_states(log, edges, stopped_below)
    source = probabilities
    if source == "auto":
        source = "log" if log.has_probabilities else "estimate"
    if source == "log":
        if not log.has_probabilities:
            i = int(np.flatnonzero(np.isnan(log.behaviour_probability))[0])
            raise ValueError(
                f"probabilities='log' needs behaviour_probability on every row; row {i} has none "
                "(use probabilities='estimate')"
            )
        b = np.asarray(log.behaviour_probability, dtype=np.float64)
    else:
        b = estimate_behaviour_probabilities(
            states, log.action, given_previous_action=source == "estimate_given_previous"
        )
    demon = StoppingDemons(1, alpha, eta, lam)
    n = len(log) - 1
    stop_values = np.empty((n, N_SEED_STATES))
    delta = np.empty(n)
    action = np.asarray(log.action, dtype=np.int64)
    # γ_{t+1} = 1{reading_{t+1} ≠ 0}
    reading = (velocity_levels(log.velocity, edges, stopped_below) != 0).astype(np.int64)
    for t in progress(range(n), desc="replay", unit="step", leave=False):
        now, after = slice(t, t + 1), slice(t + 1, t + 2)
        delta[t] = demon.update(states[now], action[now], b[now], reading[after], states[after])[0]
        stop_values[t] = demon.stop_values()[0]
    rho = (action[:n] == STOP) / b[:n]
    return ReplayResult(states, stop_values, delta, rho, b[:n].copy(), source)


def stopping_steps(
    log: RobotLog, edges: ArrayLike = LEVEL_EDGES_COUNTS_PER_S, stopped_below: float = 0.0
) -> FloatArray:
    """For every row t: the k ≥ 1 steps to the first zero reading while STOP is held from t.

    NaN where a_t is not STOP or the STOP run is censored (ROTATE, or the log's end, comes
    before a zero reading). Shape (T,).
    """
    stopped = velocity_levels(log.velocity, edges, stopped_below) == 0
    action = np.asarray(log.action)
    k = np.full(len(log), np.nan)
    for t in range(len(log) - 2, -1, -1):
        if action[t] != STOP:
            continue
        if stopped[t + 1]:
            k[t] = 1.0
        elif not np.isnan(k[t + 1]):  # a_{t+1} = STOP and its run reaches a zero reading
            k[t] = 1.0 + k[t + 1]
    return k


@dataclass(frozen=True)
class StoppingTimes:
    """Empirical stopping times in one state, measured from a log."""

    state: int
    every_visit_mean: float
    """mean k over every uncensored STOP step in the state (NaN if none): what λ = 1 learns"""
    every_visit_n: int
    censored_n: int
    """STOP steps in the state whose run was censored"""
    segment_start_mean: float
    """mean k over the first steps of STOP segments that begin in the state (NaN if none)"""
    segment_start_n: int


def empirical_stopping_times(
    log: RobotLog,
    rows: slice | NDArray[np.bool_] | None = None,
    edges: ArrayLike = LEVEL_EDGES_COUNTS_PER_S,
    stopped_below: float = 0.0,
) -> list[StoppingTimes]:
    """Every state's empirical stopping time from the log's STOP segments (16 entries).

    ``rows`` restricts the visits counted (e.g. the last half of one surface's stretch); the
    runs may continue past it.
    """
    k = stopping_steps(log, edges, stopped_below)
    states = seed_states(log, edges, stopped_below)
    action = np.asarray(log.action)
    start = (action == STOP) & np.concatenate([[True], action[:-1] != STOP])
    keep = np.ones(len(log), dtype=bool)
    if rows is not None:
        keep = np.zeros(len(log), dtype=bool)
        keep[rows] = True
    out = []
    for s in range(N_SEED_STATES):
        visit = keep & (states == s) & (action == STOP)
        done = visit & ~np.isnan(k)
        first = done & start
        out.append(
            StoppingTimes(
                state=s,
                every_visit_mean=float(k[done].mean()) if done.any() else math.nan,
                every_visit_n=int(done.sum()),
                censored_n=int((visit & np.isnan(k)).sum()),
                segment_start_mean=float(k[first].mean()) if first.any() else math.nan,
                segment_start_n=int(first.sum()),
            )
        )
    return out
