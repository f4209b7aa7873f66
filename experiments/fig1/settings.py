"""Fig. 1's settings (a frozen dataclass behind the tyro CLI) and its fixed constants."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from experiments.common.settings import Fig1RunSettings
from experiments.paths import DATA_DIR

__all__ = ["AGREEMENT", "VALUES_FORMAT", "Fig1Settings"]

#: Relative agreement the issue asks for between prediction and truth.
AGREEMENT = 0.05
#: Float format of the per-step value file: 5 significant digits keep data/fig1 small.
VALUES_FORMAT = "%.5g"


@dataclass(frozen=True)
class Fig1Settings(Fig1RunSettings):
    """Fig. 1: the time-to-stop demon on wood, then suspended; every surface for the table."""

    snapshot_every: int = 1_000
    """steps between rows of values.csv"""
    ablation: tuple[tuple[float, float, float], ...] = (
        (0.05, 1.0, 0.01),
        (0.02, 1.0, 0.01),
        (0.005, 1.0, 0.05),
        (0.005, 0.9, 0.01),
        (0.005, 1.0, 0.0),
    )
    """(α, λ, ε) run on suspended alone, to show why the defaults were chosen (empty: none)"""
    ablation_seeds: int = 10
    """robots per ablation run (≥ 2)"""
    ablation_steps: int = 20_000
    """control steps per ablation run"""
    out_dir: Path = DATA_DIR / "fig1"
    """where the data files are written"""

    POSITIVE_INTS: ClassVar[tuple[str, ...]] = ("snapshot_every", "ablation_seeds",
                                                "ablation_steps")  # fmt: skip
    WINDOWED: ClassVar[tuple[str, ...]] = ("ablation_steps",)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.ablation_seeds < 2:
            raise ValueError(f"ablation_seeds must be >= 2; got {self.ablation_seeds}")
        for alpha, lam, eps in self.ablation:
            if not (alpha > 0 and 0 <= lam <= 1 and 0 <= eps <= 1):
                raise ValueError(
                    f"ablation entries must be (α > 0, λ in [0, 1], ε in [0, 1]); got "
                    f"{(alpha, lam, eps)}"
                )
