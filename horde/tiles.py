"""Tile coding: a sparse binary code of a bounded continuous input (Sutton & Barto 2018, §9.5.4).

An input x ∈ ℝ^d is clipped to [low, high] and scaled to tile units,
u_i = n_tiles · (clip(x_i) − low_i) / (high_i − low_i). Tiling j is displaced by
o_{j,i} = (j · c_i / n_tilings) mod 1 with c = (1, 3, 5, …) (§9.5.4's asymmetric offsets); its
tile is k_{j,i} = ⌊u_i + o_{j,i}⌋ ∈ 0 .. n_tiles and its flat index
j · (n_tiles + 1)^d + Σ_i k_{j,i} · (n_tiles + 1)^i. So exactly ``n_tilings`` of the
``n_features`` = n_tilings · (n_tiles + 1)^d features are active: the generalization width is
one tile, the resolution 1/n_tilings of a tile (divide a per-input step size by n_tilings).

    coder = TileCoder(low=(0.0,), high=(1100.0,), n_tiles=11, n_tilings=8)
    active = coder.encode(readings)   # (B, 8) ints in [0, coder.n_features)
"""

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class TileCoder:
    """A uniform, asymmetrically offset tile coder over the box [low, high] ⊂ ℝ^d (inputs
    outside it are clipped); ``n_tiles`` per dimension per tiling, ``n_tilings`` tilings."""

    low: Sequence[float]
    high: Sequence[float]
    n_tiles: int = 10
    n_tilings: int = 8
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
        object.__setattr__(self, "_offsets", (steps / self.n_tilings) % 1.0)

    @property
    def tiles_per_tiling(self) -> int:
        return int((self.n_tiles + 1) ** len(self.low))

    @property
    def n_features(self) -> int:
        return self.n_tilings * self.tiles_per_tiling

    def encode(self, x: ArrayLike) -> NDArray[np.int64]:
        """The active indices of each row of ``x`` (N, d) (or (N,) when d = 1): an
        (N, n_tilings) int array, column j from tiling j."""
        d = len(self.low)
        arr = np.asarray(x, dtype=np.float64)
        if arr.ndim == 1 and d == 1:
            arr = arr[:, None]
        if arr.ndim != 2 or arr.shape[1] != d:
            alternative = " or (N,)" if d == 1 else ""
            raise ValueError(f"x must have shape (N, {d}){alternative}; got {np.shape(x)}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("x must be finite; got NaN or infinity")
        low = np.asarray(self.low, dtype=np.float64)
        high = np.asarray(self.high, dtype=np.float64)
        units = self.n_tiles * (np.clip(arr, low, high) - low) / (high - low)  # (N, d)
        tiles = np.floor(units[:, None, :] + self._offsets[None, :, :]).astype(np.int64)
        flat = (tiles * (self.n_tiles + 1) ** np.arange(d, dtype=np.int64)).sum(axis=2)
        return np.asarray(
            flat + np.arange(self.n_tilings, dtype=np.int64) * self.tiles_per_tiling, np.int64
        )
