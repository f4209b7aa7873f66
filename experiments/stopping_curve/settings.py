"""Settings of the stopping curve (``python -m experiments.stopping_curve --help``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from experiments.common.settings import (
    DemonSettings,
    OffPolicySettings,
    RobotsSettings,
    WheelSettings,
)
from experiments.paths import REPO_ROOT
from experiments.stopping_curve.behaviour import RandomBursts
from experiments.stopping_curve.features import ReadingTiles

__all__ = ["StoppingCurveSettings", "SurfaceRunSettings"]


@dataclass(frozen=True)
class SurfaceRunSettings(RobotsSettings):
    """One run per surface from θ = 0, the demon's step size per state (its fields come
    right after the robots' in the settings record)."""

    steps: int = 20_000
    """control steps on each surface"""
    alpha: float = 0.02
    """GQ(λ) step size per state (divided by ``n_tilings`` for the learner, since that many
    features are active)"""

    POSITIVE_INTS: ClassVar[tuple[str, ...]] = ("steps",)


@dataclass(frozen=True)
class StoppingCurveSettings(OffPolicySettings, SurfaceRunSettings):
    """T(v): the steps to a zero reading under STOP, learned over tile codes of the reading.

    Every surface's robots get the same seed streams.
    """

    max_burst_steps: int = 4
    """the longest ROTATE burst from rest in the STOP half (:mod:`.behaviour`): 4 steps from
    rest reach at least 95% of full speed on every surface, so the bursts' end speeds span the
    spin-up from rest to about full speed"""
    n_tiles: int = 22
    """tiles across the reading range per tiling (50 ticks, ≈ 1.6 rad/s, each: the coast from
    full speed on wood moves 150 ticks per step)"""
    n_tilings: int = 8
    """tilings"""
    max_ticks: float = 1100.0
    """the top of the tile-coded reading range [ticks per step]"""
    window_steps: int = 4_000
    """the last steps of each run, whose STOP-mode visits give the curve's points"""
    n_speeds: int = 12
    """grid points per surface: equal-width speed bins from 0 to the fastest visit"""
    max_rollouts: int = 300
    """visits per grid point whose wheel states are restored and rolled out under STOP"""
    encoder_noise: float = 0.0
    """relative encoder noise of the simulated wheel"""
    min_visits: int = 20
    """points with fewer visits are drawn but not judged"""
    agreement: float = 0.10
    """the relative agreement the issue asks for at a judged point"""
    out_dir: Path = REPO_ROOT / "data" / "stopping_curve"
    """where the data files are written"""

    POSITIVE_INTS: ClassVar[tuple[str, ...]] = ("n_tiles", "n_tilings", "window_steps",
        "n_speeds", "max_rollouts", "min_visits", "max_burst_steps")  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.window_steps > self.steps:
            raise ValueError(f"window_steps must be <= steps; got {self.window_steps}")
        if self.n_speeds < 10:
            raise ValueError(f"n_speeds must be >= 10 (the issue's grid); got {self.n_speeds}")
        if not self.alpha > 0 or not self.max_ticks > 0:
            raise ValueError(f"alpha and max_ticks must be > 0; got {self.alpha}, {self.max_ticks}")
        if not (0 < self.agreement < 1):
            raise ValueError(f"agreement must be in (0, 1); got {self.agreement}")

    def features(self) -> ReadingTiles:
        return ReadingTiles(self.max_ticks, self.n_tiles, self.n_tilings)

    def demon(self, alpha: float | None = None) -> DemonSettings:
        """The learner's settings: the step size per state ``alpha`` (default: this run's)
        shared by the ``n_tilings`` active features."""
        return super().demon((self.alpha if alpha is None else alpha) / self.n_tilings)

    def wheel(self) -> WheelSettings:
        return WheelSettings(encoder_noise=self.encoder_noise)

    def behaviour(self) -> RandomBursts:
        return RandomBursts(self.max_burst_steps, self.epsilon)
