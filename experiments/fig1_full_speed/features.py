"""The seed's 16 states plus one bit: the previous action (32 states).

The seed's state s = 2 · level + m (:func:`horde.encoding.seed_state`) cannot tell the step at
which STOP is first taken from steady full speed from the next steps of the same stop: the
wheel still reads level 7 (≥ 600 ticks per step) for 1 to 9 steps after STOP, depending on
the surface. The previous action a_{t−1} tells them apart: at the first step of a stop from
full speed a_{t−1} = ROTATE, at every later step of it a_{t−1} = STOP. The state becomes

    s' = N_SEED_STATES · a_{t−1} + s,   in 0 .. 2 · N_SEED_STATES − 1 = 31,

crossed with the two actions for 64 features, one active (:class:`StoppingDemons` with
``n_states = 32``). a_{−1} = STOP: the robot starts at rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from horde.encoding import N_ACTIONS, N_SEED_STATES, seed_state

__all__ = ["N_PREVIOUS_ACTION_STATES", "PreviousActionFeatures", "previous_action_state"]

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
