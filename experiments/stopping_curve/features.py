"""The stopping curve's demon state: tile codes of the reading × the mode × the previous action.

The seed's state bins the reading into 8 levels, so the demon can answer only 8 numbers per
mode. Here the reading x (ticks per control step, clipped to [0, ``max_ticks``]) is tile coded
(:class:`horde.tiles.TileCoder`: ``n_tilings`` tilings of ``n_tiles`` tiles, one active per
tiling), and the code is crossed with the desired mode m and the previous action a_{t−1}:

    active state indices  (2 a_{t−1} + m) · F + tile_j(x),   j = 1 .. n_tilings,

F = coder.n_features, so ``n_states`` = 4F, and :class:`horde.stopping.StoppingDemons` crosses
it with the action (8F features, n_tilings active). The previous action is there for the
reason of Fig. 1 from full speed: the reading is the mean speed over the last step, so after a
ROTATE step (the wheel accelerating) it lags the speed the wheel has now, and after a STOP step
it leads it; the same reading then stands for different stopping times.
Q(x, m, a_{t−1}, STOP) = Σ_j θ[STOP · 4F + (2 a_{t−1} + m) · F + tile_j(x)].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from horde.encoding import N_ACTIONS, N_MODES, STOP, stop_block
from horde.tiles import TileCoder

__all__ = ["ReadingTiles"]

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class ReadingTiles:
    """Tile codes of the reading × the desired mode × a_{t−1} (the stream's ``features=``)."""

    max_ticks: float = 1100.0
    """the top of the coded range [ticks per step]; every surface's full speed is below it"""
    n_tiles: int = 22
    """tiles across [0, max_ticks] per tiling (a tile is 50 ticks, ≈ 1.6 rad/s)"""
    n_tilings: int = 8
    """tilings (active features per state)"""
    coder: TileCoder = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "coder", TileCoder((0.0,), (self.max_ticks,), self.n_tiles, self.n_tilings)
        )

    @property
    def n_states(self) -> int:
        return N_ACTIONS * N_MODES * self.coder.n_features

    def encode(
        self, reading: IntArray, level: IntArray, mode: IntArray, previous_action: IntArray
    ) -> IntArray:
        tiles = self.coder.encode(np.asarray(reading, dtype=np.float64))
        n = tiles.shape[0]
        modes = np.broadcast_to(np.asarray(mode, dtype=np.int64), (n,))
        before = np.broadcast_to(np.asarray(previous_action, dtype=np.int64), (n,))
        block = (N_MODES * before + modes) * self.coder.n_features
        return np.asarray(tiles + block[:, None], np.int64)

    def stop_prediction(
        self,
        theta: NDArray[np.float64],
        reading: NDArray[np.float64],
        previous_action: NDArray[np.int64],
        mode: int = STOP,
    ) -> NDArray[np.float64]:
        """Q(x, m, a_{t−1}, STOP) of every robot row of θ (B, 8F) at each (reading, previous
        action) pair, (B, len(reading))."""
        n = len(reading)
        active = self.encode(
            np.asarray(reading), np.zeros(n, np.int64), np.full(n, mode), previous_action
        )
        block = stop_block(theta, self.n_states)  # (B, 4F)
        return np.asarray(block[:, active].sum(axis=2), np.float64)
