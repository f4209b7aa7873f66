"""State checkpoints: the state of every part of a long run in one file, to stop and go on.

A long run (a stream of robots, the soak) is made of parts that each keep state: the wheels,
the behaviour, the demons' learner, random generators, observers. Each part gives its state as
a *flat state*: a dict from keys to numpy arrays or JSON values (numbers, text, lists, dicts,
e.g. a ``numpy.random.Generator``'s ``bit_generator.state``), through the
:class:`Stateful` pair ``get_state()`` / ``set_state(state)``. :func:`save_state` writes the
states of named parts to one file, with the settings the run was started with;
:func:`load_state` reads them back, after checking that the file comes from a run of the same
settings. A part restored with ``set_state`` then continues exactly as the saved one would
have: same arrays bit for bit, same random draws.

File format, version 1 (:data:`STATE_FORMAT`, :data:`STATE_VERSION`)
---------------------------------------------------------------------
An uncompressed numpy ``.npz`` archive, written atomically by :mod:`horde.checkpoint`'s writer
(a temporary file in the same folder, flushed to disk, then renamed, so that a run killed while
saving leaves the previous checkpoint whole) and read with ``allow_pickle=False`` (nothing in it
is ever unpickled). Members:

``header``
    a 0-d unicode array holding one JSON object: ``format`` (``"horde state checkpoint"``),
    ``version`` (1), ``kind`` (what run wrote it, e.g. ``"stream"`` or ``"soak fig1_stream"``),
    ``settings`` (the run's settings and seed, as JSON: a resume compares them item by item),
    ``parts`` (part name → {key → JSON value}: each part's non-array state), ``arrays`` (part
    name → the keys of that part's state that are arrays) and ``provenance`` (the horde version
    and git commit that wrote it, for the record; not compared).
``<part>/<key>``
    each array of each part's state (e.g. ``behaviour/q``, ``demons/theta``); a 0-d array is
    kept in the header as a JSON number.
``sha256``
    the SHA-256 of the header text and every array (:func:`horde.checkpoint.checksum`).

A file that is truncated, corrupt, of another format, version or kind, or whose checksum does
not match is a ``ValueError`` naming the file; so is one whose settings differ from the run
that reads it (naming the first setting that differs), and one whose state does not fit a
part (naming the part and key). Bump :data:`STATE_VERSION` when an older file can no longer be
read the same way.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from horde._state import (
    FlatState,
    Stateful,
    _short,
    part_of,
    prefixed,
    restore_array,
    rng_state,
    set_rng_state,
    state_of,
)
from horde.provenance import git_commit, package_version, to_jsonable

__all__ = [
    "STATE_FORMAT",
    "STATE_VERSION",
    "FlatState",
    "Stateful",
    "first_difference",
    "load_state",
    "part_of",
    "prefixed",
    "remove_checkpoint",
    "restore_array",
    "restore_parts",
    "rng_state",
    "save_state",
    "set_rng_state",
    "state_of",
]

STATE_FORMAT = "horde state checkpoint"
STATE_VERSION = 1


def saved_int(state: Mapping[str, Any], key: str, low: int = 0) -> int:
    """``state[key]``, an int ≥ ``low`` (a ``ValueError`` naming the key otherwise)."""
    value = state.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ValueError(f"{key} must be an int >= {low}; got {_short(value)}")
    return value


# --- comparing settings ---------------------------------------------------------------------
def first_difference(saved: Any, here: Any, where: str = "") -> str | None:
    """Where two JSON values first differ, as ``'key.sub: X in the file, Y here'`` (or None)."""
    if isinstance(saved, dict) and isinstance(here, dict):
        for key in sorted(set(saved) | set(here), key=str):
            inner = f"{where}.{key}" if where else str(key)
            if key not in saved or key not in here:
                side = "the file" if key not in here else "this run"
                return f"{inner}: only {side} has it"
            found = first_difference(saved[key], here[key], inner)
            if found:
                return found
        return None
    if isinstance(saved, list) and isinstance(here, list) and len(saved) == len(here):
        for i, (a, b) in enumerate(zip(saved, here, strict=True)):
            found = first_difference(a, b, f"{where}[{i}]")
            if found:
                return found
        return None
    if saved == here and type(saved) is type(here):
        return None
    return f"{where or 'settings'}: {_short(saved)} in the file, {_short(here)} here"


# --- the file ---------------------------------------------------------------------------------
def save_state(path: Path | str, kind: str, settings: Any, parts: Mapping[str, FlatState]) -> Path:
    """Write every part's state and the run's ``settings`` to ``path`` (atomically)."""
    json_parts: dict[str, dict[str, Any]] = {}
    array_keys: dict[str, list[str]] = {}
    arrays: dict[str, NDArray[Any]] = {}
    for name, state in parts.items():
        json_parts[name], array_keys[name] = {}, []
        for key, value in state.items():
            if isinstance(value, np.ndarray) and value.ndim == 0:
                json_parts[name][key] = value.item()  # a 0-d array is a number
            elif isinstance(value, np.ndarray):
                array_keys[name].append(key)
                arrays[f"{name}/{key}"] = value
            else:
                json_parts[name][key] = to_jsonable(value)
    header = {
        "format": STATE_FORMAT,
        "version": STATE_VERSION,
        "kind": kind,
        "settings": to_jsonable(settings),
        "parts": json_parts,
        "arrays": array_keys,
        "provenance": _provenance(),
    }
    from horde.checkpoint import _write  # (lazily: it loads the learners' kernels)

    try:
        return _write(path, header, arrays)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from err


def load_state(path: Path | str, kind: str, settings: Any) -> dict[str, FlatState] | None:
    """Every part's state saved at ``path`` by a run of ``kind`` with these ``settings``, or
    None if there is no file; a ``ValueError`` naming the file if it is not such a checkpoint."""
    path = Path(path)
    if not path.exists():
        return None
    header, arrays = _read(path)
    if header.get("kind") != kind:
        raise ValueError(
            f"{path}: a checkpoint of a {_short(header.get('kind'))} run, not {kind!r}"
        )
    difference = first_difference(header.get("settings"), to_jsonable(settings))
    if difference:
        raise ValueError(
            f"{path}: the checkpoint is of a run with other settings ({difference}); delete it "
            "to start afresh, or run with its settings"
        )
    json_parts, array_keys = header.get("parts"), header.get("arrays")
    if not isinstance(json_parts, dict) or not isinstance(array_keys, dict):
        raise ValueError(f"{path}: corrupt checkpoint header (no parts or arrays)")
    listed = {f"{name}/{key}" for name, keys in array_keys.items() for key in keys}
    if listed != set(arrays) or set(array_keys) != set(json_parts):
        raise ValueError(f"{path}: the checkpoint's arrays differ from those its header lists")
    return {
        name: {**state, **{key: arrays[f"{name}/{key}"] for key in array_keys[name]}}
        for name, state in json_parts.items()
    }


def restore_parts(
    path: Path | str, saved: Mapping[str, FlatState], parts: Mapping[str, Any]
) -> None:
    """``part.set_state(saved[name])`` for every part, after checking that the checkpoint at
    ``path`` holds exactly these parts; a state that does not fit is a ``ValueError`` naming
    the file and the part."""
    if set(saved) != set(parts):
        raise ValueError(
            f"{path}: the checkpoint holds the parts {sorted(saved)}; this run has {sorted(parts)}"
        )
    for name, part in parts.items():
        try:
            part.set_state(saved[name])
        except (TypeError, ValueError, KeyError) as err:
            raise ValueError(f"{path}: the part {name!r} does not fit: {err}") from err


def remove_checkpoint(path: Path | str) -> None:
    """Delete a finished run's checkpoint, and any temporary file a run killed while saving
    left beside it (:func:`horde.provenance.atomic_write` names them ``.<name>.*.tmp<suffix>``)."""
    path = Path(path)
    for stale in path.parent.glob(f".{path.name}.*.tmp{path.suffix}"):
        stale.unlink(missing_ok=True)
    path.unlink(missing_ok=True)


def _read(path: Path) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    """The header and arrays of a state checkpoint, checked for format, version and checksum.

    (:func:`horde.checkpoint.read_checkpoint` reads only a learner's or a horde's members.)"""
    from horde.checkpoint import checksum, load_arrays, pop_text_members

    members = load_arrays(path)  # never unpickles: a pickled member is a ValueError
    text, stored = pop_text_members(path, members)
    if checksum(text, members) != stored:
        raise ValueError(f"{path}: corrupt checkpoint (its SHA-256 checksum does not match)")
    try:
        header = json.loads(text)
    except ValueError as err:
        raise ValueError(f"{path}: corrupt checkpoint header ({err})") from err
    found = header.get("format") if isinstance(header, dict) else None
    if found != STATE_FORMAT:
        raise ValueError(f"{path}: not a state checkpoint (format {_short(found)})")
    if header.get("version") != STATE_VERSION:
        raise ValueError(
            f"{path}: state checkpoint version {header.get('version')!r}; this horde reads "
            f"version {STATE_VERSION}"
        )
    return header, members


@functools.cache
def _provenance() -> dict[str, str]:
    """The horde version and commit that write this process's checkpoints (asked git once)."""
    return {"horde_version": package_version(), "git_commit": git_commit()}
