"""Sparse feature vectors: a few active indices out of ``n_features``.

A :class:`SparseFeatures` holds one vector (``indices`` of shape ``(k,)``, shared by every
demon) or one vector per demon (shape ``(D, k)``). ``values=None`` means a binary vector
(every listed index has value 1), as produced by tile coding.

Repeated indices are allowed and mean *summed*: the dense vector is
``x[j] = Σ_{i: indices[i] = j} values[i]``. :meth:`SparseFeatures.combine`, which builds the
expected next feature vector φ̄_{t+1} = Σ_a π(a|s_{t+1}) φ(s_{t+1}, a), relies on this: it
concatenates the inputs and leaves repeated indices in place rather than paying for a sort.
Every GQ(λ) kernel in :mod:`horde.learners.gq` handles repeated indices this way.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["SparseFeatures"]


@dataclass(frozen=True)
class SparseFeatures:
    """A binary or weighted sparse feature vector, or one per demon.

    Attributes:
      indices: int64 array of shape ``(k,)`` (one vector) or ``(D, k)`` (one per demon),
        every entry in ``[0, n_features)``; repeats are summed.
      values: float64 array of the same shape as ``indices``, all finite, or ``None`` for a
        binary vector (all ones).
      n_features: n, the length of the dense vector.
    """

    indices: NDArray[np.int64]
    values: NDArray[np.float64] | None
    n_features: int

    def __post_init__(self) -> None:
        n = self.n_features
        if isinstance(n, bool) or not isinstance(n, int | np.integer):
            raise TypeError(f"n_features must be a positive int; got {type(n).__name__} {n!r}")
        if n <= 0:
            raise ValueError(f"n_features must be a positive int; got {n}")
        object.__setattr__(self, "n_features", int(n))
        idx = self.indices
        if not isinstance(idx, np.ndarray):
            idx = _as_array("indices", idx)
        if idx.size == 0 and idx.dtype.kind == "f":
            idx = idx.astype(np.int64)  # np.asarray([]) is float64; an empty list is fine
        if idx.dtype.kind not in "iu":
            raise TypeError(f"indices must have an integer dtype; got {idx.dtype}")
        if idx.ndim not in (1, 2):
            raise ValueError(f"indices must have shape (k,) or (D, k); got shape {idx.shape}")
        if idx.size:
            lo, hi = int(idx.min()), int(idx.max())
            if lo < 0 or hi >= n:
                bad = lo if lo < 0 else hi
                raise ValueError(f"indices must be in [0, {n}); got {bad}")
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
        cls,
        indices: NDArray[np.int64],
        values: NDArray[np.float64] | None,
        n_features: int,
    ) -> SparseFeatures:
        """Build without checking: for callers that made the arrays valid themselves (int64,
        C-contiguous, in ``[0, n_features)``; values float64, finite, of the same shape).

        The horde builds two feature vectors per step from indices it has already checked;
        checking them again here cost more than the update itself.
        """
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
        """1 for one shared vector, 2 for one vector per demon."""
        return self.indices.ndim

    def values_or_ones(self) -> NDArray[np.float64]:
        """The values, with ``None`` (binary) expanded to ones."""
        if self.values is None:
            return np.ones(self.indices.shape)
        return self.values

    def to_dense(self) -> NDArray[np.float64]:
        """The dense vector, shape ``(n,)`` or ``(D, n)``; repeated indices are summed."""
        out = np.zeros(self.shape)
        vals = self.values_or_ones()
        if self.ndim == 1:
            np.add.at(out, self.indices, vals)
        else:
            rows = np.broadcast_to(np.arange(self.indices.shape[0])[:, None], self.indices.shape)
            np.add.at(out, (rows, self.indices), vals)
        return out

    @classmethod
    def combine(cls, features: Sequence[SparseFeatures], weights: ArrayLike) -> SparseFeatures:
        """Σ_a weights[a] · features[a]: e.g. φ̄_{t+1} = Σ_a π(a|s_{t+1}) φ(s_{t+1}, a).

        Args:
          features: one :class:`SparseFeatures` per action, all with the same ``n_features``
            and the same ``ndim`` (and the same number of rows D when 2-D).
          weights: shape ``(A,)`` (one weight per action, e.g. π(·|s)) or, for 2-D features,
            ``(D, A)`` (one target policy per demon). Must be finite.

        Returns:
          A SparseFeatures whose indices are the inputs' concatenated along the last axis;
          repeated indices are kept (and mean summed), not merged.
        """
        if len(features) == 0:
            raise ValueError("features must hold at least one SparseFeatures; got none")
        for i, f in enumerate(features):
            if not isinstance(f, SparseFeatures):
                raise TypeError(f"features[{i}] must be a SparseFeatures; got {type(f).__name__}")
        n, nd = features[0].n_features, features[0].ndim
        lead = features[0].indices.shape[:-1]
        for i, f in enumerate(features):
            if f.n_features != n or f.ndim != nd or f.indices.shape[:-1] != lead:
                raise ValueError(
                    f"features[{i}] has n_features={f.n_features} and shape {f.indices.shape};"
                    f" expected n_features={n} and shape {(*lead, 'k')}"
                )
        wts = _as_array("weights", weights)
        if wts.dtype.kind not in "biuf":
            raise TypeError(f"weights must be real numbers; got dtype {wts.dtype}")
        wts = wts.astype(np.float64)
        n_act = len(features)
        if wts.shape not in ((n_act,), (*lead, n_act)):
            raise ValueError(
                f"weights must have shape ({n_act},) or {(*lead, n_act)}; got shape {wts.shape}"
            )
        if not np.isfinite(wts).all():
            raise ValueError("weights must be finite; got NaN or infinity")
        parts = []
        for a, f in enumerate(features):
            wa = wts[..., a]
            parts.append(f.values_or_ones() * (wa[..., None] if wa.ndim else wa))
        return cls(
            indices=np.concatenate([f.indices for f in features], axis=-1),
            values=np.concatenate(parts, axis=-1),
            n_features=n,
        )


def _as_array(name: str, x: object) -> np.ndarray:
    """``np.asarray(x)``, with a ragged or otherwise unconvertible input named."""
    try:
        return np.asarray(x)
    except (TypeError, ValueError) as err:
        raise TypeError(f"{name} must be an array of numbers; got {type(x).__name__}") from err
