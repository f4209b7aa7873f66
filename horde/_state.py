"""Parts' state as data: a checkpointable part (learner, wheels, behaviour, observer) has
``get_state() -> FlatState`` (everything needed to continue exactly) and ``set_state(state)``
(a ``ValueError`` naming the key if it does not fit); :mod:`horde.checkpoint` writes them."""

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

FlatState = dict[str, Any]
"""A part's state: keys to numpy arrays or JSON values."""


def _short(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 120 else text[:117] + "..."


def state_of(name: str, part: object) -> FlatState:
    """``part.get_state()``, or a ``TypeError`` naming the part if it cannot be checkpointed."""
    if not (hasattr(part, "get_state") and hasattr(part, "set_state")):
        raise TypeError(
            f"{name} ({type(part).__name__}) cannot be checkpointed: it has no get_state and "
            "set_state; give it both, or run without a checkpoint"
        )
    state: FlatState = part.get_state()
    return state


def prefixed(prefix: str, state: Mapping[str, Any]) -> FlatState:
    """A nested part's state under ``prefix/`` (e.g. a bandit's arms, a source's learner)."""
    return {f"{prefix}/{key}": value for key, value in state.items()}


def part_of(prefix: str, state: Mapping[str, Any]) -> FlatState:
    """The inverse of :func:`prefixed`: the keys under ``prefix/``, without it."""
    start = f"{prefix}/"
    return {key[len(start) :]: v for key, v in state.items() if key.startswith(start)}


def saved_int(state: Mapping[str, Any], key: str, low: int = 0) -> int:
    """``state[key]``, an int ≥ ``low`` (a ``ValueError`` naming the key otherwise)."""
    value = state.get(key)
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ValueError(f"{key} must be an int >= {low}; got {_short(value)}")
    return int(value)


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """A Generator's bit-generator state, a JSON-able dict (its integers are exact in JSON)."""
    return dict(rng.bit_generator.state)


def set_rng_state(rng: np.random.Generator, saved: Any, key: str) -> None:
    """Put ``rng`` where :func:`rng_state` found it (a ``ValueError`` naming ``key``)."""
    kind = type(rng.bit_generator).__name__
    if not isinstance(saved, Mapping) or saved.get("bit_generator") != kind:
        raise ValueError(f"{key} must be a {kind} bit-generator state; got {_short(saved)}")
    try:
        rng.bit_generator.state = dict(saved)
    except (TypeError, ValueError, KeyError) as err:
        raise ValueError(f"{key} is not a valid {kind} state ({err})") from err


def restore_array(state: Mapping[str, Any], key: str, target: NDArray[Any]) -> None:
    """Copy ``state[key]`` into ``target`` in place; it must have target's shape and dtype."""
    saved = state.get(key)
    what = f"{target.dtype} of shape {target.shape}"
    if not isinstance(saved, np.ndarray):
        raise ValueError(f"{key} is missing (an array of {what} was expected)")
    if saved.shape != target.shape or saved.dtype != target.dtype:
        raise ValueError(
            f"{key} must be an array of {what}; got {saved.dtype} of shape {saved.shape}"
        )
    target[...] = saved
