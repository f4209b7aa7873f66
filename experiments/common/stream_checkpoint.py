"""Checkpoints of the stream loop: ``run_stream(..., checkpoint=StreamCheckpoint(path, every))``.

Before every ``every``-th step the loop writes (atomically: a kill leaves the previous file
whole) a :mod:`horde.checkpoint` file of kind ``"stream"``: each part's ``get_state()`` (the
loop's position and action generator, wheel, behaviour, demons, divergence guard, curiosity
sources, observers) under the run's settings (:func:`stream_settings`). A run of the same
settings resumes from it bit for bit; one of other settings is a ``ValueError`` naming the
first difference; a part without ``get_state``/``set_state`` is refused by name before the
first step; a finished run deletes the file. Checkpoints are off unless asked for.
"""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from horde._state import state_of
from horde.checkpoint import load_state, restore_parts, save_state
from horde.provenance import to_jsonable


@dataclass(frozen=True)
class StreamCheckpoint:
    """Save the stream to ``path`` (an ``.npz``; its folder is made if missing) before every
    ``every``-th step, and resume from it."""

    path: Path
    every: int = 10_000

    def __post_init__(self) -> None:
        if isinstance(self.every, bool) or not isinstance(self.every, int) or self.every < 1:
            raise ValueError(f"every must be a positive int (steps); got {self.every!r}")
        if not isinstance(self.path, str | Path):
            raise TypeError(f"path must be a path; got {type(self.path).__name__}")
        object.__setattr__(self, "path", Path(self.path))

    def resume(self, settings: Mapping[str, Any], parts: Mapping[str, Any]) -> None:
        """Refuse any part that cannot checkpoint; restore them all if a checkpoint exists."""
        for name, part in parts.items():
            state_of(name, part)
        saved = load_state(self.path, "stream", settings)
        if saved is not None:
            restore_parts(self.path, saved, parts)

    def save(self, settings: Mapping[str, Any], parts: Mapping[str, Any]) -> None:
        states = {name: state_of(name, part) for name, part in parts.items()}
        save_state(self.path, "stream", settings, states)


def stream_settings(
    seed: int, batch_size: int, phases: Sequence[Any], **parts: Any
) -> dict[str, Any]:
    """The settings a stream checkpoint is valid for: the seed, batch size and phases, and
    :func:`describe` of the demon, wheel and task settings and of every hook."""
    described = {name: describe(part) for name, part in parts.items()}
    return {"seed": seed, "batch_size": batch_size, "phases": to_jsonable(list(phases))} | described


def describe(part: Any) -> Any:
    """What a part of a run is, as JSON: its class and its public settings (numbers, text,
    frozen dataclasses, lists of parts), never its state (arrays)."""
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
    attributes = {} if isinstance(part, type) else getattr(part, "__dict__", {})
    for key, value in sorted(attributes.items()):
        parts = isinstance(value, list | tuple) and all(hasattr(v, "__dict__") for v in value)
        if key.startswith("_"):
            continue
        if value is None or isinstance(value, bool | int | float | str):
            out[key] = value
        elif parts or _is_settings(value):
            out[key] = describe(value)
    return out


def _is_settings(x: Any) -> bool:
    """A frozen dataclass instance: the project's settings, which describe themselves."""
    params = getattr(type(x), "__dataclass_params__", None)
    return params is not None and params.frozen and not isinstance(x, type)
