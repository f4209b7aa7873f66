"""The soak's settings (see :mod:`experiments.soak`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from experiments.common.checks import check_positive_int
from experiments.common.settings import (
    BEHAVIOUR_EPSILON,
    DEFAULT_DEMON,
    TaskPhasesSettings,
)
from experiments.paths import REPO_ROOT

__all__ = ["RESULTS_NAME", "TABLE_PATH", "SoakSettings"]

#: The paper's rendering of the results file.
TABLE_PATH = REPO_ROOT / "paper" / "soak.md"
#: The results file (not ``results.json``: the report merges those, and the soak is no result).
RESULTS_NAME = "soak_results.json"


@dataclass(frozen=True)
class SoakSettings:
    """The soak: the Fig. 1 stream for 10⁷ steps, then a 1000-demon horde for 10⁶."""

    seed: int = 0
    """seed of both runs' wheel noise, behaviour and action draws"""
    stream_steps: int = 10_000_000
    """control steps of the Fig. 1 stream (half on wood, then half suspended)"""
    horde_steps: int = 1_000_000
    """steps of the horde run (half on wood, then half suspended)"""
    horde_questions: int = 1000
    """demons in the horde run"""
    warmup_steps: int = 100_000
    """steps before the memory "at start" is read (buffers made, kernels compiled)"""
    sample_every: int = 100_000
    """steps between memory and finiteness samples (and the draws of action uniforms)"""
    max_growth_bytes: int = 1_000_000
    """the most the resident memory may grow after warm-up (1 MB)"""
    alpha: float = DEFAULT_DEMON.alpha
    """the time-to-stop demon's α (Fig. 1's)"""
    lam: float = DEFAULT_DEMON.lam
    """the time-to-stop demon's λ (Fig. 1's)"""
    epsilon: float = BEHAVIOUR_EPSILON
    """the task behaviour's exploration ε (Fig. 1's)"""
    behaviour_step_size: float = TaskPhasesSettings.behaviour_step_size
    """the task behaviour's Q-learning step size (Fig. 1's)"""
    horde_alpha: float = 0.01
    """the horde's α"""
    horde_eta: float = 0.1
    """the horde's η"""
    horde_lam: float = 0.5
    """the horde's λ"""
    horde_epsilon: float = 0.1
    """the task behaviour's ε in the horde run (ρ ≤ 2/ε for the STOP and ROTATE demons)"""
    checkpoint_every: int = 500_000
    """steps between saves (a multiple of sample_every; 0: none); a rerun resumes from them"""
    out_dir: Path = REPO_ROOT / "data" / "soak"
    """where soak_results.json goes"""
    table: Path = TABLE_PATH
    """where the markdown table goes"""

    def __post_init__(self) -> None:
        for name in ("stream_steps", "horde_steps", "horde_questions", "sample_every"):
            check_positive_int(name, getattr(self, name))
        every = self.checkpoint_every
        if (
            isinstance(every, bool)
            or not isinstance(every, int)
            or every < 0
            or every % (self.sample_every)
        ):
            raise ValueError(
                f"checkpoint_every must be 0 or a positive multiple of sample_every "
                f"({self.sample_every}); got {every!r}"
            )
        if not 0 <= self.warmup_steps < min(self.stream_steps, self.horde_steps):
            raise ValueError(
                f"warmup_steps must be in [0, min(stream_steps, horde_steps)); got "
                f"{self.warmup_steps}"
            )
