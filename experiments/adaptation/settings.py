"""The adaptation study's settings."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from experiments.adaptation.panel import Member
from experiments.common.selection import SELECTION_SEED_BASE, selection_seeds
from experiments.common.stream import (
    BEHAVIOUR_EPSILON,
    DemonSettings,
    Phase,
    TaskSettings,
    WheelSettings,
    check_in,
    check_positive_int,
)
from experiments.paths import RUNS_DIR
from horde.robot.behaviours import TaskQLearning

#: the baseline's name: GQ(λ), the learner of Fig. 1
BASELINE = "gq"
#: every learner the study reports: GQ(λ), true online GQ(λ), Autostep at the published μ and
#: no ceiling (only α₀ chosen), and Autostep with μ, the ceiling and α₀ all chosen
LEARNER_NAMES = ("gq", "true_online", "autostep", "autostep_tuned")
#: Autostep's published settings (Mahmood, Sutton, Degris & Pilarski 2012 recommend "μ = 10⁻²,
#: τ = 10⁴" recommended for every problem) and no ceiling on the step sizes
PUBLISHED_MU = 0.01
PUBLISHED_TAU = 1e4
#: ``autostep_tuned``'s truncation of ρ in its traces, c = γλ min(ρ, 1): Retrace's (Munos et
#: al. 2016), tree backup's for this deterministic target; without it a ρ = 200 step jolts
#: the trace of a state not active then, where Autostep's normaliser cannot see it (issue 19)
TUNED_RHO_MAX = 1.0


@dataclass(frozen=True)
class AdaptationSettings:
    """Fig. 1's setup (wood, then suspended, from θ = 0) for each learner at its best α, all
    on the same robots' streams; a robot not converged by a phase's end is censored there."""

    seed: int = 0
    """seed of the reported run (split into the robots' wheel, behaviour and action streams)"""
    n_seeds: int = 30
    """robots run at once, each its own seed stream (≥ 2: every interval is over the robots)"""
    selection_seed_offset: int = SELECTION_SEED_BASE
    """the settings are chosen on the run of seed + this offset, a selection seed (≥ 1000,
    never a reported seed)"""
    selection_robots: int = 10
    """robots in the selection run"""
    learners: tuple[str, ...] = LEARNER_NAMES
    """the learners compared, each one of gq, true_online, autostep, autostep_tuned; the first
    must be the baseline, gq"""
    alphas: tuple[float, ...] = (0.001, 0.0025, 0.005, 0.01, 0.02, 0.05)
    """the α grid every learner chooses from (Autostep: the initial α₀); Fig. 1's is 0.005"""
    autostep_mus: tuple[float, ...] = (0.01, 0.03, 0.1)
    """the μ grid of ``autostep_tuned`` (``autostep`` has the published 0.01)"""
    autostep_ceilings: tuple[float | None, ...] = (0.05, None)
    """the grid of ``autostep_tuned``'s ceiling α_max on every step size (None: no ceiling,
    ``autostep``'s)"""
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
    out_dir: Path = RUNS_DIR / "adaptation"
    """where the data files are written"""

    def __post_init__(self) -> None:
        for name in ("n_seeds", "selection_robots", "wood_steps", "suspended_steps",
                     "min_hold_steps", "curve_every", "swing_periods"):  # fmt: skip
            check_positive_int(name, getattr(self, name))
        for name in ("n_seeds", "selection_robots"):
            if getattr(self, name) < 2:
                raise ValueError(f"{name} must be >= 2 for intervals; got {getattr(self, name)}")
        if not 0 <= self.seed < SELECTION_SEED_BASE:
            raise ValueError(
                f"seed must be in [0, {SELECTION_SEED_BASE}) (a reported seed); got {self.seed}"
            )
        if self.seed + self.selection_seed_offset < SELECTION_SEED_BASE:
            raise ValueError(
                f"selection_seed_offset must make seed + offset >= {SELECTION_SEED_BASE} (a "
                f"selection seed); got {self.selection_seed_offset} with seed {self.seed}"
            )
        if not self.learners or self.learners[0] != BASELINE:
            raise ValueError(f"learners must start with the baseline 'gq'; got {self.learners!r}")
        unknown = [n for n in self.learners if n not in LEARNER_NAMES]
        if unknown or len(set(self.learners)) != len(self.learners):
            raise ValueError(
                f"learners must be distinct names from {LEARNER_NAMES}; got {self.learners!r}"
            )
        if not self.alphas or not all(a > 0 for a in self.alphas):
            raise ValueError(f"alphas must be a non-empty grid of α > 0; got {self.alphas!r}")
        if not self.autostep_mus or not all(m >= 0 for m in self.autostep_mus):
            raise ValueError(f"autostep_mus must be a non-empty grid of μ >= 0; got "
                             f"{self.autostep_mus!r}")  # fmt: skip
        if not self.autostep_ceilings or not all(
            c is None or c > 0 for c in self.autostep_ceilings
        ):
            raise ValueError(f"autostep_ceilings must be a non-empty grid of α_max > 0 or None; "
                             f"got {self.autostep_ceilings!r}")  # fmt: skip
        self.demon()  # checks η and λ
        check_in("epsilon", self.epsilon, "[0, 1]")
        check_in("band", self.band, "(0, 1)")

    @property
    def selection_seeds(self) -> list[int]:
        """The selection run's master seed, seed + ``selection_seed_offset`` (1000 + seed by
        default): a rerun on another seed selects again, on its own selection seed."""
        return selection_seeds(
            1, offset=self.seed + self.selection_seed_offset - SELECTION_SEED_BASE
        )

    def grid(self, learner: str) -> list[Member]:
        """The settings ``learner`` chooses from: every α of the grid (Autostep: α₀), and for
        ``autostep_tuned`` every μ and ceiling too."""
        if learner in ("gq", "true_online"):
            return [Member(learner, a) for a in self.alphas]
        if learner == "autostep":
            return [Member("autostep", a, PUBLISHED_MU, math.inf) for a in self.alphas]
        if learner == "autostep_tuned":
            return [Member("autostep", a, mu, math.inf if c is None else c, TUNED_RHO_MAX)
                    for mu in self.autostep_mus for c in self.autostep_ceilings
                    for a in self.alphas]  # fmt: skip
        raise ValueError(f"learner must be one of {LEARNER_NAMES}; got {learner!r}")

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
