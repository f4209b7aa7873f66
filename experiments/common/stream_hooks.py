"""The hooks of the one stream loop (:mod:`experiments.common.stream`), and what they see.

The demon's features (:class:`DemonFeatures`, the seed's :data:`SEED_FEATURES`), the step
every observer sees (:class:`StreamStep`), the observer base class, extra curiosity
(:class:`CuriositySource`) and the divergence guard. :mod:`experiments.common.stream`
re-exports them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from experiments.common.settings import Phase
from horde._state import FlatState, restore_array
from horde._types import FloatArray, IntArray
from horde.robot.behaviours import Behaviour
from horde.robot.encoding import N_MODES, N_SEED_STATES
from horde.robot.stopping import Learner, StoppingDemons
from horde.robot.wheel import WheelState

__all__ = [
    "SEED_FEATURES",
    "CuriositySource",
    "DemonFeatures",
    "DivergenceGuard",
    "SeedFeatures",
    "StreamObserver",
    "StreamStep",
]


class DemonFeatures(Protocol):
    """The demon's state features: ``n_states`` and the active indices of each robot's state."""

    @property
    def n_states(self) -> int:
        """The size of the state block (the demon has n_states · 2 features)."""
        ...

    def encode(
        self, reading: IntArray, level: IntArray, mode: IntArray, previous_action: IntArray
    ) -> IntArray:
        """Active state indices in [0, n_states), (B,) or (B, k), from the reading at t (ticks
        per step; 0 at t = 0), the velocity level, the desired mode (a scalar for the whole
        batch) and the previous action a_{t−1} (B,) (STOP at t = 0). Return a new array: the
        inputs are the wheel's buffers."""
        ...


@dataclass(frozen=True)
class SeedFeatures:
    """The seed's 16 states, one active: s = 2 · level + mode."""

    n_states: int = N_SEED_STATES

    def encode(
        self, reading: IntArray, level: IntArray, mode: IntArray, previous_action: IntArray
    ) -> IntArray:
        # the wheel's levels and the square wave's modes are in range by construction, and the
        # demons check every index they are given, so this skips seed_state's checks
        return np.asarray(N_MODES * level + mode, dtype=np.int64)


SEED_FEATURES = SeedFeatures()


@dataclass
class StreamStep:
    """Everything about step t of the batch; arrays (B,), owned by the loop (copy to keep)."""

    t: int
    surface: str
    level: IntArray
    mode: IntArray
    state: IntArray
    """the seed state s_t the behaviour saw"""
    demon_state: IntArray
    """the demon's active state indices at t"""
    action: IntArray
    probabilities: FloatArray
    """b(·|s_t), (B, n_actions)"""
    behaviour_probability: FloatArray
    """b(a_t|s_t)"""
    before: WheelState
    """the wheel's physical state before a_t"""
    reading: IntArray
    """the velocity reading (ticks) at t + 1"""
    next_level: IntArray
    next_mode: IntArray
    next_state: IntArray
    next_demon_state: IntArray
    wheel_speed: FloatArray
    """the true wheel speed at t + 1 [rad/s]"""
    current: FloatArray
    """the true motor current at t + 1 [A]"""
    encoder_residual: FloatArray
    """the encoder's fractional count at t + 1"""
    task_reward: FloatArray
    delta: FloatArray
    curiosity: FloatArray
    """r_c as the behaviour received it (the demon's ‖Δθ‖ plus every extra source's)"""
    demons: StoppingDemons


class StreamObserver:
    """Sees the stream; override what you need (every method is a no-op here)."""

    def on_start(self, total_steps: int, batch_size: int, n_states: int) -> None:
        """Before step 0."""

    def on_step(self, step: StreamStep) -> None:
        """After step t's learning (and any divergence reset)."""

    def on_phase_end(self, index: int, phase: Phase, behaviour: Behaviour) -> None:
        """After the last step of phase ``index``."""


class CuriositySource(Protocol):
    """An extra contributor to r_c, e.g. demons whose learning never settles."""

    def start(self, batch_size: int, n_features: int, rng: np.random.Generator) -> None:
        """Before step 0, with its own random stream."""
        ...

    def step(self, step: StreamStep) -> FloatArray:
        """Learn from the step (``step.curiosity`` not yet set); return each robot's share."""
        ...


class DivergenceGuard:
    """A demon whose |θ| exceeds ``bound`` has diverged: its learner rows are reset to 0 (so the
    batch's arithmetic stays finite) and ``diverged_at[b]`` keeps the first such step (−1)."""

    def __init__(self, bound: float) -> None:
        if not bound > 0:
            raise ValueError(f"bound must be > 0; got {bound!r}")
        self.bound = bound
        self.diverged_at: IntArray = np.zeros(0, np.int64)

    def start(self, batch_size: int) -> None:
        self.diverged_at = np.full(batch_size, -1, np.int64)

    def get_state(self) -> FlatState:
        return {"diverged_at": self.diverged_at}

    def set_state(self, state: FlatState) -> None:
        restore_array(state, "diverged_at", self.diverged_at)

    def check(self, t: int, learner: Learner) -> None:
        blown = np.abs(learner.theta).max(axis=1) > self.bound
        if blown.any():
            self.diverged_at[blown & (self.diverged_at < 0)] = t
            for name in ("theta", "w", "e"):
                weights = getattr(learner, name, None)
                if weights is not None:
                    weights[blown] = 0.0
