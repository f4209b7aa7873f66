"""The stopping curve's behaviour: the task's square wave with random ROTATE bursts from rest.

Coasts under STOP are deterministic given their start, so the speeds a behaviour shows the demon
are set by where its coasts start. Every coast runs to the zero reading (even past the end of
the STOP half), so every visit has a complete λ = 1 return and ρ = 1/(1 − ε/2) along it.
"""

from __future__ import annotations

import numpy as np

from horde._types import FloatArray, IntArray
from horde.robot.behaviours import Behaviour
from horde.robot.encoding import ROTATE, STOP, state_level, state_mode


class RandomBursts(Behaviour):
    """ROTATE in the ROTATE half; in the STOP half STOP, but at level 0 with no burst under
    way a burst of L ~ U{1, …, ``max_burst_steps``} ROTATE steps (L drawn then). The STOP half
    turning on ends a burst; a coast under way when the ROTATE half begins goes on to level 0.
    The planned action has probability 1 − ε/2 (exact: the behaviour's state is its own)."""

    def __init__(self, max_burst_steps: int, epsilon: float) -> None:
        super().__init__(epsilon)
        if isinstance(max_burst_steps, bool) or not isinstance(max_burst_steps, int | np.integer):
            raise ValueError(f"max_burst_steps must be a positive int; got {max_burst_steps!r}")
        if max_burst_steps < 1:
            raise ValueError(f"max_burst_steps must be a positive int; got {max_burst_steps!r}")
        self.max_burst_steps = int(max_burst_steps)
        self.name = f"random_bursts_{self.max_burst_steps}"
        self._plan = np.array([self._mix(np.array([1.0, 0.0])), self._mix(np.array([0.0, 1.0]))])
        self.remaining = np.zeros(0, np.int64)
        self.finishing = np.zeros(0, bool)

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        super().reset(batch_size, rng)
        self._rng = rng
        self.remaining = np.zeros(self.batch_size, np.int64)  # ROTATE steps left in a burst
        self.finishing = np.zeros(self.batch_size, bool)  # finishing a STOP-half coast

    def _check(self, state: IntArray) -> IntArray:
        state = np.asarray(state)
        if state.shape != (self.batch_size,) or state.dtype.kind not in "iu":
            raise ValueError(f"state must be an int array of shape ({self.batch_size},); "
                             f"got {state.dtype} shape {state.shape}")  # fmt: skip
        return state

    def probabilities(self, state: IntArray, t: int) -> FloatArray:
        state = self._check(state)
        mode, at_zero = state_mode(state), state_level(state) == 0
        self.finishing &= ~at_zero
        start = (mode == STOP) & at_zero & (self.remaining == 0)
        lengths = self._rng.integers(1, self.max_burst_steps + 1, self.batch_size)
        self.remaining = np.where(start, lengths, self.remaining)
        rotate = ((mode == ROTATE) & ~self.finishing) | (self.remaining > 0)
        return np.asarray(self._plan[rotate.astype(np.int64)], np.float64)

    def observe(self, state: IntArray, action: IntArray, task_reward: FloatArray,
                curiosity: FloatArray, next_state: IntArray, t: int) -> None:  # fmt: skip
        mode = state_mode(self._check(state))
        next_mode = state_mode(self._check(next_state))
        bursting = self.remaining > 0
        self.remaining = np.where((mode == STOP) & bursting, self.remaining - 1, self.remaining)
        # the STOP half starts with the coast from full speed, whatever burst was under way
        self.remaining = np.where((mode == ROTATE) & (next_mode == STOP), 0, self.remaining)
        # a coast under way when the ROTATE half begins is finished first
        self.finishing |= (mode == STOP) & (next_mode == ROTATE) & ~bursting
