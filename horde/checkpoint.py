"""Checkpoints: save a learner (:data:`LEARNER_CLASSES`: :class:`~horde.learners.GQLambda`,
:class:`~horde.learners.TrueOnlineGQLambda`, :class:`~horde.learners.AutostepGQLambda`) or a
:class:`~horde.horde.Horde` built with any of them, and resume it.

A horde on a robot runs for days; a checkpoint lets it stop and go on. Resuming from a
checkpoint gives, step for step, the same weights bit for bit as a run that was never stopped.

File format, version 3
----------------------
An uncompressed numpy ``.npz`` archive (a zip of ``.npy`` members), read with
``np.load(path, allow_pickle=False)``: it holds numbers and text only, and nothing in it is ever
unpickled, so a checkpoint received from someone else cannot run code. Members:

``header``
    a 0-d unicode array holding one JSON object:

    * ``format``: ``"horde checkpoint"``; ``version``: 3; ``kind``: the learner's class name
      (``"GQLambda"``, ``"TrueOnlineGQLambda"``, ``"AutostepGQLambda"``) or ``"Horde"``;
    * ``learner_class``: the learner's class name (a horde's too); a learner of another
      class refuses the file, naming both;
    * ``learner``: the learner's *settings*, its ``settings()`` as JSON (arrays as lists),
      each a constructor argument, compared one by one with the learner a checkpoint is
      restored into. GQLambda: ``n_demons``, ``n_features``, ``alpha``, ``eta``, ``lam`` (one
      value per demon), ``backend``, ``on_divergence``, ``dtype``, ``trace_groups`` (the
      labels, or ``null``), ``lazy``; TrueOnlineGQLambda: the first six; AutostepGQLambda:
      those and ``mu``, ``tau``, ``alpha_max``;
    * ``learner_state``: ``steps`` (updates done); for GQLambda also ``e_support_known`` (whether
      ``learner/e_support`` lists e's support, which the λ = 0 sparse step uses),
      ``lazy_live`` (whether the ``lazy/`` members below hold the lazy weights of a
      ``lazy=True`` learner, which then continue from them) and ``lazy_since_sync`` (the
      steps since the lazy weights were last synchronised);
    * ``horde`` (kind ``Horde`` only): the horde's description (:func:`horde_description`): the
      number of demons, the question names, each question's constant cumulant, outcome and
      continuation (``null`` where it is a function), the target-policy groups and constant
      policies' probabilities, the feature function's class, sizes, ``n_features``,
      ``n_actions``, sparsity, and the curiosity norm. Restoring compares it item by item.
Then, for a GQLambda:

``learner/theta``, ``learner/w``
    θ and w, each (D, n), in the learner's dtype (of a lazy learner, its θ brought up to date);
``learner/e`` (a learner without trace groups)
    the eligibility traces e, (D, n), in the learner's dtype;
``learner/traces`` (a learner with ``trace_groups``, instead of ``learner/e``)
    each trace group's shared trace, (G, n), groups in sorted label order (up to date);
``learner/gamma_t``
    γ_t, (D,): the γ the next update decays the trace with;
``learner/norms``
    (3, D): ‖Δθ‖₁, ‖Δθ‖₂, ‖Δθ‖_∞ of the last update (the curiosity reward of that step);
``learner/e_support``
    int64: the indices where e is non-zero after a λ = 0 sparse step (empty otherwise);
``learner/n_resets``
    int64, (D,): how often ``on_divergence="reset"`` has reset each demon;
``lazy/theta_t``, ``lazy/u``, ``lazy/scale``, ``lazy/u_sums``, ``lazy/run_sum``, ``lazy/bound``
    only when ``lazy_live``: the lazy state of :mod:`horde.learners._gq_lazy` as it is, not
    synchronised (synchronising rounds differently from the steps that would have come, so a
    resumed learner would drift from an uninterrupted one by rounding): θ̃ (n, D), u (G, n),
    C (G,), Σu/Σu²/max u (3, G), S (D,)
    and the bound B (D,), all float64;

for a TrueOnlineGQLambda or an AutostepGQLambda, ``learner/<key>`` for every array its
``get_state()`` returns (all float64): ``theta``, ``w``, ``e``, ``e_bar``, ``e_w``,
``theta_change`` (θ_t − θ_{t−1}, which the next step's correction reads), each (D, n), then
``gamma_t`` (D,) and ``norms`` (3, D); an AutostepGQLambda's also ``step_size`` (its per-weight
α_i), ``h`` and ``v``, each (D, n). And in every file:

``sha256``
    a 0-d unicode array: the SHA-256 of the header's JSON text followed by, for every other
    member in name order, its name, dtype, shape and bytes (see :func:`checksum`).

Version 2 files (written before the other learners could be saved: no ``learner_class``)
are still read, as a GQLambda's. Version 1 files (written before trace groups and lazy
learners could be saved: no ``lazy`` setting, no ``lazy_*`` state, always ``learner/e``) are
read as a GQLambda without trace groups that is not lazy.

Writes are atomic (a temporary file in the same folder, flushed to disk, then renamed), so an
interrupted save leaves the previous checkpoint whole. A file that is truncated, corrupt, of
another version, of another kind, whose arrays have the wrong size or dtype, or whose checksum
does not match is a ``ValueError`` that names the file; so is a checkpoint whose settings or
description differ from the learner or horde it is restored into, naming what differs.

Adding a learner setting (for example a ``dtype`` or ``on_divergence`` option): return it from
the learner's ``settings()`` under the constructor argument's name. State that a learner
accumulates (a counter, say): for the true online learners, a row of ``_state_rows`` or a key
of their ``get_state()``; for GQLambda, :func:`_learner_arrays` and :func:`_set_learner_arrays`.
Adding a learner class: give it ``settings()``, ``get_state()``, ``set_state()`` and
``state_keys()`` (as :class:`horde.learners.base.LinearLearnerBase` does) and list it in
:data:`LEARNER_CLASSES`. Bump :data:`FORMAT_VERSION` when the layout changes, and keep reading
the older versions (:data:`READABLE_VERSIONS`, :func:`_upgrade_v1`, :func:`_upgrade_v2`).
"""

