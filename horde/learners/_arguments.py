"""The learners' argument checks and the kernels' feature arguments, written once.

GQLambda, TrueOnlineGQLambda and AutostepGQLambda check their arguments with these functions,
so all three word one mistake one way, and hand features to their numba kernels in one layout
(:func:`kernel_features`).
"""

from __future__ import annotations

import os

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.sparse import SparseFeatures

Features = NDArray[np.float64] | SparseFeatures
Scalars = float | NDArray[np.float64]

INF = float("inf")
EMPTY_IDX = np.zeros((1, 0), dtype=np.int64)
EMPTY_VAL = np.zeros((1, 0))


def positive_int(name: str, x: object) -> int:
    """``x`` as an int > 0, or a TypeError / ValueError naming ``name``."""
    if isinstance(x, bool) or not isinstance(x, int | np.integer):
        raise TypeError(f"{name} must be a positive int; got {type(x).__name__} {x!r}")
    if x <= 0:
        raise ValueError(f"{name} must be a positive int; got {x}")
    return int(x)


def _range_words(lo: float, hi: float, lo_open: bool) -> str:
    if lo == -INF:
        return "finite"
    if hi == INF:
        return f"finite and {'>' if lo_open else '>='} {lo:g}"
    return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"


def in_range(arr: NDArray[np.float64], lo: float, hi: float, lo_open: bool) -> bool:
    # min/max propagate NaN, and NaN fails every comparison: two reductions check all.
    m, big = arr.min(), arr.max()
    return bool((m > lo if lo_open else m >= lo) and big <= hi and big < INF and m > -INF)


def raise_range(name: str, arr: NDArray[np.float64], lo: float, hi: float, lo_open: bool):
    ok = (arr > lo if lo_open else arr >= lo) & (arr <= hi) & np.isfinite(arr)
    d = int(np.flatnonzero(~ok.reshape(-1))[0])
    where = f" at demon {d}" if arr.ndim and arr.shape[0] > 1 else ""
    raise ValueError(
        f"{name} must be {_range_words(lo, hi, lo_open)}; got {float(arr.flat[d])!r}{where}"
    )


