"""What the horde's learners share: argument checks, read-outs, and the true online learners'
base class :class:`LinearLearnerBase` (the rest of :mod:`horde.learners.true_online` and
:mod:`horde.learners.autostep`: sizes, ``predict``, ``update`` and the state as data,
``settings()``, ``get_state()``, ``set_state()``, which :mod:`horde.checkpoint` reads).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.sparse import SparseFeatures

Features = NDArray[np.float64] | SparseFeatures
Scalars = float | NDArray[np.float64]
INF = float("inf")
EMPTY_IDX = np.zeros((1, 0), dtype=np.int64)
EMPTY_VAL = np.zeros((1, 0))
_THETA, _W, _D_THETA = 0, 1, 5  # LinearLearnerBase's state rows every subclass shares
_GAMMA_TP1, _GAMMA_T = 3, 4  # its parameter rows (0 to 4: ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}, γ_t)


def positive_int(name: str, x: object) -> int:
    """``x`` as an int > 0, or a TypeError / ValueError naming ``name``."""
    if isinstance(x, bool) or not isinstance(x, int | np.integer):
        raise TypeError(f"{name} must be a positive int; got {type(x).__name__} {x!r}")
    if x <= 0:
        raise ValueError(f"{name} must be a positive int; got {x}")
    return int(x)


def machine_memory_bytes() -> int | None:
    """This machine's physical memory in bytes (None where the platform does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None


def check_sizes(n_demons: object, n_features: object) -> tuple[int, int]:
    """D > 0 and n > 0 as ints, and a ValueError naming both unless one (D, n) float64 array
    fits in this machine's memory (rather than numpy's error or a bare MemoryError)."""
    d, n = positive_int("n_demons", n_demons), positive_int("n_features", n_features)
    need = d * n * 8  # Python ints: no overflow
    memory = machine_memory_bytes()
    limit = np.iinfo(np.intp).max if memory is None else min(memory, np.iinfo(np.intp).max)
    if need > limit:
        where = "numpy's largest array" if memory is None else "this machine's memory"
        raise ValueError(
            f"n_demons × n_features = {d:,} × {n:,} is too large: one"
            f" (n_demons, n_features) float64 array takes {need / 2**30:,.1f} GiB, more than"
            f" {where} ({limit / 2**30:,.1f} GiB), and the learner keeps several"
        )
    return d, n


def in_range(arr: NDArray[np.float64], lo: float, hi: float, lo_open: bool) -> bool:
    # min/max propagate NaN, and NaN fails every comparison: two reductions check all.
    m, big = arr.min(), arr.max()
    return bool((m > lo if lo_open else m >= lo) and big <= hi and big < INF and m > -INF)


def raise_range(name: str, arr: NDArray[np.float64], lo: float, hi: float, lo_open: bool):
    """The ValueError naming the first entry of ``arr`` outside the range (and its demon)."""
    ok = (arr > lo if lo_open else arr >= lo) & (arr <= hi) & np.isfinite(arr)
    d = int(np.flatnonzero(~ok.reshape(-1))[0])
    where = f" at demon {d}" if arr.ndim and arr.shape[0] > 1 else ""
    if lo == -INF:
        words = "finite"
    elif hi == INF:
        words = f"finite and {'>' if lo_open else '>='} {lo:g}"
    else:
        words = f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    raise ValueError(f"{name} must be {words}; got {float(arr.flat[d])!r}{where}")


def one_per_demon(name: str, x: ArrayLike, n: int) -> NDArray:
    """A real scalar (repeated n times) or an array of shape (n,), else a TypeError or
    ValueError naming ``name``."""
    arr = np.asarray(x)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be real; got dtype {arr.dtype}")
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},); got shape {arr.shape}")
    return arr


def read_only(x: NDArray) -> NDArray:
    """A read-only view of x (x itself stays writable for the learner)."""
    view = x.view()
    view.flags.writeable = False
    return view


