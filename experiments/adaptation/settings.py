"""The adaptation study's settings: a frozen dataclass behind the tyro CLI."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from experiments.common.settings import (
    BandConvergenceSettings,
    RobotsSettings,
    TaskPhasesSettings,
)
from experiments.paths import DATA_DIR

__all__ = ["BASELINE", "LEARNER_NAMES", "AdaptationSettings", "AlphaSelectionSettings"]

BASELINE = "gq"
"""the baseline's name: GQ(λ), the learner of Fig. 1"""
LEARNER_NAMES = ("gq", "true_online", "autostep", "autostep_capped")
"""every learner the study knows (:data:`experiments.adaptation.panel.LEARNERS`)"""


@dataclass(frozen=True)
class AlphaSelectionSettings(RobotsSettings):
    """Which learners are compared, and how each one's α is chosen (on another seed)."""

    selection_seed_offset: int = 1000
    """the α of each learner is chosen on the run of seed + this offset (never the reported
    seed: the choice must not see the data it is judged on)"""
    selection_robots: int = 10
    """robots in the α-selection run"""
    learners: tuple[str, ...] = LEARNER_NAMES
    """the learners compared; the first must be the baseline, ``gq``"""
    alphas: tuple[float, ...] = (0.001, 0.0025, 0.005, 0.01, 0.02, 0.05)
    """the α grid every learner chooses from (for Autostep, the initial step size α₀); 0.005
    is Fig. 1's α"""
    eligible_share: float = 0.8
    """an α is eligible if the learner converges from scratch (on wood) on at least this
    share of the selection run's robots: Fig. 1 changes the surface once the demon knows wood"""

    POSITIVE_INTS: ClassVar[tuple[str, ...]] = ("selection_robots",)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.selection_robots < 2:
            raise ValueError(
                f"selection_robots must be >= 2 for intervals; got {self.selection_robots}"
            )
        if self.selection_seed_offset == 0:
            raise ValueError("selection_seed_offset must not be 0: α is chosen on another seed")
        if not self.learners or self.learners[0] != "gq":
            raise ValueError(f"learners must start with the baseline 'gq'; got {self.learners!r}")
        unknown = [n for n in self.learners if n not in LEARNER_NAMES]
        if unknown or len(set(self.learners)) != len(self.learners):
            raise ValueError(
                f"learners must be distinct names from {LEARNER_NAMES}; got {self.learners!r}"
            )
        if not self.alphas or not all(a > 0 for a in self.alphas):
            raise ValueError(f"alphas must be a non-empty grid of α > 0; got {self.alphas!r}")
        if not 0 <= self.eligible_share <= 1:
            raise ValueError(f"eligible_share must be in [0, 1]; got {self.eligible_share!r}")

    @property
    def selection_seed(self) -> int:
        return self.seed + self.selection_seed_offset


@dataclass(frozen=True)
class AdaptationSettings(BandConvergenceSettings, TaskPhasesSettings, AlphaSelectionSettings):
    """Fig. 1's setup (wood, then suspended, from θ = 0) for each learner at its best α.

    Every learner learns from the same robots' streams, with Fig. 1's η and λ; a robot not
    converged by the end of a phase is censored there.
    """

    wood_steps: int = 30_000
    suspended_steps: int = 30_000
    curve_every: int = 100
    swing_periods: int = 20
    """task periods at each phase's end over which the prediction's within-period swing is
    averaged"""
    out_dir: Path = DATA_DIR / "adaptation"
    """where the data files are written"""

    POSITIVE_INTS: ClassVar[tuple[str, ...]] = ("swing_periods",)

    def __post_init__(self) -> None:
        super().__post_init__()
