"""Behaviour policies for a batch of B robots, with the exact probabilities b(a_t|s_t) that
the off-policy demons' ρ_t = π(a_t|s_t) / b(a_t|s_t) needs:

    p = behaviour.probabilities(state, t)          # (B, n_actions), rows sum to 1
    a = sample_actions(p, uniforms)                # (B,)
    behaviour.observe(state, a, task_reward, curiosity, next_state, t)

``state`` is (B,) ints (by default the seed's 2 · velocity_level + desired_mode), ``t`` the
step. Every behaviour mixes in ε of uniform exploration, so b(STOP|s) ≥ ε / n_actions
everywhere. The seed's task Q-learner and "rapid alternation" (Sec. III), uniform random,
curiosity-driven Q-learning on Eq. 1's reward and its blend with the task (Sec. II), and a
gradient bandit over behaviours. For checkpoints ``get_state()`` returns what a behaviour has
learnt or drawn (:mod:`horde._state`) and ``set_state`` takes it back after a ``reset`` of the
same batch size; a subclass with state of its own overrides both or declares ``stateless``.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any

import numpy as np

from horde._checks import check_index_array, check_number, check_positive_int
from horde._state import (
    FlatState,
    part_of,
    prefixed,
    restore_array,
    rng_state,
    saved_int,
    set_rng_state,
)
from horde._types import FloatArray, IntArray
from horde.portable_math import exp as portable_exp
from horde.robot.encoding import N_SEED_STATES


def sample_actions(probabilities: FloatArray, uniforms: FloatArray) -> IntArray:
    """Draw one action per row of ``probabilities`` (B, n_actions) from uniforms in [0, 1)."""
    cumulative = np.cumsum(probabilities, axis=1)
    actions = (uniforms[:, None] >= cumulative[:, :-1]).sum(axis=1)
    return actions.astype(np.int64)


class Behaviour(abc.ABC):
    """A batched behaviour policy b(·|s) over ``n_actions`` actions (2: STOP = 0, ROTATE = 1),
    with ``epsilon`` its uniform-exploration share and ``name`` a label for tables and plots."""

    n_actions: int = 2
    name: str = "behaviour"
    stateless: bool = False
    """True for a behaviour whose b(·|s_t) depends on nothing but (s_t, t): its state is empty."""

    def __init__(self, epsilon: float) -> None:
        self.epsilon = check_number("epsilon", epsilon, 0.0, 1.0)
        self.batch_size = 0

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        """Start B fresh robots. Learning behaviours forget what they learnt."""
        self.batch_size = check_positive_int("batch_size", batch_size)

    def _mix(self, greedy: FloatArray) -> FloatArray:
        return (1.0 - self.epsilon) * greedy + self.epsilon / self.n_actions

    @abc.abstractmethod
    def probabilities(self, state: IntArray, t: int) -> FloatArray:
        """b(·|s_t) for every robot: (B, n_actions), each row summing to 1."""

    def observe(
        self,
        state: IntArray,
        action: IntArray,
        task_reward: FloatArray,
        curiosity: FloatArray,
        next_state: IntArray,
        t: int,
    ) -> None:
        """Learn from one transition (a fixed behaviour ignores it)."""
        return None

    def get_state(self) -> FlatState:
        """What the behaviour has learnt or drawn since ``reset`` (see the module doc)."""
        if not self.stateless:
            raise TypeError(
                f"{type(self).__name__} cannot be checkpointed: it defines no get_state and "
                "set_state (define both, or declare stateless = True if it keeps no state)"
            )
        return {"batch_size": self.batch_size}

    def set_state(self, state: FlatState) -> None:
        """Continue from ``get_state()``'s result, after a ``reset`` of the same batch size."""
        self.get_state()  # the TypeError of a behaviour that cannot checkpoint
        if saved_int(state, "batch_size", 1) != self.batch_size:
            raise ValueError(
                f"batch_size must be this behaviour's {self.batch_size}; the state has "
                f"{state['batch_size']}"
            )


class UniformRandom(Behaviour):
    """Every action with probability 1 / n_actions."""

    name = "random"
    stateless = True

    def __init__(self) -> None:
        super().__init__(epsilon=1.0)

    def probabilities(self, state: IntArray, t: int) -> FloatArray:
        return np.full((state.shape[0], self.n_actions), 1.0 / self.n_actions)