from __future__ import annotations

import copy
import hashlib
import inspect
import json
import os
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from horde.learners._gq_kernels import ALPHA
from horde.learners._gq_lazy import LazyState
from horde.learners.autostep import AutostepGQLambda
from horde.learners.base import LinearLearnerBase
from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda
from horde.provenance import atomic_write

if TYPE_CHECKING:
    from horde.horde import Horde

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "LEARNER_CLASSES",
    "READABLE_VERSIONS",
    "checksum",
    "horde_description",
    "load_learner",
    "read_checkpoint",
    "restore_horde",
    "restore_learner",
    "save_horde",
    "save_learner",
]

FORMAT_NAME = "horde checkpoint"
FORMAT_VERSION = 3
READABLE_VERSIONS = (1, 2, 3)
Learner = GQLambda | LinearLearnerBase
#: The learners a checkpoint can hold, by the class name its header records.
LEARNER_CLASSES: dict[str, type[GQLambda] | type[LinearLearnerBase]] = {
    cls.__name__: cls for cls in (GQLambda, TrueOnlineGQLambda, AutostepGQLambda)
}
_HEADER = "header"
_CHECKSUM = "sha256"
#: The members every checkpoint holds; then ``learner/e`` or ``learner/traces``, and the
#: ``lazy/`` members when the lazy state is live.
_LEARNER_ARRAYS = (
    "learner/theta",
    "learner/w",
    "learner/gamma_t",
    "learner/norms",
    "learner/e_support",
    "learner/n_resets",
)
_TRACE_ARRAYS = ("learner/e", "learner/traces")  # exactly one of them
_LAZY_ARRAYS = tuple(
    f"lazy/{name}" for name in ("theta_t", "u", "scale", "u_sums", "run_sum", "bound")
)


def _jsonable(value: Any) -> Any:
    """A setting as JSON: arrays as lists (floats survive JSON exactly: Python writes the
    shortest repr that reads back equal)."""
    return value.tolist() if isinstance(value, np.ndarray) else value


def _settings(learner: Learner) -> dict[str, Any]:
    """The learner's :meth:`settings` as JSON, compared one by one on restoring."""
    return {name: _jsonable(value) for name, value in learner.settings().items()}


def _learner_class(learner: object) -> str:
    """The name under which a checkpoint records ``learner``'s class, or a TypeError."""
    return _learner_class_name(type(learner))