def rowdot(a: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per-row dot product a[d]ᵀx (x of shape (n,)) or a[d]ᵀx[d] (x of shape (D, n))."""
    if x.ndim == 1:
        return a @ x
    return np.einsum("dn,dn->d", a, x)


def check_backend(backend: str) -> str:
    if backend not in ("numba", "numpy"):
        raise ValueError(f"backend must be 'numba' or 'numpy'; got {backend!r}")
    return backend


def kernel_features(phi_t: Features, phi_bar_tp1: Features) -> tuple[Any, ...]:
    """φ_t and φ̄_{t+1} as every kernel takes them: (phi, phi_idx, pbar, pbar_idx, mode).
    Dense: the rows (1, n) or (D, n) and no indices. Sparse: the values (empty without
    values) and the indices, (1, k) or (D, k). Mode bits: 1 φ_t sparse, 2 with values; 4
    φ̄_{t+1} sparse, 8 with values."""
    out: list[Any] = []
    mode = 0
    for shift, x in ((0, phi_t), (2, phi_bar_tp1)):
        if isinstance(x, SparseFeatures):
            idx = x.indices if x.indices.ndim == 2 else x.indices.reshape(1, -1)
            if x.values is None:
                out += [EMPTY_VAL, idx]
                mode |= 1 << shift
            else:
                out += [x.values.reshape(idx.shape), idx]
                mode |= 3 << shift
        else:
            out += [x if x.ndim == 2 else x.reshape(1, -1), EMPTY_IDX]
    return (*out, mode)


def state_value(name: str, shape: tuple[int, ...], value: ArrayLike) -> NDArray[np.float64]:
    """A value assigned to a state array of ``shape``, as float64: it must broadcast to the
    shape and be finite (else a ValueError naming ``name``)."""
    arr = np.asarray(value, dtype=np.float64)
    try:
        np.broadcast_to(arr, shape)
    except ValueError:
        raise ValueError(f"{name} must broadcast to shape {shape}; got shape {arr.shape}") from None
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite; got NaN or infinity")
    return arr


def linear_predict(theta: NDArray, x: Features) -> NDArray[np.float64]:
    """θ_dᵀφ per demon, shape (D,), for a checked feature argument (dense or sparse)."""
    if isinstance(x, SparseFeatures):
        vals = x.values_or_ones()
        if x.ndim == 1:
            return theta[:, x.indices] @ vals
        rows = np.arange(theta.shape[0])[:, np.newaxis]
        return (theta[rows, x.indices] * vals).sum(axis=1)
    return rowdot(theta, x)


def raise_not_finite(name: str, x: NDArray) -> None:
    where = ""
    if x.ndim == 2:
        where = f" at demon {int(np.flatnonzero(~np.isfinite(x).all(axis=1))[0])}"
    raise ValueError(f"{name} must be finite; got NaN or infinity{where}")


class ArrayField:
    """A learner attribute that reads ``getattr(learner, source)[row]`` (all of it when row is
    None): a read-only view when ``view``, else the learner's own array (after calling the
    learner's method named ``on_read``, if any, with the attribute's name); assigning copies in
    (checked by the learner's ``_set_state``) when ``settable``, else an AttributeError."""

    def __init__(
        self,
        source: str,
        row: int | None,
        doc: str,
        *,
        view: bool = True,
        settable: bool = False,
        on_read: str | None = None,
    ) -> None:
        self.source, self.row, self.view, self.settable = source, row, view, settable
        self.on_read = on_read
        self.__doc__ = doc
        self.name = source

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        if self.on_read is not None:
            getattr(obj, self.on_read)(self.name)
        arr = getattr(obj, self.source)
        arr = arr if self.row is None else arr[self.row]
        return read_only(arr) if self.view else arr

    def __set__(self, obj: Any, value: ArrayLike) -> None:
        if not self.settable:
            raise AttributeError(f"{self.name} is read-only")
        arr = getattr(obj, self.source)
        obj._set_state(self.name, arr if self.row is None else arr[self.row], value)


def state_row(row: int, doc: str, settable: bool = True) -> ArrayField:
    """A (D, n) row of a LinearLearnerBase's ``_state``: the learner's own array."""
    return ArrayField("_state", row, doc, view=False, settable=settable)


class LearnerReadOuts:
    """What every horde learner (GQLambda too) has: ‖Δθ‖ of the last update from ``_norms``
    (3, D), the repr, and the checks of update's and predict's arguments."""

    n_demons: int
    n_features: int
    backend: str
    steps: int
    _norms: NDArray[np.float64]
    _params: NDArray[np.float64]  # rows 0 to 3: this call's ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}

    def last_theta_change_norm(self, ord: float = 2) -> NDArray[np.float64]:
        """‖θ_{t+1} − θ_t‖ per demon for the most recent update, shape (D,) (a new array).

        ``ord`` is 1, 2 or ``numpy.inf``. Zeros before any update. The seed paper's curiosity
        reward (Eq. 1) is ``last_theta_change_norm(ord).sum()``.
        """
        col = None if isinstance(ord, bool) else {1: 0, 2: 1, INF: 2}.get(ord)
        if col is None:
            raise ValueError(f"ord must be 1, 2 or numpy.inf; got {ord!r}")
        return self._norms[col].copy()

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(n_demons={self.n_demons}, n_features={self.n_features},"
            f" backend={self.backend!r}, steps={self.steps})"
        )

    def _scalars(self, row: int, name: str, x: Scalars, lo: float, hi: float) -> None:
        """Write a per-demon scalar argument into ``self._params[row]``, checking it."""
        if type(x) is float or type(x) is int or isinstance(x, float | np.floating):
            if not (lo <= x <= hi) or x == INF:  # NaN fails the chained comparison
                what = "finite" if lo == -INF else f"in [{lo:g}, {hi:g}]"
                if hi == INF and lo != -INF:
                    what = f"finite and >= {lo:g}"
                raise ValueError(f"{name} must be {what}; got {float(x)!r}")
            self._params[row] = x
            return
        if isinstance(x, np.ndarray):
            if x.shape != (self.n_demons,):
                if x.ndim == 0:
                    return self._scalars(row, name, float(x), lo, hi)
                raise ValueError(
                    f"{name} must be a scalar or have shape ({self.n_demons},); got shape {x.shape}"
                )
            if x.dtype.kind not in "iuf":
                raise TypeError(f"{name} must be real; got dtype {x.dtype}")
            if not in_range(x, lo, hi, False):
                raise_range(name, x, lo, hi, False)
            self._params[row] = x
            return
        if isinstance(x, int | np.integer) and not isinstance(x, bool):
            return self._scalars(row, name, float(x), lo, hi)
        raise TypeError(
            f"{name} must be a real scalar or a numpy array of shape ({self.n_demons},);"
            f" got {type(x).__name__}"
        )

    def _call_scalars(self, rho: Scalars, r: Scalars, z: Scalars, gamma: Scalars) -> None:
        """ρ_t ≥ 0, r_{t+1} and z_{t+1} finite, γ_{t+1} ∈ [0, 1], into parameter rows 0 to 3."""
        self._scalars(0, "rho", rho, 0.0, INF)
        self._scalars(1, "r", r, -INF, INF)
        self._scalars(2, "z", z, -INF, INF)
        self._scalars(3, "gamma", gamma, 0.0, 1.0)

    def _dense_or_sparse(self, name: str, x: Features) -> Features:
        """A feature argument: a real (n,) or (D, n) array (as contiguous float64) or a
        SparseFeatures of n features with one index row or D, else a ValueError / TypeError."""
        n, d = self.n_features, self.n_demons
        if isinstance(x, np.ndarray):
            if x.shape != (n,) and x.shape != (d, n):
                raise ValueError(
                    f"{name} must have shape ({n},) or ({d}, {n}); got shape {x.shape}"
                )
            if x.dtype != np.float64:
                if x.dtype.kind not in "biuf":
                    raise TypeError(f"{name} must be real; got dtype {x.dtype}")
                x = x.astype(np.float64)
            elif not x.flags.c_contiguous:
                x = np.ascontiguousarray(x)
            return x
        if not isinstance(x, SparseFeatures):
            raise TypeError(
                f"{name} must be a numpy array of shape ({n},) or ({d}, {n}) or a SparseFeatures;"
                f" got {type(x).__name__}"
            )
        if x.n_features != n:
            raise ValueError(f"{name} must have n_features={n}; got {x.n_features}")
        if x.ndim == 2 and x.indices.shape[0] != d:
            raise ValueError(
                f"{name} must have indices of shape (k,) or ({d}, k); got shape {x.indices.shape}"
            )
        return x


class LinearLearnerBase(LearnerReadOuts):
    """D true online GQ(λ) demons θ_d with GQLambda's argument contract; a subclass supplies
    its extra state rows, its parameter rows and the numpy reference ``_step_numpy``.

    ``_state`` is (rows, D, n) with rows 0 to 5 θ, w, e, ē, e^w, Δθ; ``_params`` is (rows, D)
    with rows 0 to 4 ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}, γ_t, as ``_kernel`` (the fused step)
    reads them; ``_norms`` (3, D) holds ‖Δθ‖_1, _2, _∞ of the last update.
    """

    _kernel: ClassVar[Callable[..., int]]
    #: the names of the ``_state`` rows, in row order, as :meth:`get_state` returns them
    _state_rows: ClassVar[tuple[str, ...]] = ("theta", "w", "e", "e_bar", "e_w", "theta_change")
    alpha: ClassVar[ArrayField]  # α, η, λ per demon, (D,) (each subclass's)
    eta: ClassVar[ArrayField]
    lam: ClassVar[ArrayField]
    _what: ClassVar[str]  # the learner in a divergence message, e.g. "true online GQ(λ)"
    _state: NDArray[np.float64]
    _theta: NDArray[np.float64]
    _scratch: NDArray[np.float64]

    def _allocate(
        self, n_demons: int, n_features: int, backend: str, state_rows: int, param_rows: int
    ) -> None:
        """Check the sizes and the backend; zero state, parameter, norm and scratch arrays."""
        self.n_demons, self.n_features = d, n = check_sizes(n_demons, n_features)
        self.backend = check_backend(backend)
        self._state = np.zeros((state_rows, d, n))
        self._theta = self._state[_THETA]
        self._params = np.zeros((param_rows, d))
        self._norms = np.zeros((3, d))
        self._scratch = np.zeros((2, n))

    @staticmethod
    def _set_state(name: str, target: NDArray[np.float64], value: ArrayLike) -> None:
        target[...] = state_value(name, target.shape, value)

    @property
    def theta(self) -> NDArray[np.float64]:
        """θ, shape (D, n): each demon's answer weights (the seed paper's w_d)."""
        return self._theta

    @theta.setter
    def theta(self, value: ArrayLike) -> None:
        # the next step's correction (θ_t − θ_{t−1})ᵀφ_t then starts afresh, as at t = 0
        self._set_state("theta", self._theta, value)
        self._state[_D_THETA].fill(0.0)

    w = state_row(_W, "w, shape (D, n): the secondary weights.")
    theta_change = ArrayField(
        "_state", _D_THETA, "θ_{t+1} − θ_t of the last update, shape (D, n), read-only."
    )

    def settings(self) -> dict[str, object]:
        """The constructor's arguments, as plain values and (D,) float64 copies."""
        return {
            "n_demons": self.n_demons,
            "n_features": self.n_features,
            "alpha": np.array(self.alpha),
            "eta": np.array(self.eta),
            "lam": np.array(self.lam),
            "backend": self.backend,
        }

    def get_state(self) -> dict[str, NDArray]:
        """Copies of everything an update reads besides its arguments: every state row (each
        (D, n), named by ``_state_rows``), ``gamma_t`` (D,), ``norms`` (3, D) and ``steps``
        (an int64 scalar array)."""
        return {
            **{name: row.copy() for name, row in zip(self._state_rows, self._state, strict=True)},
            "gamma_t": self._params[_GAMMA_T].copy(),
            "norms": self._norms.copy(),
            "steps": np.array(self.steps, dtype=np.int64),
        }

    def set_state(self, state: Mapping[str, ArrayLike]) -> None:
        """Load what :meth:`get_state` returned. Every key, shape and value is checked first,
        so a state that does not fit is a ValueError that changes nothing."""
        d, n = self.n_demons, self.n_features
        keys = (*self._state_rows, "gamma_t", "norms", "steps")
        if set(state) != set(keys):
            raise ValueError(f"state must have keys {sorted(keys)}; got {sorted(state)}")
        shapes = {**dict.fromkeys(self._state_rows, (d, n)), "gamma_t": (d,), "norms": (3, d)}
        arrays = {}
        for key, shape in shapes.items():
            arr = np.asarray(state[key])
            if arr.shape != shape:
                raise ValueError(f"state[{key!r}] must have shape {shape}; got {arr.shape}")
            arrays[key] = state_value(f"state[{key!r}]", shape, arr)
        if not in_range(arrays["gamma_t"], 0.0, 1.0, False):
            raise ValueError("state['gamma_t'] must be in [0, 1]")
        steps = np.asarray(state["steps"])
        if steps.shape != () or steps.dtype.kind not in "iu" or int(steps) < 0:
            raise ValueError(f"state['steps'] must be an int >= 0; got {state['steps']!r}")
        self._check_state(arrays)
        for name, row in zip(self._state_rows, self._state, strict=True):
            row[...] = arrays[name]
        self._params[_GAMMA_T] = arrays["gamma_t"]
        self._norms[...] = arrays["norms"]
        self.steps = int(steps)

    def _check_state(self, arrays: Mapping[str, NDArray[np.float64]]) -> None:
        """A subclass's checks of a state's values (a ValueError naming the key)."""

    def reset(self) -> None:
        """Zero every state row, the stored γ_t and the norms; ``steps`` to 0."""
        self._state.fill(0.0)
        self._params[_GAMMA_T].fill(0.0)
        self._norms.fill(0.0)
        self.steps = 0

    def update(
        self, phi: Features, rho: Scalars, r: Scalars, z: Scalars, gamma: Scalars, phi_bar: Features
    ) -> NDArray[np.float64]:
        """One step for every demon; returns δ_t, shape (D,).

        Arguments as :meth:`horde.learners.GQLambda.update`. A ValueError / TypeError for a
        bad argument changes nothing; a FloatingPointError names the step and the demon
        whose θ, w or δ became non-finite.
        """
        self._call_scalars(rho, r, z, gamma)
        phi_t = self._features("phi", phi)
        phi_bar_tp1 = self._features("phi_bar", phi_bar)
        delta = np.empty(self.n_demons)
        if self.backend == "numba":
            features = kernel_features(phi_t, phi_bar_tp1)
            bad = int(
                type(self)._kernel(
                    self._state, *features, self._scratch, self._params, self._norms, delta
                )
            )
        else:
            x = phi_t.to_dense() if isinstance(phi_t, SparseFeatures) else phi_t
            xb = phi_bar_tp1.to_dense() if isinstance(phi_bar_tp1, SparseFeatures) else phi_bar_tp1
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                step, also_finite = self._step_numpy(x, xb, delta)
                self._norms[0] = np.abs(step).sum(axis=1)
                self._norms[1] = np.sqrt((step * step).sum(axis=1))
                self._norms[2] = np.abs(step).max(axis=1)
            self._params[_GAMMA_T] = self._params[_GAMMA_TP1]
            finite = np.isfinite(self._theta).all(axis=1) & np.isfinite(self._state[_W]).all(axis=1)
            finite &= np.isfinite(delta) & np.isfinite(also_finite).all(axis=1)
            bad = -1 if finite.all() else int(np.flatnonzero(~finite)[0])
        self.steps += 1
        if bad >= 0:
            raise FloatingPointError(
                f"{self._what} weights or δ became non-finite at step {self.steps} (update number"
                f" {self.steps}, counting from 1) for demon {bad}; reset the learner"
            )
        return delta

    def _step_numpy(self, x: NDArray, xb: NDArray, delta: NDArray) -> tuple[NDArray, NDArray]:
        """The reference step (in place); returns Δθ and an array whose rows must be finite."""
        raise NotImplementedError

    def _features(self, name: str, x: Features) -> Features:
        x = self._dense_or_sparse(name, x)
        if isinstance(x, np.ndarray) and not np.isfinite(x).all():
            raise_not_finite(name, x)
        return x

    def predict(self, phi: Features) -> NDArray[np.float64]:
        """θᵀφ per demon, shape (D,); phi is (n,), (D, n) or SparseFeatures."""
        return linear_predict(self._theta, self._features("phi", phi))
