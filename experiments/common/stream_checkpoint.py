"""Checkpoints of the one stream loop (:func:`experiments.common.stream.run_stream`).

    run_stream(..., checkpoint=StreamCheckpoint(path, every=10_000))

saves, before every ``every``-th step, everything the loop needs to continue; a run started
with the same settings and seed while the file exists resumes from it, and gives results bit
for bit those of a run never stopped; the file is deleted when the run finishes. Checkpoints
are off unless asked for.

What a stream checkpoint holds (a :mod:`horde.checkpoint` file of kind ``"stream"``)
    ``settings``: the seed, batch size, phases, demon, wheel and task settings, and what
    :func:`describe` says of the behaviour, features, learner factory, curiosity sources,
    divergence guard and observers (a file of other settings is a ``ValueError`` naming the
    first that differs). Then one part per piece of state:

    * ``stream``: the next step t and the loop's carried values at t (level, seed state, the
      demon's active state indices);
    * ``action_draws``: the action generator's state at the start of t's phase (the loop
      draws a phase's uniforms at once, so a resume draws them again from there);
    * ``wheel``: :meth:`horde.wheel.WheelBatch.get_state` (physical state, noise generator);
    * ``behaviour``: the behaviour's ``get_state()`` (Q, a bandit's preferences, arms and
      generator, ...);
    * ``demons``: the learner's ``get_state()`` (GQLambda's θ, w, e, γ_t, the last ‖Δθ‖
      norms, the step and reset counters); a learner without one is refused by name;
    * ``source<i>``, ``divergence``, ``observer<i>``: each curiosity source's, the divergence
      guard's and each observer's ``get_state()`` (the :class:`StreamRecorder`'s arrays up to
      t). An observer or source without ``get_state``/``set_state`` is refused, by name,
      before the first step.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from horde._state import FlatState, restore_array, rng_state, saved_int, set_rng_state, state_of
from horde.checkpoint import load_state, remove_checkpoint, restore_parts, save_state
from horde.provenance import to_jsonable

__all__ = ["ActionDraws", "StreamCheckpoint", "StreamPosition", "StreamSaver", "describe"]

KIND = "stream"


def _is_settings(x: Any) -> bool:
    """A frozen dataclass instance: the project's settings, which describe themselves."""
    params = getattr(type(x), "__dataclass_params__", None)
    return params is not None and params.frozen and not isinstance(x, type)


@dataclass(frozen=True)
class StreamCheckpoint:
    """Where and how often a stream saves its state."""

    path: Path
    """the checkpoint file (an ``.npz``); its folder is made if missing"""
    every: int = 10_000
    """steps between two saves"""

    def __post_init__(self) -> None:
        if isinstance(self.every, bool) or not isinstance(self.every, int) or self.every < 1:
            raise ValueError(f"every must be a positive int (steps); got {self.every!r}")
        if not isinstance(self.path, str | Path):
            raise TypeError(f"path must be a path; got {type(self.path).__name__}")
        object.__setattr__(self, "path", Path(self.path))


@dataclass
class StreamPosition:
    """Where the loop is: the next step ``t`` and what it carries into it."""

    t: int
    level: np.ndarray
    """the velocity levels at t, (B,)"""
    state: np.ndarray
    """the seed states s_t the behaviour sees, (B,)"""
    demon_state: np.ndarray
    """the demon's active state indices at t, (B,) or (B, k)"""

    def advance(self, level: np.ndarray, state: np.ndarray, demon_state: np.ndarray) -> None:
        """Step t is done: carry step t + 1's values."""
        self.t += 1
        self.level, self.state, self.demon_state = level, state, demon_state

    def get_state(self) -> FlatState:
        return {
            "t": self.t,
            "level": self.level,
            "state": self.state,
            "demon_state": self.demon_state,
        }

    def set_state(self, saved: FlatState) -> None:
        self.t = saved_int(saved, "t")
        for key in ("level", "state", "demon_state"):
            restore_array(saved, key, getattr(self, key))


class ActionDraws:
    """The action uniforms, one (steps, B) block per phase, and where each block began."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.at_phase_start = rng_state(rng)

    def phase(self, steps: int, batch_size: int) -> np.ndarray:
        """The uniforms of a phase's steps."""
        self.at_phase_start = rng_state(self.rng)
        return self.rng.random((steps, batch_size))

    def get_state(self) -> FlatState:
        return {"rng_at_phase_start": self.at_phase_start}

    def set_state(self, saved: FlatState) -> None:
        set_rng_state(self.rng, saved.get("rng_at_phase_start"), "rng_at_phase_start")


def describe(part: Any) -> Any:
    """What a part of a run is, as JSON: its class and its public settings (numbers, text,
    settings dataclasses, lists of parts), never its state (arrays)."""
    if part is None or isinstance(part, bool | int | float | str):
        return part
    if isinstance(part, list | tuple):
        return [describe(p) for p in part]
    if _is_settings(part):
        return {"class": type(part).__qualname__, **to_jsonable(part)}
    name = getattr(part, "__qualname__", None) or type(part).__qualname__
    out: dict[str, Any] = {"class": f"{getattr(part, '__module__', '?')}.{name}"}
    if isinstance(getattr(part, "n_states", None), int):
        out["n_states"] = part.n_states
    for key, value in sorted(getattr(part, "__dict__", {}).items()):
        if key.startswith("_") or isinstance(part, type):
            continue
        if value is None or isinstance(value, bool | int | float | str):
            out[key] = value
        elif _is_settings(value):
            out[key] = describe(value)
        elif isinstance(value, list | tuple) and all(hasattr(v, "__dict__") for v in value):
            out[key] = [describe(v) for v in value]
    return out


class StreamSaver:
    """Saves and restores a stream's parts (see the module doc) under its settings."""

    def __init__(self, checkpoint: StreamCheckpoint, settings: Mapping[str, Any]) -> None:
        self.checkpoint = checkpoint
        self.settings = dict(settings)
        self.parts: dict[str, Any] = {}

    def start(self, parts: Mapping[str, Any]) -> bool:
        """Take the parts to save, refusing any that cannot checkpoint before a step runs;
        restore them from the checkpoint if one exists (True if it did)."""
        self.parts = dict(parts)
        for name, part in self.parts.items():
            state_of(name, part)
        saved = load_state(self.checkpoint.path, KIND, self.settings)
        if saved is None:
            return False
        restore_parts(self.checkpoint.path, saved, self.parts)
        return True

    def due(self, t: int) -> bool:
        """Whether to save before step t (not at 0: there is nothing to save yet)."""
        return t > 0 and t % self.checkpoint.every == 0

    def save(self) -> None:
        """Write every part's state now (atomically: a kill leaves the previous file whole)."""
        parts = {name: state_of(name, part) for name, part in self.parts.items()}
        save_state(self.checkpoint.path, KIND, self.settings, parts)

    def finish(self) -> None:
        """The run is complete: its checkpoint is no longer needed."""
        remove_checkpoint(self.checkpoint.path)


def stream_settings(
    seed: int, batch_size: int, phases: Sequence[Any], **parts: Any
) -> dict[str, Any]:
    """The settings a stream checkpoint is valid for (see the module doc)."""
    return {
        "seed": seed,
        "batch_size": batch_size,
        "phases": to_jsonable(list(phases)),
        **{name: describe(part) for name, part in parts.items()},
    }
