"""Parts' state as data: the ``get_state`` / ``set_state`` protocol and its small helpers.

The bottom of the house: any part that can be checkpointed (a learner, the wheels, a
behaviour, an observer) builds its flat state with these, and :mod:`horde.checkpoint` writes
it. Nothing here imports another horde module.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FlatState",
    "Stateful",
    "part_of",
    "prefixed",
    "restore_array",
    "rng_state",
    "saved_int",
    "set_rng_state",
    "state_of",
]

FlatState = dict[str, Any]
"""A part's state: keys to numpy arrays or JSON values."""


@runtime_checkable
class Stateful(Protocol):
    """A part of a run that can be checkpointed."""

    def get_state(self) -> FlatState:
        """Everything needed to continue exactly: arrays and JSON values (copies or not: the
        state is written before the part changes again)."""
        ...

    def set_state(self, state: FlatState) -> None:
        """Continue from ``state`` (a ``ValueError`` naming the key if it does not fit)."""
        ...


def state_of(name: str, part: object) -> FlatState:
    """``part.get_state()``, or a ``TypeError`` naming the part if it cannot be checkpointed."""
    if not isinstance(part, Stateful):
        raise TypeError(
            f"{name} ({type(part).__name__}) cannot be checkpointed: it has no get_state and "
            "set_state; give it both, or run without a checkpoint"
        )
    return part.get_state()


# --- helpers for get_state / set_state --------------------------------------------------------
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
    """Put ``rng`` where :func:`rng_state` found it (a ``ValueError`` naming ``key`` if the
    saved state is not one of this generator's kind)."""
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
    if not isinstance(saved, np.ndarray):
        raise ValueError(f"{key} is missing (an array of {_what(target)} was expected)")
    if saved.shape != target.shape or saved.dtype != target.dtype:
        raise ValueError(f"{key} must be an array of {_what(target)}; got {_what(saved)}")
    target[...] = saved


def _what(arr: NDArray[Any]) -> str:
    return f"{arr.dtype} of shape {arr.shape}"


def _short(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 120 else text[:117] + "..."
