"""The truths of the many questions: every visit's state restored and the targets rolled out.

At every ``truth_every``-th step of a stream (a *visit*) the :class:`~.run.HordeObserver` keeps
the wheel's state in :class:`Visits`; after the stream each visit is restored and the target
policy rolled out for K steps, γ_max^K ≤ ``truth_tail``: once for a deterministic π (the wheel
has no noise), and ``truth_rollouts`` times for π = b (frozen as it was, stratified on the
first action). The truth is the return G = Σ_k (Π_{j<k} γ_j) c_k, which the answer
V^π(s_t) = Σ_a π(a|s_t) Q(s_t, a) estimates (seed Sec. II: the demon's value of the question
q = ⟨r, z, γ, π⟩).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from experiments.many_questions.questions import SPEED_SCALE, QuestionSpec
from experiments.many_questions.settings import ManyQuestionsSettings
from horde.robot.behaviours import TaskQLearning, sample_actions
from horde.robot.encoding import seed_state
from horde.robot.truth import ActionPolicy, Trajectory, discounted_returns, hold, roll_out
from horde.robot.wheel import ROTATE, STOP, WheelBatch, WheelState, desired_mode

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
#: wheels per rollout batch (visits × rollouts), to bound the trajectories' memory
ROLLOUT_CHUNK = 4096


def task_behaviour(settings: ManyQuestionsSettings) -> TaskQLearning:
    """The seed's learned task behaviour with this experiment's ε and step size."""
    return TaskQLearning(epsilon=settings.epsilon, step_size=settings.behaviour_step_size)


@dataclass
class Visits:
    """The scored steps, one entry per visit: the wheel's physical state before a_t (speed,
    current, encoder residual), the reading, the level, the behaviour's Q-table (V, n_states,
    2) and b(·|s_t) (V, 2), and every answer V^π(s_t) before learning from step t (V, D)."""

    t: IntArray
    surface: list[str]
    wheel_speed: FloatArray
    current: FloatArray
    encoder_residual: FloatArray
    reading: IntArray
    level: IntArray
    behaviour_q: FloatArray
    behaviour: FloatArray
    prediction: FloatArray


def _policy_rollout(
    policy: str, visits: Visits, rows: NDArray[np.intp], repeats: int,
    settings: ManyQuestionsSettings, rng: np.random.Generator,
) -> Trajectory:  # fmt: skip
    """Roll ``policy`` out ``repeats`` times from each of the visits ``rows``."""
    wheel_rows = np.repeat(rows, repeats)
    n = wheel_rows.size
    wheels = WheelBatch(
        visits.surface[int(rows[0])], n, rng=rng,
        control_period_s=settings.wheel.control_period_s,
        encoder_noise=settings.wheel.encoder_noise,
    )  # fmt: skip
    t0, task = visits.t[wheel_rows], settings.task
    act: ActionPolicy
    if policy in ("STOP", "ROTATE"):  # the wheel has no noise: one rollout is exact
        act = hold(STOP if policy == "STOP" else ROTATE, n)
    elif policy == "task":

        def act(k: int, ticks: IntArray, levels: IntArray) -> IntArray:
            mode = desired_mode(t0 + k, task.rotate_steps, task.stop_steps)
            return np.asarray(mode, dtype=np.int64)

    else:  # the behaviour, frozen as it was at each visit, on the task's square wave
        frozen = task_behaviour(settings)
        frozen.reset(n, rng)
        frozen.q[...] = visits.behaviour_q[wheel_rows]
        # stratified on the first action: each visit's first half of rollouts start with STOP
        first_action = np.tile(np.repeat(np.array([STOP, ROTATE]), repeats // 2), rows.size)

        def act(k: int, ticks: IntArray, levels: IntArray) -> IntArray:
            if k == 0:
                return first_action
            mode = desired_mode(t0 + k, task.rotate_steps, task.stop_steps)
            state = seed_state(levels, mode)
            return sample_actions(frozen.probabilities(state, int(k)), rng.random(n))

    top = max(settings.gammas)  # K with γ_max^K ≤ truth_tail, at least 100 steps
    k = 1 if top == 0 else int(np.ceil(np.log(settings.truth_tail) / np.log(top)))
    start = WheelState(
        visits.wheel_speed[wheel_rows], visits.current[wheel_rows],
        visits.encoder_residual[wheel_rows],
    )  # fmt: skip
    trajectory = Trajectory()
    roll_out(wheels, start, act, max_steps=max(k, 100), observe=trajectory)
    return trajectory


def _returns(
    specs: Sequence[tuple[int, QuestionSpec]],
    trajectory: Trajectory,
    first_reading: IntArray,
    settings: ManyQuestionsSettings,
) -> dict[int, FloatArray]:
    """Every question's return on every rollout of the trajectory, by question index."""
    ticks = trajectory.array("ticks")
    steps = ticks.shape[0]
    ones = np.ones(ticks.shape)
    signals: dict[tuple[str, int], FloatArray] = {}
    out: dict[int, FloatArray] = {}
    for d, spec in specs:
        if spec.kind == "stop":
            continuation = (ticks != 0).astype(np.float64)
        elif spec.kind == "settle":
            before = np.vstack([first_reading[None, :], ticks[:-1]])
            continuation = (ticks > (1.0 + settings.settle_fraction) * before).astype(np.float64)
        if spec.kind in ("stop", "settle"):
            if np.any(continuation.prod(axis=0) > 0):
                raise RuntimeError(f"{spec.name}: a rollout of {steps} steps did not terminate")
            out[d] = discounted_returns(ones, continuation)
            continue
        key = (spec.signal, spec.level)
        if key not in signals:
            if spec.signal == "speed":
                signals[key] = ticks / SPEED_SCALE
            elif spec.signal == "current":
                signals[key] = trajectory.array("current")
            else:
                signals[key] = (trajectory.array("levels") >= spec.level).astype(np.float64)
        out[d] = discounted_sum(spec.gamma, signals[key])
    return out