def _learner_class_name(cls: type) -> str:
    """``cls``'s name, if it is one of :data:`LEARNER_CLASSES`, else a TypeError."""
    if LEARNER_CLASSES.get(cls.__name__) is not cls:
        raise TypeError(
            f"checkpoints hold a learner of the classes {sorted(LEARNER_CLASSES)}; got "
            f"{cls.__module__}.{cls.__qualname__}"
        )
    return cls.__name__


# --- the learner's state (the one place that knows GQLambda's private fields) ----------------
def _learner_arrays(learner: Learner) -> dict[str, NDArray[Any]]:
    """The arrays of a checkpoint of ``learner``, read without changing it (a lazy learner is
    not synchronised: its up-to-date θ and traces are computed on copies)."""
    if not isinstance(learner, GQLambda):  # the others: their get_state, but for steps
        return {f"learner/{k}": v for k, v in learner.get_state().items() if k != "steps"}
    arrays = _state_arrays(learner, learner._lazy_live)
    if learner._lazy_live:
        assert learner._lazy is not None and learner._groups is not None
        synced = copy.deepcopy(learner._lazy)
        theta, traces = np.empty_like(learner._theta), np.empty_like(learner._traces[0])
        synced.store(theta, traces, learner._params[ALPHA], learner._groups)
        arrays |= {"learner/theta": theta, "learner/traces": traces}
    return arrays


def _state_arrays(learner: GQLambda, lazy_live: bool) -> dict[str, NDArray[Any]]:
    """The learner's arrays under their member names (the lazy state's when ``lazy_live``),
    θ and the traces as stored (stale while the lazy state is live)."""
    support = learner._e_support
    trace = {"learner/e": learner._e} if learner._groups is None else {}
    lazy = {}
    if lazy_live and learner._lazy is not None:
        lazy = dict(zip(_LAZY_ARRAYS, _lazy_fields(learner._lazy), strict=True))
    return {
        "learner/theta": learner._theta,
        "learner/w": learner._w,
        **(trace or {"learner/traces": learner._traces[0]}),
        "learner/gamma_t": learner._gamma_t,
        "learner/norms": learner._norms,
        "learner/e_support": np.zeros((1, 0), np.int64) if support is None else support,
        "learner/n_resets": learner._n_resets,
        **lazy,
    }


def _lazy_fields(lazy: LazyState) -> tuple[NDArray[np.float64], ...]:
    """The lazy state's arrays, in the order of ``_LAZY_ARRAYS``."""
    return (lazy.theta_t, lazy.u, lazy.scale, lazy.u_sums, lazy.run_sum, lazy.bound)


def _learner_state(learner: Learner) -> dict[str, Any]:
    if not isinstance(learner, GQLambda):
        return {"steps": int(learner.steps)}
    lazy = learner._lazy
    return {
        "steps": int(learner.steps),
        "e_support_known": learner._e_support is not None,
        "lazy_live": learner._lazy_live,
        "lazy_since_sync": 0 if lazy is None or not learner._lazy_live else int(lazy.since_sync),
    }


def _restore_arrays(
    path: Path, learner: Learner, arrays: Mapping[str, NDArray[Any]], state: Mapping[str, Any]
) -> None:
    """Load the file's arrays and state into ``learner`` after checking that they fit it
    exactly (names, shape, dtype, values): a ValueError naming the file changes nothing."""
    steps = state.get("steps")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise ValueError(f"{path}: learner_state.steps must be a non-negative int; got {steps!r}")
    if isinstance(learner, GQLambda):
        _check_learner_arrays(path, learner, arrays, state)
        _set_learner_arrays(learner, arrays, state)
        return
    if set(state) != {"steps"}:
        raise ValueError(f"{path}: learner_state must hold only steps; got {sorted(state)}")
    for name, arr in arrays.items():
        if arr.dtype != np.float64:
            raise ValueError(f"{path}: {name} must be float64; the file has {_what(arr)}")
    saved = {name.removeprefix("learner/"): arr for name, arr in arrays.items()}
    try:
        learner.set_state({**saved, "steps": np.int64(steps)})
    except ValueError as err:
        raise ValueError(f"{path}: the checkpoint does not fit this learner: {err}") from err


