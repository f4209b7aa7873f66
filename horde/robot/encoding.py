"""The seed's encoding: "a 16 bit vector, combining eight discretized velocity levels for one
wheel (v_wheel) with a Boolean variable m_spinning for the desired command" (seed, Sec. III).

==========================  =====================================================
velocity levels             ``N_LEVELS`` = 8 (:data:`horde.robot.wheel.N_LEVELS`), 0 = stopped
desired mode m              ``N_MODES`` = 2: 0 = STOP, 1 = ROTATE
state index                 s = N_MODES · level + m, in 0 .. ``N_SEED_STATES`` − 1 = 15
φ(s, a) (one-hot, 32)       active index a · N_SEED_STATES + s
Q(s, STOP)                  θ's STOP block, θ[STOP · N_SEED_STATES + s]
ρ for π = STOP              ρ_t = 1{a_t = STOP} / b(a_t|s_t)
==========================  =====================================================

``FIG1_STATE`` is the state Fig. 1 plots: the top level (full speed), desired mode STOP.
Another representation keeps :func:`state_action_index`, :func:`stop_block` and
:func:`stop_rho` with its own ``n_states``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.features import OneHotStateAction
from horde.robot.wheel import N_LEVELS, STOP
from horde.robot.wheel import ROTATE as ROTATE  # re-exported with the encoding

N_MODES = 2
"""the desired mode m: 0 = STOP, 1 = ROTATE"""
N_ACTIONS = 2
"""the wheel's commands: STOP = 0, ROTATE = 1"""
N_SEED_STATES = N_LEVELS * N_MODES
"""16 state bits: velocity level × desired mode"""


def _integer_array(name: str, x: ArrayLike) -> NDArray[np.int64]:
    """``x`` as int64, or a ValueError if any entry is not a whole number (never truncated)."""
    arr = np.asarray(x)
    if arr.dtype.kind in "iub":  # a bool is the seed's Boolean m_spinning: 0 or 1
        return arr.astype(np.int64, copy=False)
    if arr.dtype.kind != "f":
        raise TypeError(f"{name} must hold integers; got dtype {arr.dtype} ({arr.tolist()!r})")
    if not np.all(np.isfinite(arr)) or np.any(arr != np.round(arr)):
        raise ValueError(f"{name} must hold whole numbers, not truncated; got {arr.tolist()!r}")
    return arr.astype(np.int64)


def seed_state(level: ArrayLike, mode: ArrayLike) -> NDArray[np.int64]:
    """s = N_MODES · level + mode for whole ``level`` in 0 .. N_LEVELS − 1 and ``mode`` 0 or 1;
    anything else (1.99 included) is a ValueError naming the argument."""
    level_arr = _integer_array("level", level)
    mode_arr = _integer_array("mode", mode)
    if np.any((level_arr < 0) | (level_arr >= N_LEVELS)):
        raise ValueError(f"level must be in 0..{N_LEVELS - 1}; got {np.unique(level_arr).tolist()}")
    if np.any((mode_arr < 0) | (mode_arr >= N_MODES)):
        raise ValueError(f"mode must be 0 or 1; got {np.unique(mode_arr).tolist()}")
    return N_MODES * level_arr + mode_arr


def state_level(state: ArrayLike) -> NDArray[np.int64]:
    """The velocity level of seed state(s) ``state``."""
    return np.asarray(state, dtype=np.int64) // N_MODES


def state_mode(state: ArrayLike) -> NDArray[np.int64]:
    """The desired mode of seed state(s) ``state``."""
    return np.asarray(state, dtype=np.int64) % N_MODES


def state_label(state: int) -> str:
    """``q_level{l}_mode{m}``: the column name of Q(s, STOP) in the data files."""
    return f"q_level{state // N_MODES}_mode{state % N_MODES}"


FIG1_LEVEL = N_LEVELS - 1
"""the level Fig. 1 plots: the top one, full speed"""
FIG1_MODE = STOP
"""the desired mode Fig. 1 plots"""
FIG1_STATE = int(seed_state(FIG1_LEVEL, FIG1_MODE))
"""the state Fig. 1 plots, (top level, STOP) = 14"""


def state_action_index(
    state: ArrayLike, action: ArrayLike, n_states: int = N_SEED_STATES
) -> NDArray[np.int64]:
    """The active index of the one-hot φ(s, a): a · n_states + s (broadcast)."""
    return np.asarray(action, dtype=np.int64) * n_states + np.asarray(state, dtype=np.int64)


def stop_block(theta: NDArray[np.float64], n_states: int = N_SEED_STATES) -> NDArray[np.float64]:
    """Q(s, STOP) for every state: the view θ[..., STOP · n_states : (STOP + 1) · n_states]."""
    return theta[..., STOP * n_states : (STOP + 1) * n_states]


def stop_rho(action: ArrayLike, behaviour_probability: ArrayLike) -> NDArray[np.float64]:
    """ρ_t = 1{a_t = STOP} / b(a_t|s_t): the importance ratio of the target policy π = STOP."""
    return np.asarray(np.asarray(action) == STOP) / np.asarray(behaviour_probability)


def seed_features(discretise: Callable[[Any], Sequence[int]] | None = None) -> OneHotStateAction:
    """The seed's 32 features for a :class:`~horde.horde.Horde`: φ(s, a) active at
    a · 16 + 2 · velocity_level + desired_mode for the state ``(velocity_level,
    desired_mode)`` that ``discretise`` (default the identity) maps an observation to; a level
    that is not whole (1.99) is a ValueError, never truncated."""

    def checked(observation: Any) -> tuple[int, int]:
        state = discretise(observation) if discretise is not None else observation
        try:
            level, mode = state
        except (TypeError, ValueError) as err:
            raise TypeError(
                f"a seed state must be a (velocity_level, desired_mode) pair; got {state!r}"
            ) from err
        return int(_integer_array("level", level)), int(_integer_array("mode", mode))

    return OneHotStateAction((N_LEVELS, N_MODES), n_actions=N_ACTIONS, discretise=checked)