class Alternation(Behaviour):
    """ROTATE for ``half_period`` steps from ``t = 0``, then STOP for ``half_period``, and again
    (1: the seed's "rapid alternation"; 50 at 10 Hz: the 5 s / 5 s square wave)."""

    stateless = True

    def __init__(self, half_period: int, epsilon: float = 0.05) -> None:
        super().__init__(epsilon)
        self.half_period = check_positive_int("half_period", half_period)
        self.name = f"alternate_{self.half_period}"
        self._rotate = self._mix(np.array([0.0, 1.0]))
        self._stop = self._mix(np.array([1.0, 0.0]))

    def probabilities(self, state: IntArray, t: int) -> FloatArray:
        row = self._rotate if (t // self.half_period) % 2 == 0 else self._stop
        return np.broadcast_to(row, (state.shape[0], self.n_actions))


class _EpsilonGreedyQLearning(Behaviour):
    """Tabular ε-greedy Q-learning, one table per robot, Q of shape (B, n_states, n_actions):

        Q(s_t, a_t) ← Q(s_t, a_t) + α_b [R_{t+1} + γ_b max_a Q(s_{t+1}, a) − Q(s_t, a_t)]

    Greedy ties are split evenly: b(·|s) = (1 − ε) / |argmax| + ε / n_actions, exactly.
    """

    def __init__(
        self, n_states: int, step_size: float, discount: float, epsilon: float, initial_value: float
    ) -> None:
        super().__init__(epsilon)
        self.n_states = check_positive_int("n_states", n_states)
        self.step_size = check_number("step_size", step_size, 0.0, 1.0, open_low=True)
        self.discount = check_number("discount", discount, 0.0, 1.0)
        self.initial_value = check_number("initial_value", initial_value)
        self.q = np.zeros((0, self.n_states, self.n_actions))

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        super().reset(batch_size, rng)
        self.q = np.full((self.batch_size, self.n_states, self.n_actions), self.initial_value)
        self._rows = np.arange(self.batch_size)

    def probabilities(self, state: IntArray, t: int) -> FloatArray:
        state = check_index_array("state", state, (self.batch_size,), self.n_states)
        q_s = self.q[self._rows, state]  # (B, n_actions)
        greedy = (q_s == q_s.max(axis=1, keepdims=True)).astype(float)
        greedy /= greedy.sum(axis=1, keepdims=True)
        return self._mix(greedy)

    @abc.abstractmethod
    def reward(self, task_reward: FloatArray, curiosity: FloatArray) -> FloatArray:
        """The reward this learner maximises."""

    def observe(
        self,
        state: IntArray,
        action: IntArray,
        task_reward: FloatArray,
        curiosity: FloatArray,
        next_state: IntArray,
        t: int,
    ) -> None:
        target = self.reward(task_reward, curiosity) + self.discount * self.q[
            self._rows, next_state
        ].max(axis=1)
        q_sa = self.q[self._rows, state, action]
        self.q[self._rows, state, action] = q_sa + self.step_size * (target - q_sa)

    def get_state(self) -> FlatState:
        return {"batch_size": self.batch_size, "q": self.q}

    def set_state(self, state: FlatState) -> None:
        restore_array(state, "q", self.q)


class TaskQLearning(_EpsilonGreedyQLearning):
    """The seed's task behaviour: ε-greedy Q-learning on the task reward alone."""

    def __init__(
        self,
        n_states: int = N_SEED_STATES,
        step_size: float = 0.5,
        discount: float = 0.0,
        epsilon: float = 0.05,
        initial_value: float = 0.0,
    ) -> None:
        super().__init__(n_states, step_size, discount, epsilon, initial_value)
        self.name = "square_wave_task"

    def reward(self, task_reward: FloatArray, curiosity: FloatArray) -> FloatArray:
        return task_reward


class CuriosityQLearning(_EpsilonGreedyQLearning):
    """ε-greedy Q-learning on (1 − w) · task reward + w · r_c / ``curiosity_scale``: ``weight``
    1 is the seed's curiosity-driven behaviour, below 1 its blend with "external reward"
    (Sec. II); ``curiosity_scale`` puts r_c on the task reward's scale."""

    def __init__(
        self,
        weight: float = 1.0,
        curiosity_scale: float = 1.0,
        n_states: int = N_SEED_STATES,
        step_size: float = 0.1,
        discount: float = 0.9,
        epsilon: float = 0.05,
        initial_value: float = 0.0,
    ) -> None:
        super().__init__(n_states, step_size, discount, epsilon, initial_value)
        self.weight = check_number("weight", weight, 0.0, 1.0)
        self.curiosity_scale = check_number("curiosity_scale", curiosity_scale, 0.0, open_low=True)
        self.name = "curiosity_q" if self.weight == 1.0 else f"blend_{self.weight:g}"

    def reward(self, task_reward: FloatArray, curiosity: FloatArray) -> FloatArray:
        return (1.0 - self.weight) * task_reward + self.weight * curiosity / self.curiosity_scale


class GradientBandit(Behaviour):
    """A gradient bandit over behaviours (Sutton & Barto 2018, §2.8).

    Every ``block_steps`` steps each robot draws arm k with probability softmax(H)_k and
    follows ``arms[k]`` for the block (so b(·|s) stays exact). The block's reward R is its mean
    curiosity reward over ``reward_scale``, and

        H_k ← H_k + α_H (R − R̄)(1{k = chosen} − softmax(H)_k),    then R̄ ← R̄ + (R − R̄) / n,

    with R̄ the mean reward of the n − 1 earlier blocks (R̄ = R at the first block).
    """

    def __init__(
        self,
        arms: Sequence[Behaviour],
        block_steps: int = 100,
        step_size: float = 0.1,
        reward_scale: float = 1.0,
        name: str = "curiosity_bandit",
    ) -> None:
        arms = list(arms)
        if not all(isinstance(a, Behaviour) for a in arms):
            bad = [type(a).__name__ for a in arms if not isinstance(a, Behaviour)]
            raise TypeError(f"arms must all be Behaviours; got {bad}")
        if len(arms) < 2:
            raise ValueError(f"arms must hold at least two Behaviours; got {len(arms)}")
        super().__init__(epsilon=min(a.epsilon for a in arms))
        self.arms = arms
        self.block_steps = check_positive_int("block_steps", block_steps)
        self.step_size = check_number("step_size", step_size, 0.0, open_low=True)
        self.reward_scale = check_number("reward_scale", reward_scale, 0.0, open_low=True)
        self.name = name

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        super().reset(batch_size, rng)
        for arm in self.arms:
            arm.reset(batch_size, rng)
        self._rng = rng
        self.preferences = np.zeros((self.batch_size, len(self.arms)))
        self._baseline = np.zeros(self.batch_size)
        self._blocks = 0
        self._block_reward = np.zeros(self.batch_size)
        self.chosen = np.zeros(self.batch_size, dtype=np.int64)
        self._choose()

    def arm_probabilities(self) -> FloatArray:
        """softmax(H) per robot, (B, n_arms)."""
        h = self.preferences - self.preferences.max(axis=1, keepdims=True)
        p = portable_exp(h)  # the same bits on every CPU, as np.exp's are not
        return p / p.sum(axis=1, keepdims=True)

    def _choose(self) -> None:
        self.chosen = sample_actions(self.arm_probabilities(), self._rng.random(self.batch_size))

    def probabilities(self, state: IntArray, t: int) -> FloatArray:
        per_arm = np.stack([arm.probabilities(state, t) for arm in self.arms], axis=1)
        return per_arm[np.arange(self.batch_size), self.chosen]

    def observe(
        self,
        state: IntArray,
        action: IntArray,
        task_reward: FloatArray,
        curiosity: FloatArray,
        next_state: IntArray,
        t: int,
    ) -> None:
        for arm in self.arms:
            arm.observe(state, action, task_reward, curiosity, next_state, t)
        self._block_reward += curiosity
        if (t + 1) % self.block_steps:
            return
        reward = self._block_reward / (self.block_steps * self.reward_scale)
        if self._blocks == 0:
            self._baseline = reward.copy()  # R̄_1 = R_1 (Sutton & Barto 2018, §2.8)
        advantage = reward - self._baseline  # R̄ of the blocks before this one
        pi = self.arm_probabilities()
        one_hot = np.zeros_like(pi)
        one_hot[np.arange(self.batch_size), self.chosen] = 1.0
        self.preferences += self.step_size * advantage[:, None] * (one_hot - pi)
        self._blocks += 1
        self._baseline += (reward - self._baseline) / self._blocks
        self._block_reward[:] = 0.0
        self._choose()

    def get_state(self) -> FlatState:
        state: dict[str, Any] = {
            "preferences": self.preferences,
            "baseline": self._baseline,
            "blocks": self._blocks,
            "block_reward": self._block_reward,
            "chosen": self.chosen,
            "rng": rng_state(self._rng),
        }
        for i, arm in enumerate(self.arms):
            state.update(prefixed(f"arm{i}", arm.get_state()))
        return state

    def set_state(self, state: FlatState) -> None:
        restore_array(state, "preferences", self.preferences)
        restore_array(state, "baseline", self._baseline)
        restore_array(state, "block_reward", self._block_reward)
        restore_array(state, "chosen", self.chosen)
        self._blocks = saved_int(state, "blocks")
        set_rng_state(self._rng, state.get("rng"), "rng")
        for i, arm in enumerate(self.arms):
            arm.set_state(part_of(f"arm{i}", state))
