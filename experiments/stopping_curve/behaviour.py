"""A behaviour whose coasts start from many speeds: the task's square wave with random bursts.

Under STOP the wheel coasts down from whatever speed it has, through every lower speed, and a
coast is deterministic given its start, so the speeds a behaviour shows the demon are set by
the speeds its coasts start from. The seed's task behaviour starts nearly every coast from
steady full speed, and the other start speeds (after an exploratory ROTATE from rest, in about
a quarter of the periods) are seen a quarter as often. :class:`RandomBursts` follows the
desired mode m_t like the task behaviour, but in the STOP half, whenever the reading is 0
(level 0, the stop the demon predicts), it takes a ROTATE burst of random length
L ~ U{1, …, ``max_burst_steps``} and then coasts again until the reading is 0. L steps of ROTATE
from rest reach the spin-up's L-th speed, so the coasts start from each of those speeds about
equally often, and each STOP half still starts with the coast from full speed.

Every coast runs to the zero reading, even past the end of the STOP half, so every visit of it
has a complete Monte-Carlo return (λ = 1) and ρ = π(STOP)/b(STOP) = 1/(1 − ε/2) ≈ 1 at each of
its steps. A coast cut by the ROTATE half (ρ = 0 there) would make GQ(λ) bootstrap from
Q(·, ROTATE half, ·, STOP), which only exploratory STOPs teach: in our probes that biased the
long coast suspended 8-17% low. Bursts that cut a coast part-way would start coasts from yet
more speeds, but each cut bootstraps in the same way.

b(·|s_t) is exact given the behaviour's own state (the burst steps each robot has left, drawn
from its random stream as GradientBandit draws its arm): the planned action has probability
1 − ε/2, the other ε/2.
"""

from __future__ import annotations

import numpy as np

from horde._types import FloatArray, IntArray
from horde.robot.behaviours import Behaviour
from horde.robot.encoding import ROTATE, STOP, state_level, state_mode

__all__ = ["RandomBursts"]


class RandomBursts(Behaviour):
    """ROTATE in the ROTATE half; in the STOP half, STOP until level 0, then a random burst.

    Per robot: in the ROTATE half the planned action is ROTATE; in the STOP half it is STOP,
    except that at level 0 (a zero reading) with no burst under way a burst of
    L ~ U{1, …, ``max_burst_steps``} ROTATE steps starts (L drawn then, independently). The
    desired mode turning to STOP ends any burst; a coast under way when it turns to ROTATE
    goes on (STOP) until level 0, and only then does the robot ROTATE. The planned action has
    probability 1 − ε/2.
    """

    def __init__(self, max_burst_steps: int, epsilon: float) -> None:
        super().__init__(epsilon)
        if (
            isinstance(max_burst_steps, bool)
            or not isinstance(max_burst_steps, int | np.integer)
            or max_burst_steps < 1
        ):
            raise ValueError(f"max_burst_steps must be a positive int; got {max_burst_steps!r}")
        self.max_burst_steps = int(max_burst_steps)
        self.name = f"random_bursts_{self.max_burst_steps}"
        self._plan = np.array([self._mix(np.array([1.0, 0.0])), self._mix(np.array([0.0, 1.0]))])
        self.remaining = np.zeros(0, np.int64)
        self.finishing = np.zeros(0, bool)

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        super().reset(batch_size, rng)
        self._rng = rng
        self.remaining = np.zeros(self.batch_size, np.int64)
        """ROTATE steps left in each robot's burst (0: none under way)"""
        self.finishing = np.zeros(self.batch_size, bool)
        """whether each robot is finishing, in the ROTATE half, a coast of the STOP half"""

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