def sizes_and_rates(
    n_demons: int, n_features: int, alpha: ArrayLike, eta: ArrayLike, lam: ArrayLike
) -> tuple[int, int, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Every learner's first arguments, checked: D > 0, n > 0, and per demon α > 0, η ≥ 0 and
    λ ∈ [0, 1] as (D,) float64 arrays (a TypeError / ValueError names the argument)."""
    d = positive_int("n_demons", n_demons)
    n = positive_int("n_features", n_features)
    check_weights_fit(d, n)
    alpha_ = per_demon_param("alpha", alpha, d, 0.0, INF, True)
    eta_ = per_demon_param("eta", eta, d, 0.0, INF, False)
    lam_ = per_demon_param("lam", lam, d, 0.0, 1.0, False)
    return d, n, alpha_, eta_, lam_


def machine_memory_bytes() -> int | None:
    """This machine's physical memory in bytes (None where the platform does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None


def check_weights_fit(n_demons: int, n_features: int) -> None:
    """A ValueError naming both sizes unless one (D, n) float64 array fits in this machine's
    memory (every learner keeps several: θ, w, e, ...), rather than numpy's error or a
    MemoryError that names neither."""
    need = n_demons * n_features * 8  # Python ints: no overflow
    memory = machine_memory_bytes()
    limit = np.iinfo(np.intp).max if memory is None else min(memory, np.iinfo(np.intp).max)
    if need > limit:
        where = "numpy's largest array" if memory is None else "this machine's memory"
        raise ValueError(
            f"n_demons × n_features = {n_demons:,} × {n_features:,} is too large: one"
            f" (n_demons, n_features) float64 array takes {need / 2**30:,.1f} GiB, more than"
            f" {where} ({limit / 2**30:,.1f} GiB), and the learner keeps several"
        )


def _one_per_demon(name: str, x: ArrayLike, n: int) -> NDArray:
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


def per_demon_param(
    name: str, x: ArrayLike, n: int, lo: float, hi: float, lo_open: bool
) -> NDArray[np.float64]:
    """A hyper-parameter given as a scalar or one value per demon, as a (D,) float64 array."""
    if isinstance(x, bool) or not isinstance(x, int | float | np.number | np.ndarray | list):
        raise TypeError(f"{name} must be a real scalar or an array of shape ({n},); got {x!r}")
    arr = np.ascontiguousarray(_one_per_demon(name, x, n), dtype=np.float64)
    if not in_range(arr, lo, hi, lo_open):
        raise_range(name, arr, lo, hi, lo_open)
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


def dense(x: Features) -> NDArray[np.float64]:
    """A checked feature argument as a dense (n,) or (D, n) array."""
    return x.to_dense() if isinstance(x, SparseFeatures) else x


def check_backend(backend: str) -> str:
    """``backend`` if it is ``"numba"`` or ``"numpy"``, else a ValueError."""
    if backend not in ("numba", "numpy"):
        raise ValueError(f"backend must be 'numba' or 'numpy'; got {backend!r}")
    return backend


def kernel_args(x: Features) -> tuple[NDArray, NDArray, int]:
    """A feature argument as every kernel takes it: (floats, indices, mode bits). Dense: the
    rows (1, n) or (D, n) and no indices, bits 0. Sparse: the values (empty without values)
    and the indices, (1, k) or (D, k); bit 1 sparse, bit 2 with values."""
    if isinstance(x, SparseFeatures):
        idx = x.indices if x.indices.ndim == 2 else x.indices.reshape(1, -1)
        if x.values is None:
            return EMPTY_VAL, idx, 1
        return x.values.reshape(idx.shape), idx, 3
    rows = x if x.ndim == 2 else x.reshape(1, -1)
    return rows, EMPTY_IDX, 0


def kernel_features(
    phi_t: Features, phi_bar_tp1: Features
) -> tuple[NDArray, NDArray, NDArray, NDArray, int]:
    """The kernels' (phi, phi_idx, pbar, pbar_idx, mode bits) for φ_t and φ̄_{t+1}
    (:func:`kernel_args`; φ̄'s bits shifted by 2: 4 sparse, 8 with values)."""
    phi, phi_idx, phi_mode = kernel_args(phi_t)
    pbar, pbar_idx, pbar_mode = kernel_args(phi_bar_tp1)
    return phi, phi_idx, pbar, pbar_idx, phi_mode | (pbar_mode << 2)


def check_dense_shape(name: str, x: NDArray, n: int, d: int) -> None:
    """A ValueError unless the dense feature argument ``x`` has shape (n,) or (D, n)."""
    if x.shape != (n,) and x.shape != (d, n):
        raise ValueError(f"{name} must have shape ({n},) or ({d}, {n}); got shape {x.shape}")


def checked_sparse(name: str, x: object, n: int, d: int) -> SparseFeatures:
    """A feature argument that is not an ndarray: a SparseFeatures of n features with one
    index row or D (it checked its own entries when it was built), else a ValueError or
    TypeError."""
    if isinstance(x, SparseFeatures):
        if x.n_features != n:
            raise ValueError(f"{name} must have n_features={n}; got {x.n_features}")
        if x.ndim == 2 and x.indices.shape[0] != d:
            raise ValueError(
                f"{name} must have indices of shape (k,) or ({d}, k); got shape {x.indices.shape}"
            )
        return x
    raise TypeError(
        f"{name} must be a numpy array of shape ({n},) or ({d}, {n}) or a SparseFeatures;"
        f" got {type(x).__name__}"
    )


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


def norm_of_change(norms: NDArray[np.float64], ord: float) -> NDArray[np.float64]:
    """A copy of the row of ``norms`` (‖Δθ‖_1, _2, _∞ per demon) that ``ord`` (1, 2 or
    ``numpy.inf``) names, or a ValueError."""
    col = None if isinstance(ord, bool) else {1: 0, 2: 1, INF: 2}.get(ord)
    if col is None:
        raise ValueError(f"ord must be 1, 2 or numpy.inf; got {ord!r}")
    return norms[col].copy()


def store_step_norms(norms: NDArray[np.float64], step: NDArray) -> None:
    """norms[0], [1], [2] = ‖step_d‖_1, _2, _∞ per demon row (the numpy references)."""
    norms[0] = np.abs(step).sum(axis=1)
    norms[1] = np.sqrt((step * step).sum(axis=1))
    norms[2] = np.abs(step).max(axis=1)
