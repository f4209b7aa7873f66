"""Checkpoints: the one module that writes and reads state, so that a run stopped (even by
``kill -9``) goes on step for step, bit for bit, as if never stopped.

:func:`save` a learner (:data:`LEARNERS`) or a :class:`~horde.horde.Horde` (their
``settings()``, ``get_state()``), :func:`load` a new learner, :func:`restore` into one of equal
settings; a whole run's parts go through :func:`save_state`, :func:`load_state`,
:func:`restore_parts` and :func:`remove_checkpoint`.

Format version 4: an uncompressed ``.npz``, read with ``allow_pickle=False`` (a received file
cannot run code). ``header`` is a 0-d unicode array of JSON: ``format`` ("horde checkpoint"),
``version``, ``kind`` (a learner's class, "Horde" or the run's name), ``settings`` (arrays as
lists; a reader's must equal them item by item, in type too: 1, 1.0 and true differ),
``parts`` (each part's non-array state; a learner's or horde's one part is ``state``),
``arrays`` (each part's array keys) and ``provenance``. ``<part>/<key>`` holds each array (a
0-d one is a number in the header); ``sha256`` is :func:`checksum`. Writes are atomic and refuse
NaN or infinity. A file truncated, corrupt, of another format, version, kind or settings (the
first that differs is named), or whose state does not fit, is a ``ValueError`` naming it.
"""

import functools
import hashlib
import json
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from horde import learners
from horde._state import FlatState, _short, state_of
from horde.horde import Horde
from horde.provenance import atomic_write, git_commit, package_version, to_jsonable

FORMAT = "horde checkpoint"
VERSION = 4
Learner = learners.GQLambda | learners.TrueOnlineGQLambda | learners.AutostepGQLambda
#: Every learner a file can hold, by class name: those :mod:`horde.learners` exports.
LEARNERS: dict[str, type[Learner]] = {name: getattr(learners, name) for name in learners.__all__}
_PICKLED = (
    "holds a pickled object; a horde checkpoint holds only arrays of numbers and text, and "
    "pickles are never loaded (they can run code)"
)


def save(obj: Learner | Horde, path: Path | str) -> Path:
    """Write a learner's or a horde's settings and state to ``path`` atomically; the path."""
    return save_state(path, _kind(obj), obj.settings(), {"state": obj.get_state()})


def load(path: Path | str) -> Learner:
    """A new learner with the class, settings and state saved at ``path`` by :func:`save`."""
    path = Path(path)
    header, arrays = _read(path)
    cls = LEARNERS.get(header.get("kind"))  # type: ignore[arg-type]
    settings = header.get("settings")
    if cls is None or not isinstance(settings, dict):
        raise ValueError(
            f"{path}: a checkpoint of a {_short(header.get('kind'))}, not of a learner "
            f"({', '.join(sorted(LEARNERS))}); a horde's is read with restore(horde, path)"
        )
    kwargs: dict[str, Any] = {
        k: np.asarray(v) if isinstance(v, list) else v for k, v in settings.items()
    }
    try:
        learner = cls(**kwargs)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{path}: the checkpoint's learner settings are invalid ({err})") from err
    parts = _parts(path, header, arrays, cls.__name__, _json(learner.settings()))
    restore_parts(path, parts, {"state": learner})
    return learner


def restore(obj: Learner | Horde, path: Path | str) -> None:
    """Load the checkpoint at ``path`` into ``obj``, a learner or horde of the saved class and
    settings (anything that differs is a ``ValueError`` naming it, and changes nothing)."""
    path = Path(path)
    header, arrays = _read(path)
    restore_parts(
        path, _parts(path, header, arrays, _kind(obj), _json(obj.settings())), {"state": obj}
    )


def _kind(obj: object) -> str:
    if isinstance(obj, Horde):
        return "Horde"
    if LEARNERS.get(type(obj).__name__) is not type(obj):
        raise TypeError(
            f"checkpoints hold a Horde or a learner of the classes {sorted(LEARNERS)}; got "
            f"{type(obj).__module__}.{type(obj).__qualname__}"
        )
    return type(obj).__name__


def save_state(path: Path | str, kind: str, settings: Any, parts: Mapping[str, FlatState]) -> Path:
    """Write every part's state and the ``settings`` it was made with to ``path`` (atomically)."""
    path = Path(path)
    json_parts: dict[str, dict[str, Any]] = {}
    array_keys: dict[str, list[str]] = {}
    arrays: dict[str, NDArray[Any]] = {}
    for name, state in parts.items():
        json_parts[name], array_keys[name] = {}, []
        for key, value in state.items():
            if isinstance(value, np.ndarray) and value.ndim == 0:
                json_parts[name][key] = value.item()
            elif isinstance(value, np.ndarray):
                if value.dtype.kind == "f" and not np.isfinite(value).all():
                    raise ValueError(
                        f"{path}: cannot checkpoint {name}/{key}: it holds NaN or infinity "
                        "(reset the learner first)"
                    )
                array_keys[name].append(key)
                arrays[f"{name}/{key}"] = np.ascontiguousarray(value)
            else:
                json_parts[name][key] = to_jsonable(value)
    text = json.dumps(
        {
            "format": FORMAT,
            "version": VERSION,
            "kind": kind,
            "settings": _json(settings),
            "parts": json_parts,
            "arrays": array_keys,
            "provenance": _provenance(),
        },
        sort_keys=True,
    )
    members = {"header": np.array(text), "sha256": np.array(checksum(text, arrays)), **arrays}

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:  # a file object: numpy must not append ".npz" to the name
            np.savez(f, **members)  # type: ignore[arg-type]

    return atomic_write(path, write)


