"""The soak's settings (see :mod:`experiments.soak`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from experiments.common.stream import BEHAVIOUR_EPSILON, DemonSettings, check_positive_int
from experiments.paths import DATA_DIR, REPO_ROOT, RUNS_DIR

#: The results file (not ``results.json``: the report merges those, and the soak is no result).
RESULTS_NAME = "soak_results.json"
#: GQ(λ)'s own full soak, shown beside a bounded learner's (:attr:`SoakSettings.beside`).
GQ_RESULTS = DATA_DIR / "soak" / "soak_results_gq.json"
#: The learners the soak can run: GQ(λ) (ρ_t in its trace), gradient Retrace (κ_t = λ min(1,
#: ρ_t)) and gradient tree backup (κ_t = λ π(a_t|s_t)); see :mod:`horde.learners.bounded`.
LearnerName = Literal["gq", "retrace", "tree_backup"]
LEARNERS: tuple[LearnerName, ...] = ("gq", "retrace", "tree_backup")


@dataclass(frozen=True)
class MemoryCheckSettings:
    """When the soak's monitor samples a run, and how much growth it still calls flat."""

    warmup_steps: int = 100_000
    """steps before the memory "at start" is read (buffers made, kernels compiled)"""
    sample_every: int = 100_000
    """steps between memory and finiteness samples (and the draws of action uniforms)"""
    max_growth_bytes: int = 1_000_000
    """the most the resident memory may grow after warm-up (1 MB)"""

    def __post_init__(self) -> None:
        check_positive_int("sample_every", self.sample_every)
        for name in ("warmup_steps", "max_growth_bytes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be an int >= 0; got {value!r}")


@dataclass(frozen=True)
class SoakSettings:
    """The soak: the Fig. 1 stream for 10⁷ steps, then a 1000-demon horde for 10⁶."""

    seed: int = 0
    """seed of both runs' wheel noise, behaviour and action draws"""
    learner: LearnerName = "retrace"
    """both runs' learner (the stream's time-to-stop demon and every horde demon), with the α,
    η, λ below: gq (GQ(λ)), retrace (gradient Retrace) or tree_backup (GTB(λ))"""
    stream_steps: int = 10_000_000
    """control steps of the Fig. 1 stream (half on wood, then half suspended)"""
    stream_demon: DemonSettings = field(default_factory=DemonSettings)
    """the time-to-stop demon's GQ(λ) (Fig. 1's)"""
    epsilon: float = BEHAVIOUR_EPSILON
    """the task behaviour's exploration ε in the stream (Fig. 1's)"""
    behaviour_step_size: float = 0.5
    """the task behaviour's Q-learning step size, both runs (Fig. 1's)"""
    horde_steps: int = 1_000_000
    """steps of the horde run (half on wood, then half suspended)"""
    horde_questions: int = 1000
    """demons in the horde run"""
    horde_demon: DemonSettings = field(
        default_factory=lambda: DemonSettings(alpha=0.01, eta=0.1, lam=0.5)
    )
    """every horde demon's GQ(λ) (λ = 0.5 bootstraps, so η = 0.1 corrects the gradient)"""
    horde_epsilon: float = 0.1
    """the task behaviour's ε in the horde run (ρ ≤ 2/ε for the STOP and ROTATE demons)"""
    memory: MemoryCheckSettings = field(default_factory=MemoryCheckSettings)
    """when memory and θ are sampled, and the growth allowed (:mod:`experiments.soak.monitor`)"""
    checkpoint_every: int = 500_000
    """steps between saves (a multiple of memory.sample_every; 0: none); a rerun resumes from
    them"""
    out_dir: Path = RUNS_DIR / "soak"
    """where soak_results.json goes"""
    table: Path = REPO_ROOT / "paper" / "soak.md"
    """where the markdown table goes"""
    beside: Path | None = GQ_RESULTS
    """another soak's results file, shown beside this one's in the table (default GQ(λ)'s own
    full soak); none: only this one's"""

    def __post_init__(self) -> None:
        if self.learner not in LEARNERS:
            raise ValueError(f"learner must be one of {LEARNERS}; got {self.learner!r}")
        for name in ("stream_steps", "horde_steps", "horde_questions"):
            check_positive_int(name, getattr(self, name))
        every, sample_every = self.checkpoint_every, self.memory.sample_every
        if (
            isinstance(every, bool)
            or not isinstance(every, int)
            or every < 0
            or every % sample_every
        ):
            raise ValueError(
                f"checkpoint_every must be 0 or a positive multiple of memory.sample_every "
                f"({sample_every}); got {every!r}"
            )
        if not self.memory.warmup_steps < min(self.stream_steps, self.horde_steps):
            raise ValueError(
                f"memory.warmup_steps must be in [0, min(stream_steps, horde_steps)); got "
                f"{self.memory.warmup_steps}"
            )