def discounted_sum(gamma: float, signal: FloatArray) -> FloatArray:
    """Σ_k γ^k x_k per column of (K, n) ``signal``, the same bits on every CPU: the library's
    :func:`~horde.robot.truth.discounted_returns` with γ_k ≡ γ takes γ^k by repeated
    multiplication and sums row by row, in order (numpy's ``**`` and a BLAS product pick
    their SIMD kernel, and so their rounding, by the CPU)."""
    x = np.asarray(signal, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"signal must be (K, n); got shape {x.shape}")
    return discounted_returns(x, np.full_like(x, float(gamma)))


def ground_truths(
    visits: Visits,
    specs: Sequence[QuestionSpec],
    settings: ManyQuestionsSettings,
    seed: int | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Every question's truth at every visit, (V, D), and its Monte-Carlo standard error (0 for
    a deterministic π), from the master ``seed`` (``settings.seed`` unless told). One rollout
    batch per surface and target policy serves all of that policy's questions."""
    n_visits = visits.t.size
    truth = np.zeros((n_visits, len(specs)))
    standard_error = np.zeros((n_visits, len(specs)))
    master = settings.seed if seed is None else seed
    rng = np.random.default_rng(np.random.SeedSequence(master).spawn(2)[1])
    surfaces = np.array(visits.surface)
    for policy in dict.fromkeys(s.policy for s in specs):
        mine = [(d, s) for d, s in enumerate(specs) if s.policy == policy]
        m = 1 if policy != "b" else settings.truth_rollouts  # rollouts per visit
        chunk = max(1, ROLLOUT_CHUNK // m)
        for surface in dict.fromkeys(visits.surface):
            rows_all = np.flatnonzero(surfaces == surface)
            for lo in range(0, rows_all.size, chunk):
                rows = rows_all[lo : lo + chunk]
                trajectory = _policy_rollout(policy, visits, rows, m, settings, rng)
                first = np.repeat(visits.reading[rows], m)
                first_pi = visits.behaviour[rows]  # b(a|s_t): the strata's weights
                for d, g in _returns(mine, trajectory, first, settings).items():
                    if m == 1:
                        truth[rows, d] = g
                        continue
                    strata = g.reshape(rows.size, 2, m // 2)
                    truth[rows, d] = (first_pi * strata.mean(axis=2)).sum(axis=1)
                    variance = (first_pi**2 * strata.var(axis=2, ddof=1) / (m // 2)).sum(axis=1)
                    standard_error[rows, d] = np.sqrt(variance)
    return truth, standard_error
