"""The adaptation study's settings."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from experiments.common.stream import (
    BEHAVIOUR_EPSILON,
    DemonSettings,
    Phase,
    TaskSettings,
    WheelSettings,
    check_in,
    check_positive_int,
)
from experiments.paths import DATA_DIR
from horde.robot.behaviours import TaskQLearning

#: the baseline's name: GQ(λ), the learner of Fig. 1
BASELINE = "gq"
#: every learner the study knows (:data:`experiments.adaptation.panel.LEARNERS`)
LEARNER_NAMES = ("gq", "true_online", "autostep", "autostep_capped")


@dataclass(frozen=True)
class AdaptationSettings:
    """Fig. 1's setup (wood, then suspended, from θ = 0) for each learner at its best α, all
    on the same robots' streams; a robot not converged by a phase's end is censored there."""

    seed: int = 0
    """seed of the reported run (split into the robots' wheel, behaviour and action streams)"""
    n_seeds: int = 30
    """robots run at once, each its own seed stream (≥ 2: every interval is over the robots)"""
    selection_seed_offset: int = 1000
    """α is chosen on the run of seed + this offset (never on the reported seed)"""
    selection_robots: int = 10
    """robots in the α-selection run"""
    learners: tuple[str, ...] = LEARNER_NAMES
    """the learners compared; the first must be the baseline, ``gq``"""
    alphas: tuple[float, ...] = (0.001, 0.0025, 0.005, 0.01, 0.02, 0.05)
    """the α grid every learner chooses from (Autostep: the initial α₀); Fig. 1's is 0.005"""
    eligible_share: float = 0.8
    """an α is eligible if it converges from scratch on this share of the selection robots"""
    eta: float = 0.0
    """GQ(λ) η (moot at λ = 1)"""
    lam: float = 1.0
    """GQ(λ) λ = 1: a Monte-Carlo average"""
    epsilon: float = BEHAVIOUR_EPSILON
    """the task behaviour's exploration ε (Fig. 1's)"""
    behaviour_step_size: float = 0.5
    """the task Q-learner's step size"""
    wood_steps: int = 30_000
    """control steps on wood from θ = 0 ("from scratch"), before the robot is suspended"""
    suspended_steps: int = 30_000
    """control steps suspended (convergence "after the change")"""
    band: float = 0.05
    """relative error band: converged from the first step whose error stays in it to the end"""
    min_hold_steps: int = 1_000
    """a convergence must hold for at least this many steps before the phase ends"""
    curve_every: int = 100
    """keep the error curves every this many steps"""
    swing_periods: int = 20
    """task periods at each phase's end over which the within-period swing is averaged"""
    out_dir: Path = DATA_DIR / "adaptation"
    """where the data files are written"""

    def __post_init__(self) -> None:
        for name in ("n_seeds", "selection_robots", "wood_steps", "suspended_steps",
                     "min_hold_steps", "curve_every", "swing_periods"):  # fmt: skip
            check_positive_int(name, getattr(self, name))
        for name in ("n_seeds", "selection_robots"):
            if getattr(self, name) < 2:
                raise ValueError(f"{name} must be >= 2 for intervals; got {getattr(self, name)}")
        if self.selection_seed_offset == 0:
            raise ValueError("selection_seed_offset must not be 0: α is chosen on another seed")
        if not self.learners or self.learners[0] != BASELINE:
            raise ValueError(f"learners must start with the baseline 'gq'; got {self.learners!r}")
        unknown = [n for n in self.learners if n not in LEARNER_NAMES]
        if unknown or len(set(self.learners)) != len(self.learners):
            raise ValueError(
                f"learners must be distinct names from {LEARNER_NAMES}; got {self.learners!r}"
            )
        if not self.alphas or not all(a > 0 for a in self.alphas):
            raise ValueError(f"alphas must be a non-empty grid of α > 0; got {self.alphas!r}")
        check_in("eligible_share", self.eligible_share, "[0, 1]")
        self.demon()  # checks η and λ
        check_in("epsilon", self.epsilon, "[0, 1]")
        check_in("band", self.band, "(0, 1)")

    @property
    def selection_seed(self) -> int:
        return self.seed + self.selection_seed_offset

    def demon(self) -> DemonSettings:
        return DemonSettings(eta=self.eta, lam=self.lam)

    def wheel(self) -> WheelSettings:
        return WheelSettings()

    def task(self) -> TaskSettings:
        return TaskSettings()

    def phases(self) -> list[Phase]:
        return [Phase("wood", self.wood_steps), Phase("suspended", self.suspended_steps)]

    def behaviour(self) -> TaskQLearning:
        return TaskQLearning(step_size=self.behaviour_step_size, epsilon=self.epsilon)
