"""Settings of the full-speed Fig. 1 (``python -m experiments.fig1_full_speed --help``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from experiments.common.settings import Fig1RunSettings
from experiments.paths import REPO_ROOT

__all__ = ["FullSpeedSettings"]


@dataclass(frozen=True)
class FullSpeedSettings(Fig1RunSettings):
    """Fig. 1 with the previous action in the state: wood, then suspended; every surface alone.

    Fig. 1's settings, but for α and 32 000 steps in each phase.
    """

    alpha: float = 0.015
    """GQ(λ) step size α. Fig. 1's 0.005 is too slow here: the full-speed state is visited once
    per 10 s period, so θ closes (1 − α) of its gap per period, a time constant of 1/α = 200
    periods; 0.015 gives 67. Its cost is the online accumulating-trace bias, −α Σ m over the
    m-th repeated visits to the aliased states that follow (about −α n²/2, n the steps the
    wheel still reads level 7 after STOP), measured in the report's α table"""
    wood_steps: int = 32_000
    suspended_steps: int = 32_000
    other_surface_steps: int = 32_000
    alpha_study: tuple[float, ...] = ()
    """other α run on suspended alone (``alpha_study_steps``, ``alpha_study_seed``) for the
    step-size table; empty: none"""
    alpha_study_steps: int = 30_000
    """control steps of each α-study run"""
    alpha_study_seed: int = 1
    """seed of the α study (not the reported seed, so α is not tuned on the reported run)"""
    out_dir: Path = REPO_ROOT / "data" / "fig1_full_speed"
    """where the data files are written"""

    POSITIVE_INTS: ClassVar[tuple[str, ...]] = ("alpha_study_steps",)
    WINDOWED: ClassVar[tuple[str, ...]] = ("alpha_study_steps",)

    def __post_init__(self) -> None:
        super().__post_init__()
        for alpha in self.alpha_study:
            if not alpha > 0:
                raise ValueError(f"every α must be > 0; got {alpha!r}")