def _check_learner_arrays(
    path: Path, learner: GQLambda, arrays: Mapping[str, NDArray[Any]], state: Mapping[str, Any]
) -> None:
    """Raise unless the file's arrays fit ``learner`` exactly (names, shape, dtype, values)."""
    for key in ("e_support_known", "lazy_live"):
        if not isinstance(state.get(key), bool):
            raise ValueError(f"{path}: learner_state.{key} must be true or false")
    since = state.get("lazy_since_sync")
    if isinstance(since, bool) or not isinstance(since, int) or since < 0:
        raise ValueError(
            f"{path}: learner_state.lazy_since_sync must be a non-negative int; got {since!r}"
        )
    if state["lazy_live"] and learner._lazy is None:
        raise ValueError(f"{path}: learner_state.lazy_live is true but the learner is not lazy")
    expected = _state_arrays(learner, state["lazy_live"])
    missing = sorted(set(expected) - set(arrays))
    extra = sorted(set(arrays) - set(expected))
    if missing or extra:
        raise ValueError(
            f"{path}: checkpoint members differ from what this learner holds: missing {missing},"
            f" unexpected {extra}"
        )
    for name, target in expected.items():
        arr = arrays[name]
        if name == "learner/e_support":
            if arr.dtype != np.int64 or arr.ndim != 2:
                raise ValueError(f"{path}: {name} must be a 2-d int64 array; got {_what(arr)}")
            if arr.size and (arr.min() < 0 or arr.max() >= learner.n_features):
                raise ValueError(f"{path}: {name} holds indices outside [0, {learner.n_features})")
            continue
        if arr.shape != target.shape or arr.dtype != target.dtype:
            raise ValueError(
                f"{path}: {name} has the wrong size or type: the file has {_what(arr)}, this "
                f"learner needs {_what(target)}"
            )
        if not np.isfinite(arr).all():
            raise ValueError(f"{path}: {name} holds NaN or infinity")
    gamma_t = arrays["learner/gamma_t"]
    if gamma_t.size and (gamma_t.min() < 0 or gamma_t.max() > 1):
        raise ValueError(f"{path}: learner/gamma_t must be in [0, 1]")
    groups = learner._groups
    if groups is not None and (gamma_t != gamma_t[learner._leader_of]).any():
        raise ValueError(f"{path}: learner/gamma_t differs within a trace group")


def _set_learner_arrays(
    learner: GQLambda, arrays: Mapping[str, NDArray[Any]], state: Mapping[str, Any]
) -> None:
    learner._lazy_live = False  # whatever the learner held lazily is replaced
    learner._theta[...] = arrays["learner/theta"]
    learner._w[...] = arrays["learner/w"]
    if learner._groups is None:
        learner._e[...] = arrays["learner/e"]
    else:
        learner._traces[0][...] = arrays["learner/traces"]
    learner._gamma_t[...] = arrays["learner/gamma_t"]
    learner._norms[...] = arrays["learner/norms"]
    learner._n_resets[...] = arrays["learner/n_resets"]
    learner._last_reset.fill(False)
    learner._e_support = (
        np.array(arrays["learner/e_support"], dtype=np.int64) if state["e_support_known"] else None
    )
    learner._handed_out()  # the divergence check re-derives its bounds from the new state
    lazy = learner._lazy
    if state["lazy_live"] and lazy is not None:
        for target, name in zip(_lazy_fields(lazy), _LAZY_ARRAYS, strict=True):
            target[...] = arrays[name]
        lazy.since_sync = int(state["lazy_since_sync"])
        learner._lazy_live = True
    learner.steps = int(state["steps"])


def _upgrade_v2(header: dict[str, Any]) -> dict[str, Any]:
    """A version 2 header as version 3 reads it: every version 2 file holds a GQLambda."""
    return {**header, "learner_class": "GQLambda"}


def _upgrade_v1(header: dict[str, Any]) -> dict[str, Any]:
    """A version 1 header as version 2 reads it: a learner without trace groups (version 1
    refused them), not lazy (which needs trace groups)."""
    learner, state = header.get("learner"), header.get("learner_state")
    if isinstance(learner, dict):
        learner = {**learner, "lazy": False}
    if isinstance(state, dict):
        state = {**state, "lazy_live": False, "lazy_since_sync": 0}
    return _upgrade_v2({**header, "learner": learner, "learner_state": state})


