"""Tile coding: a sparse binary code of a bounded continuous input (Sutton & Barto 2018, §9.5.4).

Definition
----------
An input x ∈ ℝ^d is first clipped to the box [low, high] and scaled to tile units,

    u_i = n_tiles · (clip(x_i, low_i, high_i) − low_i) / (high_i − low_i),   u_i ∈ [0, n_tiles].

There are ``n_tilings`` tilings, each a uniform grid of tiles of width 1 (in tile units) over
the box, tiling j displaced by o_{j,i} = (j · c_i / n_tilings) mod 1 along dimension i, with
the displacement vector c = (1, 3, 5, …) (the asymmetric offsets recommended in §9.5.4; in
one dimension, c = 1, the tilings are evenly staggered by 1/n_tilings of a tile). Tiling j's
tile along dimension i is

    k_{j,i} = ⌊u_i + o_{j,i}⌋      (∈ 0 .. n_tiles, since 0 ≤ o < 1)

(a displaced grid needs n_tiles + 1 tiles to cover the box), and its flat index is

    index_j = j · (n_tiles + 1)^d + Σ_i k_{j,i} · (n_tiles + 1)^i.

So exactly ``n_tilings`` features are active, one per tiling, each in
[0, ``n_features`` = n_tilings · (n_tiles + 1)^d). Two inputs closer than 1/n_tilings of a tile
(in every dimension) differ in at most one active tile per dimension's stagger, and inputs
that share m of their n_tilings tiles get the linear approximation's weights averaged over
those m: the generalization width is one tile, the resolution 1/n_tilings of a tile.

A linear learner over k = n_tilings active binary features moves its estimate by α · k per
unit TD error, so a step size meant per input is divided by n_tilings.

How to use it::

    coder = TileCoder(low=(0.0,), high=(1100.0,), n_tiles=11, n_tilings=8)
    active = coder.encode(readings[:, None])   # (B, 8) ints in [0, coder.n_features)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["TileCoder"]


@dataclass(frozen=True)
class TileCoder:
    """A uniform, asymmetrically offset tile coder over the box [low, high] ⊂ ℝ^d."""

    low: Sequence[float]
    """the lower corner of the box, one value per input dimension (inputs below are clipped)"""
    high: Sequence[float]
    """the upper corner, each > its ``low`` (inputs above are clipped)"""
    n_tiles: int = 10
    """tiles across the box per dimension in each tiling (the generalization width is one)"""
    n_tilings: int = 8
    """tilings, i.e. active features per input (the resolution is 1/n_tilings of a tile)"""
    _offsets: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        low = np.asarray(self.low, dtype=np.float64)
        high = np.asarray(self.high, dtype=np.float64)
        if low.ndim != 1 or low.shape != high.shape or low.size == 0:
            raise ValueError(
                f"low and high must be non-empty sequences of one length; got {self.low!r}, "
                f"{self.high!r}"
            )
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high > low)):
            raise ValueError(
                f"high must be finite and > low everywhere; got {self.low!r}, {self.high!r}"
            )
        for name in ("n_tiles", "n_tilings"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive int; got {value!r}")
        displacement = 2.0 * np.arange(low.size) + 1.0  # (1, 3, 5, ...)
        steps = np.arange(self.n_tilings)[:, None] * displacement[None, :]
        offsets = (steps / self.n_tilings) % 1.0
        object.__setattr__(self, "_offsets", offsets)

    @property
    def n_dims(self) -> int:
        """d, the input's dimension."""
        return len(self.low)

    @property
    def tiles_per_tiling(self) -> int:
        """(n_tiles + 1)^d tiles in each tiling."""
        return int((self.n_tiles + 1) ** self.n_dims)

    @property
    def n_features(self) -> int:
        """n_tilings · (n_tiles + 1)^d binary features."""
        return self.n_tilings * self.tiles_per_tiling

    def encode(self, x: ArrayLike) -> NDArray[np.int64]:
        """The active feature indices of each row of ``x`` (N, d) (or (N,) when d = 1): an
        (N, n_tilings) int array, column j from tiling j, every entry in [0, n_features)."""
        arr = np.asarray(x, dtype=np.float64)
        if arr.ndim == 1 and self.n_dims == 1:
            arr = arr[:, None]
        if arr.ndim != 2 or arr.shape[1] != self.n_dims:
            raise ValueError(
                f"x must have shape (N, {self.n_dims})"
                + (" or (N,)" if self.n_dims == 1 else "")
                + f"; got {np.shape(x)}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError("x must be finite; got NaN or infinity")
        low = np.asarray(self.low, dtype=np.float64)
        high = np.asarray(self.high, dtype=np.float64)
        units = self.n_tiles * (np.clip(arr, low, high) - low) / (high - low)  # (N, d)
        width = self.n_tiles + 1
        # (N, n_tilings, d), each in 0 .. n_tiles
        tiles = np.floor(units[:, None, :] + self._offsets[None, :, :]).astype(np.int64)
        strides = width ** np.arange(self.n_dims, dtype=np.int64)
        flat = (tiles * strides).sum(axis=2)
        return np.asarray(
            flat + np.arange(self.n_tilings, dtype=np.int64) * self.tiles_per_tiling, np.int64
        )