def load_state(path: Path | str, kind: str, settings: Any) -> dict[str, FlatState] | None:
    """Every part's state saved at ``path`` by a run of ``kind`` with these ``settings``, or
    None if there is no file; a ``ValueError`` naming the file if it is not such a checkpoint."""
    path = Path(path)
    if not path.exists():
        return None
    header, arrays = _read(path)
    return _parts(path, header, arrays, kind, _json(settings))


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
        state_of(name, part)  # a part without get_state / set_state is a TypeError naming it
        try:
            part.set_state(saved[name])
        except (TypeError, ValueError, KeyError) as err:
            raise ValueError(f"{path}: the part {name!r} does not fit: {err}") from err


def remove_checkpoint(path: Path | str) -> None:
    """Delete a finished run's checkpoint and any temporary file a killed save left beside it."""
    path = Path(path)
    for stale in path.parent.glob(f".{path.name}.*.tmp{path.suffix}"):
        stale.unlink(missing_ok=True)
    path.unlink(missing_ok=True)


def first_difference(saved: Any, here: Any, where: str = "") -> str | None:
    """Where two JSON values first differ, as ``'key.sub: X in the file, Y here'`` (or None).
    Values of different types differ although Python finds them equal (1, 1.0 and True)."""
    if isinstance(saved, dict) and isinstance(here, dict):
        for key in sorted(set(saved) | set(here), key=str):
            inner = f"{where}.{key}" if where else str(key)
            if key not in saved or key not in here:
                return f"{inner}: only {'the file' if key not in here else 'this run'} has it"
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


def _json(value: Any) -> Any:
    """Settings as JSON, arrays as lists (floats survive JSON exactly)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Mapping):
        return {str(k): _json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json(v) for v in value]
    return to_jsonable(value)


def _parts(
    path: Path, header: dict[str, Any], arrays: dict[str, NDArray[Any]], kind: str, settings: Any
) -> dict[str, FlatState]:
    """The parts' states of a file read by :func:`_read`, after checking its kind and settings."""
    if header.get("kind") != kind:
        raise ValueError(f"{path}: a checkpoint of a {_short(header.get('kind'))}, not of {kind!r}")
    difference = first_difference(header.get("settings"), settings)
    if difference:
        raise ValueError(
            f"{path}: the checkpoint was saved with other settings ({difference}); delete it "
            "to start afresh, or use its settings"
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


def checksum(header_text: str, arrays: Mapping[str, NDArray[Any]]) -> str:
    """SHA-256 of the header text and every array's name, dtype, shape and bytes, in name order."""
    digest = hashlib.sha256(header_text.encode("utf-8"))
    for name in sorted(arrays):
        arr = np.ascontiguousarray(arrays[name])
        digest.update(f"\0{name}\0{arr.dtype.str}\0{arr.shape}\0".encode())
        digest.update(arr.tobytes())
    return digest.hexdigest()


def _read(path: Path) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    """The header and arrays of a checkpoint, checked for format, version and checksum."""
    arrays = _load_arrays(path)
    texts = {}
    for special in ("header", "sha256"):
        arr = arrays.pop(special, None)
        if arr is None or arr.dtype.kind != "U" or arr.shape != ():
            raise ValueError(f"{path}: not a horde checkpoint (no {special!r} text member)")
        texts[special] = str(arr)
    if checksum(texts["header"], arrays) != texts["sha256"]:
        raise ValueError(f"{path}: corrupt checkpoint (its SHA-256 checksum does not match)")
    try:
        header = json.loads(texts["header"])
    except ValueError as err:
        raise ValueError(f"{path}: corrupt checkpoint header ({err})") from err
    found = header.get("format") if isinstance(header, dict) else None
    if found != FORMAT:
        raise ValueError(f"{path}: not a horde checkpoint (format {_short(found)})")
    if header.get("version") != VERSION or isinstance(header.get("version"), bool):
        raise ValueError(
            f"{path}: checkpoint format version {_short(header.get('version'))}; this horde "
            f"reads version {VERSION}"
        )
    return header, arrays


def _load_arrays(path: Path) -> dict[str, NDArray[Any]]:
    """Every member of the ``.npz`` at ``path``, never unpickling: a ValueError naming the file
    for anything that is not a readable archive of plain arrays."""
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such checkpoint")
    if not path.is_file():
        raise ValueError(f"{path}: a checkpoint must be a file")
    arrays: dict[str, NDArray[Any]] = {}
    member = ""
    try:
        loaded = np.load(path, allow_pickle=False)
        if not isinstance(loaded, np.lib.npyio.NpzFile):
            return {}  # a single array: no header, refused by _read
        with loaded:
            for name in loaded.files:
                member = f"member {name!r} "
                arrays[name] = loaded[name]
    except ValueError as err:
        if "pickle" in str(err) or "Object arrays" in str(err):
            raise ValueError(f"{path}: {member}{_PICKLED}") from err
        raise ValueError(f"{path}: corrupt checkpoint ({member}{err})") from err
    except (OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as err:
        raise ValueError(f"{path}: truncated or corrupt checkpoint ({err})") from err
    return arrays


@functools.cache
def _provenance() -> dict[str, str]:
    """The horde version and commit that write this process's checkpoints (asked git once)."""
    return {"horde_version": package_version(), "git_commit": git_commit()}