# --- the horde's description ---------------------------------------------------------------------
def horde_description(horde: Horde) -> dict[str, Any]:
    """What a horde must share with the one a checkpoint came from, as JSON, item by item."""
    from horde.questions import ConstantPolicy

    features = horde.features
    policies = []
    for policy in horde._policies:
        if type(policy).probabilities is ConstantPolicy.probabilities:
            probabilities = [float(p) for p in policy.probabilities(None)]
            policies.append({"class": type(policy).__name__, "probabilities": probabilities})
        else:
            policies.append({"class": f"{type(policy).__module__}.{type(policy).__qualname__}"})
    signals = {
        name: [
            None if i in {d for d, _ in signal.calls} else float(signal.base[i])
            for i in range(horde.n_demons)
        ]
        for name, signal in zip(("cumulant", "outcome", "gamma"), horde._signals, strict=True)
    }
    return {
        "n_demons": horde.n_demons,
        "question_names": [q.name for q in horde.questions],
        "constant_cumulant": signals["cumulant"],
        "constant_outcome": signals["outcome"],
        "constant_gamma": signals["gamma"],
        "policy_group_of_demon": [int(g) for g in horde._group_of_demon],
        "policies": policies,
        "n_features": int(features.n_features),
        "n_actions": int(features.n_actions),
        "is_sparse": bool(features.is_sparse),
        "features_class": f"{type(features).__module__}.{type(features).__qualname__}",
        "features_sizes": [int(s) for s in getattr(features, "sizes", ())],
        "norm": "inf" if horde.norm == np.inf else float(horde.norm),
    }


# --- reading and writing --------------------------------------------------------------------------
def checksum(header_text: str, arrays: Mapping[str, NDArray[Any]]) -> str:
    """SHA-256 of the header text and every array's name, dtype, shape and bytes, in name order."""
    digest = hashlib.sha256(header_text.encode("utf-8"))
    for name in sorted(arrays):
        arr = np.ascontiguousarray(arrays[name])
        digest.update(f"\0{name}\0{arr.dtype.str}\0{arr.shape}\0".encode())
        digest.update(arr.tobytes())
    return digest.hexdigest()


def _write(path: Path | str, header: dict[str, Any], arrays: dict[str, NDArray[Any]]) -> Path:
    for name, arr in arrays.items():
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            raise ValueError(
                f"cannot checkpoint {name}: it holds NaN or infinity (reset the learner first)"
            )
    text = json.dumps(header, sort_keys=True)
    members = {
        _HEADER: np.array(text),
        _CHECKSUM: np.array(checksum(text, arrays)),
        **{name: np.ascontiguousarray(arr) for name, arr in arrays.items()},
    }

    def write(tmp: Path) -> None:
        # a file object, so that numpy does not append ".npz" to the temporary name
        with open(tmp, "wb") as f:
            np.savez(f, **members)  # type: ignore[arg-type]
            f.flush()
            os.fsync(f.fileno())

    return atomic_write(path, write)


