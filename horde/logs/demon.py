r"""The seed's time-to-stop demon learnt from a robot's log, and the log's own stopping times.

Row t gives s_t = 2 · level(velocity_t) + m_t (the seed's 16 states), a_t and b(a_t|s_t); the
demon answers q = ⟨r = 1, z = 0, γ = 1{v_wheel ≠ 0}, π = STOP⟩ with GQ(λ)
(:class:`horde.robot.stopping.StoppingDemons`): T rows give T − 1 updates.

The log's own stopping time at a STOP step t is the k ≥ 1 with a_t = … = a_{t+k−1} = STOP and
the first zero reading at t + k; a STOP run broken by ROTATE or the log's end first is
*censored*. Averaged over every STOP step in s it is the every-visit Monte-Carlo estimate of
Q(s, STOP), what a λ = 1 demon learns; over the first steps of STOP segments only, the stopping
time from where the STOP command began.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.logs.format import FloatArray, IntArray, RobotLog
from horde.progress import progress
from horde.robot.encoding import N_SEED_STATES
from horde.robot.stopping import StoppingDemons
from horde.robot.wheel import LEVEL_EDGES_COUNTS_PER_S, STOP

ProbabilitySource = Literal["auto", "log", "estimate", "estimate_given_previous"]
PROBABILITY_SOURCES: tuple[str, ...] = get_args(ProbabilitySource)
TraceKind = Literal["retrace", "importance"]
TRACES: tuple[str, ...] = get_args(TraceKind)
EDGES = LEVEL_EDGES_COUNTS_PER_S


def velocity_levels(
    velocity: ArrayLike, edges: ArrayLike = EDGES, stopped_below: float = 0.0
) -> IntArray:
    """The seed's velocity level 0..7 of each reading: 0 iff |velocity| ≤ ``stopped_below``,
    else 1 + the number of ``edges`` (6 increasing speeds in the log's unit, by default the
    simulated wheel's in counts/s) that |velocity| reaches (the defaults give
    :func:`horde.robot.wheel.velocity_level` of the simulator's readings)."""
    e = np.asarray(edges, dtype=np.float64)
    if e.shape != (len(EDGES),) or np.any(np.diff(e) <= 0) or e[0] <= 0:
        raise ValueError(f"edges must be {len(EDGES)} positive increasing speeds; got {e}")
    if not (math.isfinite(stopped_below) and 0.0 <= stopped_below < e[0]):
        raise ValueError(
            f"stopped_below must be in [0, {e[0]:g}) (below the first edge); got {stopped_below!r}"
        )
    speed = np.abs(np.asarray(velocity, dtype=np.float64))
    level = 1 + np.searchsorted(e, speed, side="right")
    return np.where(speed <= stopped_below, 0, level).astype(np.int64)


def seed_states(log: RobotLog, edges: ArrayLike = EDGES, stopped_below: float = 0.0) -> IntArray:
    """s_t = 2 · level(velocity_t) + m_t for every row (m_t = 0 without a desired mode)."""
    level = velocity_levels(log.velocity, edges, stopped_below)
    mode = np.zeros_like(level) if log.desired_mode is None else log.desired_mode
    return 2 * level + np.asarray(mode, dtype=np.int64)


def estimate_behaviour_probabilities(
    states: ArrayLike,
    actions: ArrayLike,
    n_states: int = N_SEED_STATES,
    given_previous_action: bool = False,
) -> FloatArray:
    """b̂(a_t|s_t) = (n(s, a) + 1) / (n(s) + 2) from the whole log's counts (Laplace's rule).

    ``given_previous_action`` also splits the counts by a_{t−1}: the model of a behaviour that
    holds a command for many steps (b(STOP|s) near 1 once it has begun to stop, near 0 before),
    where plain counts give a ρ that grows without bound over a STOP run.
    """
    s = np.asarray(states, dtype=np.int64)
    a = np.asarray(actions, dtype=np.int64)
    if s.shape != a.shape or s.ndim != 1:
        raise ValueError(f"states and actions must be 1-D of one shape; got {s.shape}, {a.shape}")
    context, n_context = s, n_states
    if given_previous_action:
        previous = np.concatenate([[2], a[:-1]])  # 2: no previous action
        context, n_context = 3 * s + previous, 3 * n_states
    counts = np.zeros((n_context, 2))
    np.add.at(counts, (context, a), 1.0)
    b_hat = (counts + 1.0) / (counts.sum(axis=1, keepdims=True) + 2.0)
    return np.asarray(b_hat[context, a], dtype=np.float64)


@dataclass(frozen=True)
class ReplayResult:
    """What the demon learnt from a log of T rows: s_t (T,); after each of the T − 1 updates,
    Q(s, STOP) of the ``recorded_states`` (T − 1, len(recorded_states); by default all 16), δ_t,
    ρ_t = π(a_t|s_t) / b(a_t|s_t) and the b(a_t|s_t) of the log (T − 1,); and where b came from
    (``log``, its own column, or an estimate); ``trace``, the κ_t the trace decayed by
    (:func:`learn_stopping_demon`). When only some states are recorded, the state
    of the largest |Q(s, STOP)| after each update and that Q (T − 1,) stand for all 16 in
    :func:`horde.logs.advice.check_divergence`, and ``final_stop_values`` (16,) holds every
    state's Q(s, STOP) after the last update."""

    states: IntArray
    stop_values: FloatArray
    delta: FloatArray
    rho: FloatArray
    behaviour_probability: FloatArray
    probability_source: str
    recorded_states: tuple[int, ...] = tuple(range(N_SEED_STATES))
    extreme_state: IntArray | None = None
    extreme_value: FloatArray | None = None
    final_stop_values: FloatArray | None = None
    trace: str = "importance"


def behaviour_probabilities(
    log: RobotLog, states: ArrayLike, probabilities: ProbabilitySource = "auto"
) -> tuple[FloatArray, str]:
    """b(a_t|s_t) of every row, and the source it came from (``auto`` resolved: ``log`` if
    every row has one, else ``estimate_given_previous``); see :func:`learn_stopping_demon`."""
    if probabilities not in PROBABILITY_SOURCES:
        raise ValueError(
            f"probabilities must be one of {PROBABILITY_SOURCES}; got {probabilities!r}"
        )
    source = probabilities
    if source == "auto":
        source = "log" if log.has_probabilities else "estimate_given_previous"
    if source == "log":
        if not log.has_probabilities:
            i = int(np.flatnonzero(np.isnan(log.behaviour_probability))[0])
            raise ValueError(
                f"probabilities='log' needs behaviour_probability on every row; row {i} has none "
                "(use probabilities='estimate_given_previous')"
            )
        return np.asarray(log.behaviour_probability, dtype=np.float64), source
    b = estimate_behaviour_probabilities(
        states, log.action, given_previous_action=source == "estimate_given_previous"
    )
    return b, source


def learn_stopping_demon(
    log: RobotLog,
    alpha: float,
    eta: float,
    lam: float,
    *,
    probabilities: ProbabilitySource = "auto",
    edges: ArrayLike = EDGES,
    stopped_below: float = 0.0,
    record: Sequence[int] | None = None,
    trace: TraceKind = "importance",
) -> ReplayResult:
    """Run the seed's time-to-stop demon (GQ(λ) with α, η, λ; θ = 0 at first) over ``log``.

    ``probabilities`` is where b(a_t|s_t) comes from: ``log`` (the column, on every row),
    ``estimate`` (:func:`estimate_behaviour_probabilities`), ``estimate_given_previous`` (split
    by the previous action) or ``auto`` (``log`` if every row has one, else
    ``estimate_given_previous``: a robot's behaviour mostly holds its command, and plain counts
    then give a huge ρ where STOP begins).
    ``edges``, ``stopped_below``: the velocity levels (:func:`velocity_levels`). ``record``:
    the states whose Q(s, STOP) is kept after every update (default all 16; one keeps a long
    log's result small).

    ``trace``: what the trace e_t = φ_t + γ_t λ κ_t e_{t−1} decays by. ``importance``:
    κ_t = ρ_t = π(a_t|s_t)/b(a_t|s_t) (GQ(λ), Maei & Sutton 2010). ``retrace``:
    κ_t = min(1, ρ_t) (Retrace, Munos et al. 2016), which for π = STOP deterministic is
    1{a_t = STOP} whatever b is: GQ(λ) fed min(1, ρ_t) in place of ρ_t (at η = 0, or λ = 1
    where the gradient correction vanishes, this is Retrace's GQ exactly), i.e. b = 1 on STOP
    steps. b then matters only to ``importance``.
    """
    if trace not in TRACES:
        raise ValueError(f"trace must be one of {TRACES}; got {trace!r}")
    states = seed_states(log, edges, stopped_below)
    b, source = behaviour_probabilities(log, states, probabilities)
    b_learnt = b if trace == "importance" else np.ones_like(b)  # min(1, 1/b) = 1 = π/1
    demon = StoppingDemons(1, alpha, eta, lam)
    n = len(log) - 1
    action = np.asarray(log.action, dtype=np.int64)
    # γ_{t+1} = 1{reading_{t+1} ≠ 0}
    reading = (velocity_levels(log.velocity, edges, stopped_below) != 0).astype(np.int64)
    recorded = tuple(range(N_SEED_STATES)) if record is None else tuple(record)
    stop_values = np.empty((n, len(recorded)))
    delta = np.empty(n)
    extreme_state = np.zeros(n, np.int64)
    extreme_value = np.zeros(n)
    chunk = 1 << 16  # one fused call per chunk: the progress bar moves on a long log
    bar = progress(total=n, desc="replay", unit="step", leave=False)
    values = np.zeros((1, 1, N_SEED_STATES))
    for t in range(0, n, chunk):
        now, after = slice(t, min(t + chunk, n)), slice(t + 1, min(t + chunk, n) + 1)
        d, values = demon.update_sequence(
            states[now], action[now], b_learnt[now], reading[after], states[after]
        )
        delta[now], stop_values[now] = d[:, 0], values[:, 0, list(recorded)]
        extreme_state[now] = np.argmax(np.abs(values[:, 0]), axis=1)  # the first NaN, if any
        extreme_value[now] = np.take_along_axis(values[:, 0], extreme_state[now, None], 1)[:, 0]
        bar.update(now.stop - now.start)
    bar.close()
    rho = (action[:n] == STOP) / b[:n]
    return ReplayResult(
        states, stop_values, delta, rho, b[:n].copy(), source, recorded,
        extreme_state, extreme_value, values[-1, 0].copy(), trace,
    )  # fmt: skip


def stopping_steps(
    log: RobotLog, edges: ArrayLike = EDGES, stopped_below: float = 0.0
) -> FloatArray:
    """For every row t, the k ≥ 1 steps to the first zero reading while STOP is held from t;
    NaN where a_t is not STOP or the run is censored. Shape (T,).

    k_t = j − t for j the first row after t whose reading is zero, if a_t, …, a_{j−1} are all
    STOP (the first row at or after t whose action is not STOP comes at j or later); one pass
    of reversed running minima, no loop over the rows."""
    stopped = velocity_levels(log.velocity, edges, stopped_below) == 0
    action = np.asarray(log.action)
    n = len(log)
    rows = np.arange(n)
    never = n + 1  # "no such row"
    # the first zero reading strictly after t, and the first non-STOP action at or after t
    zero_at = np.where(stopped, rows, never)
    next_zero = np.append(np.minimum.accumulate(zero_at[::-1])[::-1][1:], never)
    other_at = np.where(action != STOP, rows, never)
    next_other = np.minimum.accumulate(other_at[::-1])[::-1]
    held = (action == STOP) & (next_zero < never) & (next_other >= next_zero)
    held[n - 1] = False  # the last row has no next reading
    return np.where(held, (next_zero - rows).astype(np.float64), np.nan)


@dataclass(frozen=True)
class StoppingTimes:
    """A state's empirical stopping times in a log: the mean k (NaN if none) and count of its
    uncensored STOP steps (what λ = 1 learns), of its censored ones, and of the first steps of
    the STOP segments that begin in it."""

    state: int
    every_visit_mean: float
    every_visit_n: int
    censored_n: int
    segment_start_mean: float
    segment_start_n: int


@dataclass(frozen=True)
class StopSteps:
    """What every state's stopping times are counted from, computed once per log: k_t
    (:func:`stopping_steps`), s_t (:func:`seed_states`), whether a_t is STOP and whether row t
    begins a STOP segment."""

    k: FloatArray
    states: IntArray
    is_stop: NDArray[np.bool_]
    segment_start: NDArray[np.bool_]

    @classmethod
    def of(cls, log: RobotLog, edges: ArrayLike = EDGES, stopped_below: float = 0.0) -> StopSteps:
        is_stop = np.asarray(log.action) == STOP
        start = is_stop & np.concatenate([[True], ~is_stop[:-1]])
        k = stopping_steps(log, edges, stopped_below)
        return cls(k, seed_states(log, edges, stopped_below), is_stop, start)

    def times(self, rows: slice | NDArray[np.bool_] | None = None) -> list[StoppingTimes]:
        """Every state's stopping times (16 entries) over the STOP visits in ``rows`` (a slice
        reads only its rows: a long log's stretches cost their own length, not the log's)."""
        part = slice(None) if rows is None else rows
        k, states = self.k[part], self.states[part]
        is_stop, start = self.is_stop[part], self.segment_start[part]
        out = []
        for s in range(N_SEED_STATES):
            visit = (states == s) & is_stop
            done = visit & ~np.isnan(k)
            censored = int((visit & ~done).sum())
            out.append(StoppingTimes(s, *_mean_n(k[done]), censored, *_mean_n(k[done & start])))
        return out


def empirical_stopping_times(
    log: RobotLog,
    rows: slice | NDArray[np.bool_] | None = None,
    edges: ArrayLike = EDGES,
    stopped_below: float = 0.0,
) -> list[StoppingTimes]:
    """Every state's empirical stopping times (16 entries), counting the STOP visits in
    ``rows`` only (default all), whose runs may continue past them (for many ``rows`` of one
    log, :class:`StopSteps` computes the log's part once)."""
    return StopSteps.of(log, edges, stopped_below).times(rows)


def _mean_n(k: FloatArray) -> tuple[float, int]:
    return (float(k.mean()) if k.size else math.nan), k.size
