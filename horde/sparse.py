"""Sparse feature vectors: a few active indices out of ``n_features``.

Repeated indices mean *summed*: the dense vector is ``x[j] = Σ_{i: indices[i] = j} values[i]``
(every GQ(λ) kernel in :mod:`horde.learners.gq` reads them so; φ̄ relies on it).
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from horde._checks import check_positive_int


def _as_array(name: str, x: object) -> np.ndarray:
    try:
        return np.asarray(x)
    except (TypeError, ValueError) as err:  # ragged
        raise TypeError(f"{name} must be an array of numbers; got {type(x).__name__}") from err


@dataclass(frozen=True)
class SparseFeatures:
    """One sparse vector (``indices`` of shape ``(k,)``) or one per demon (``(D, k)``).

    Attributes:
      indices: ints in ``[0, n_features)``; repeats are summed.
      values: finite floats of the shape of ``indices``, or ``None`` for a binary vector.
      n_features: n, the length of the dense vector.
    """

    indices: NDArray[np.int64]
    values: NDArray[np.float64] | None
    n_features: int

    def __post_init__(self) -> None:
        n = check_positive_int("n_features", self.n_features)
        idx = _as_array("indices", self.indices)
        if idx.size == 0 and idx.dtype.kind == "f":
            idx = idx.astype(np.int64)  # np.asarray([]) is float64; an empty list is fine
        if idx.dtype.kind not in "iu":
            raise TypeError(f"indices must have an integer dtype; got {idx.dtype}")
        if idx.ndim not in (1, 2):
            raise ValueError(f"indices must have shape (k,) or (D, k); got shape {idx.shape}")
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            bad = idx.min() if idx.min() < 0 else idx.max()
            raise ValueError(f"indices must be in [0, {n}); got {bad}")
        object.__setattr__(self, "n_features", n)
        object.__setattr__(self, "indices", np.ascontiguousarray(idx, dtype=np.int64))
        if self.values is not None:
            val = _as_array("values", self.values)
            if val.dtype.kind not in "biuf":
                raise TypeError(f"values must be real numbers; got dtype {val.dtype}")
            if val.shape != idx.shape:
                raise ValueError(
                    f"values must have the shape of indices {idx.shape}; got shape {val.shape}"
                )
            val = np.ascontiguousarray(val, dtype=np.float64)
            if not np.isfinite(val).all():
                raise ValueError("values must be finite; got NaN or infinity")
            object.__setattr__(self, "values", val)

    @classmethod
    def _trusted(
        cls, indices: NDArray[np.int64], values: NDArray[np.float64] | None, n_features: int
    ) -> "SparseFeatures":
        """Build without checking, from arrays the caller made valid (the horde's per step)."""
        out = object.__new__(cls)
        object.__setattr__(out, "indices", indices)
        object.__setattr__(out, "values", values)
        object.__setattr__(out, "n_features", n_features)
        return out

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the dense vector: ``(n,)`` or ``(D, n)``."""
        return (*self.indices.shape[:-1], self.n_features)

    @property
    def ndim(self) -> int:
        return self.indices.ndim

    def values_or_ones(self) -> NDArray[np.float64]:
        return np.ones(self.indices.shape) if self.values is None else self.values

    def to_dense(self) -> NDArray[np.float64]:
        """The dense vector, shape ``(n,)`` or ``(D, n)``; repeated indices are summed."""
        out = np.zeros(self.shape)
        if self.ndim == 1:
            np.add.at(out, self.indices, self.values_or_ones())
        else:
            rows = np.broadcast_to(np.arange(self.indices.shape[0])[:, None], self.indices.shape)
            np.add.at(out, (rows, self.indices), self.values_or_ones())
        return out