def load_arrays(path: Path) -> dict[str, NDArray[Any]]:
    """Every member of the ``.npz`` at ``path``, never unpickling: a ValueError naming the file
    for anything that is not a readable archive of plain arrays."""
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such checkpoint")
    if not path.is_file():
        raise ValueError(f"{path}: a checkpoint must be a file")
    try:
        loaded = np.load(path, allow_pickle=False)
    except ValueError as err:
        if "pickle" in str(err):
            raise ValueError(
                f"{path}: holds a pickled object; a horde checkpoint holds only arrays of numbers "
                "and text, and pickles are never loaded (they can run code)"
            ) from err
        raise ValueError(f"{path}: not a horde checkpoint ({err})") from err
    except (OSError, EOFError, zipfile.BadZipFile) as err:
        raise ValueError(f"{path}: not a readable horde checkpoint ({err})") from err
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise ValueError(f"{path}: not a horde checkpoint (a single array, not an .npz archive)")
    arrays: dict[str, NDArray[Any]] = {}
    try:
        with loaded:
            for name in loaded.files:
                arrays[name] = loaded[name]
    except ValueError as err:
        if "pickle" in str(err) or "Object arrays" in str(err):
            raise ValueError(
                f"{path}: member {name!r} holds a pickled object; a horde checkpoint holds only "
                "arrays of numbers and text, and pickles are never loaded (they can run code)"
            ) from err
        raise ValueError(f"{path}: corrupt checkpoint (member {name!r}: {err})") from err
    except (OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as err:
        raise ValueError(f"{path}: truncated or corrupt checkpoint ({err})") from err
    return arrays


def pop_text_members(path: Path, arrays: dict[str, NDArray[Any]]) -> tuple[str, str]:
    """Remove and return the header text and the stored checksum from ``arrays`` (a
    ValueError naming the file if either text member is missing)."""
    texts = {}
    for special in (_HEADER, _CHECKSUM):
        arr = arrays.pop(special, None)
        if arr is None or arr.dtype.kind != "U" or arr.shape != ():
            raise ValueError(f"{path}: not a horde checkpoint (no {special!r} text member)")
        texts[special] = str(arr)
    return texts[_HEADER], texts[_CHECKSUM]


def read_checkpoint(path: Path | str) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    """The header and arrays of a checkpoint, after checking its format, version and checksum.

    Raises:
        FileNotFoundError: there is no file at ``path``.
        ValueError: the file is not a horde checkpoint of this version, is truncated or
            corrupt, holds a pickled object, or its checksum does not match (names the file).
    """
    path = Path(path)
    arrays = load_arrays(path)
    text, stored_checksum = pop_text_members(path, arrays)
    try:
        header = json.loads(text)
    except ValueError as err:
        raise ValueError(f"{path}: corrupt checkpoint header ({err})") from err
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise ValueError(f"{path}: not a horde checkpoint (format {_get(header, 'format')!r})")
    version = header.get("version")
    if isinstance(version, bool) or version not in READABLE_VERSIONS:
        raise ValueError(
            f"{path}: checkpoint format version {version!r}; this horde reads versions "
            + ", ".join(str(v) for v in READABLE_VERSIONS[:-1])
            + f" and {READABLE_VERSIONS[-1]}"
        )
    if checksum(text, arrays) != stored_checksum:
        raise ValueError(f"{path}: corrupt checkpoint (its SHA-256 checksum does not match)")
    for key in ("learner", "learner_state"):
        if not isinstance(header.get(key), dict):
            raise ValueError(f"{path}: checkpoint header lacks {key!r}")
    header = {1: _upgrade_v1, 2: _upgrade_v2}.get(version, dict)(header)
    cls = LEARNER_CLASSES.get(header.get("learner_class"))  # type: ignore[arg-type]
    if cls is None:
        raise ValueError(
            f"{path}: the checkpoint's learner_class {_short(header.get('learner_class'))} is "
            f"not one of {sorted(LEARNER_CLASSES)}"
        )
    if not issubclass(cls, LinearLearnerBase):
        _check_gq_members(path, version, arrays)
    else:
        expected = {f"learner/{key}" for key in cls.state_keys() if key != "steps"}
        missing, extra = sorted(expected - set(arrays)), sorted(set(arrays) - expected)
        if missing or extra:
            raise ValueError(
                f"{path}: checkpoint members differ: missing {missing}, unexpected {extra}"
            )
    return header, arrays


def _check_gq_members(path: Path, version: int, arrays: Mapping[str, NDArray[Any]]) -> None:
    """Raise unless the members are those of a GQLambda checkpoint of ``version``."""
    traces = [name for name in _TRACE_ARRAYS if name in arrays]
    missing = sorted(set(_LEARNER_ARRAYS) - set(arrays))
    missing += [] if traces else ["learner/e or learner/traces"]
    known = {*_LEARNER_ARRAYS, *_TRACE_ARRAYS, *_LAZY_ARRAYS}
    if version == 1:  # version 1 had learner/e and nothing lazy
        known -= {"learner/traces", *_LAZY_ARRAYS}
    extra = sorted(set(arrays) - known | set(traces[1:]))  # with e, traces is extra
    if missing or extra:
        raise ValueError(
            f"{path}: checkpoint members differ: missing {missing}, unexpected {extra}"
        )


def _check_kind(path: Path, header: dict[str, Any], kind: str) -> None:
    if header.get("kind") != kind:
        raise ValueError(f"{path}: a checkpoint of a {header.get('kind')!r}, not of a {kind!r}")


def _check_items(path: Path, what: str, saved: Mapping[str, Any], here: Mapping[str, Any]) -> None:
    """Compare two dicts of settings one by one; raise naming the first that differs."""
    for name, value in here.items():
        if name not in saved:
            raise ValueError(f"{path}: the checkpoint lacks the {what} {name!r}")
        if saved[name] != value:
            raise ValueError(
                f"{path}: the {what} {name!r} differs: the checkpoint has "
                f"{_difference(saved[name], value)}"
            )
    unknown = sorted(set(saved) - set(here))
    if unknown:
        raise ValueError(f"{path}: the checkpoint has {what}s this one lacks: {unknown}")


def _difference(saved: Any, here: Any) -> str:
    if isinstance(saved, list) and isinstance(here, list) and len(saved) == len(here):
        i = next(i for i, (a, b) in enumerate(zip(saved, here, strict=True)) if a != b)
        return f"{saved[i]!r} at index {i}, this one has {here[i]!r}"
    return f"{_short(saved)}, this one has {_short(here)}"


def _short(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 120 else text[:117] + "..."


def _what(arr: NDArray[Any]) -> str:
    return f"{arr.dtype} of shape {arr.shape}"


def _get(header: Any, key: str) -> Any:
    return header.get(key) if isinstance(header, dict) else None


def _write_learner(path: Path | str, kind: str, learner: Learner, **described: Any) -> Path:
    """Write a checkpoint of ``kind``: the header (format, version, kind, the learner's class,
    ``described``, the learner's settings and state description) and the learner's arrays."""
    header = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "kind": kind,
        "learner_class": _learner_class(learner),
        **described,
        "learner": _settings(learner),
        "learner_state": _learner_state(learner),
    }
    return _write(path, header, _learner_arrays(learner))


# --- the public entry points ----------------------------------------------------------------------
def save_learner(learner: Learner, path: Path | str) -> Path:
    """Write ``learner``'s class, settings and state to ``path`` atomically; return the path."""
    return _write_learner(path, _learner_class(learner), learner)


def restore_learner(learner: Learner, path: Path | str, kind: str | None = None) -> None:
    """Load a checkpoint of a learner (``kind`` None: of ``learner``'s class) or of a horde
    (``kind="Horde"``) into ``learner``, whose class and settings must equal the checkpoint's."""
    path = Path(path)
    header, arrays = read_checkpoint(path)
    here = _learner_class(learner)
    _check_kind(path, header, here if kind is None else kind)
    if header["learner_class"] != here:
        raise ValueError(
            f"{path}: a checkpoint of a {header['learner_class']} learner, not of a {here}"
        )
    _check_items(path, "learner setting", header["learner"], _settings(learner))
    _restore_arrays(path, learner, arrays, header["learner_state"])


def load_learner(path: Path | str, cls: type[Learner] = GQLambda) -> Learner:
    """A new learner of class ``cls`` with the settings and state saved in ``path`` (a
    checkpoint of another class is a ValueError naming the file and both classes)."""
    path = Path(path)
    header, _ = read_checkpoint(path)
    _check_kind(path, header, _learner_class_name(cls))
    saved = header["learner"]
    for name in inspect.signature(cls).parameters:  # every setting is a constructor argument
        if name not in saved:
            raise ValueError(f"{path}: the checkpoint lacks the learner setting {name!r}")
    kwargs: dict[str, Any] = {
        name: np.asarray(v) if isinstance(v, list) else v for name, v in saved.items()
    }
    try:
        learner = cls(**kwargs)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{path}: the checkpoint's learner settings are invalid ({err})") from err
    restore_learner(learner, path)
    return learner


def save_horde(horde: Horde, path: Path | str) -> Path:
    """Write ``horde``'s description and its learner's class, settings and state to ``path``."""
    return _write_learner(path, "Horde", horde.learner, horde=horde_description(horde))


def restore_horde(horde: Horde, path: Path | str) -> None:
    """Load a checkpoint into ``horde``, built with the same questions, features, learner class
    and learner settings as the one saved; anything that differs is a ``ValueError`` naming it."""
    path = Path(path)
    header, _ = read_checkpoint(path)
    _check_kind(path, header, "Horde")
    saved = header.get("horde")
    if not isinstance(saved, dict):
        raise ValueError(f"{path}: the checkpoint header lacks the horde's description")
    _check_items(path, "horde item", saved, horde_description(horde))
    restore_learner(horde.learner, path, kind="Horde")
