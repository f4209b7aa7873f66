"""The curiosity study's behaviours (by name), one run's settings (:class:`RunSettings`) and
the sweep's (:class:`StudySettings`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

from experiments.common.selection import selection_seeds
from experiments.common.stream import (
    BEHAVIOUR_EPSILON,
    DemonSettings,
    Phase,
    TaskSettings,
    WheelSettings,
    check_in,
    check_positive_int,
)
from experiments.curiosity.rewards import REWARDS, IntrospectiveDemon, RewardName
from experiments.paths import RUNS_DIR
from horde.robot.behaviours import (
    Alternation,
    Behaviour,
    CuriosityQLearning,
    GradientBandit,
    TaskQLearning,
    UniformRandom,
)
from horde.sweep import EXECUTORS, RunSpec

__all__ = [
    "MEASURES",
    "PHASES",
    "SELECTION_PREFIX",
    "RunSettings",
    "StudySettings",
    "make_behaviour",
]

#: the run names of the selection runs start with this
SELECTION_PREFIX = "select-"

PHASES = ("from_scratch", "after_change")
MEASURES = ("fig1_state", "all_states")

BehaviourName = Literal[
    "square_wave_task", "alternate_1", "alternate_2", "alternate_5", "alternate_10",
    "alternate_25", "alternate_50", "random", "curiosity_q", "curiosity_bandit", "blend_25",
    "blend_50",
]  # fmt: skip
"""alternate_<h>: ROTATE and STOP in turn, h steps each; blend_<100·w>: curiosity weight w
(no dot in the name, so report paths like curiosity.blend_25 resolve)"""
Condition = Literal["clean", "encoder_noise", "distractors"]
"""where curiosity may be fooled: "encoder_noise" (relative noise on the velocity reading keeps
θ moving) and "distractors" (demons predicting pure noise add their never-vanishing ‖Δθ‖ to r_c)"""


def make_behaviour(name: str, epsilon: float = 0.01, curiosity_scale: float = 1.0) -> Behaviour:
    """A fresh behaviour by its name, with exploration share ε; a curiosity learner divides r_c
    by ``curiosity_scale``."""
    if not isinstance(name, str):
        raise TypeError(f"behaviour must be a str; got {type(name).__name__} {name!r}")
    names = get_args(BehaviourName)
    if name not in names:
        raise ValueError(f"behaviour must be one of {sorted(names)}; got {name!r}")
    if name == "square_wave_task":
        return TaskQLearning(epsilon=epsilon)
    if name == "random":
        return UniformRandom()  # ε is moot: it is all exploration
    if name.startswith("alternate_"):
        return Alternation(int(name.removeprefix("alternate_")), epsilon=epsilon)
    if name == "curiosity_bandit":
        # The arms a designer would offer: the task behaviour, random, and alternation from
        # every step up to the square wave's own period.
        arms: list[Behaviour] = [TaskQLearning(epsilon=epsilon), UniformRandom()]
        arms += [Alternation(h, epsilon=epsilon) for h in (1, 5, 25)]
        return GradientBandit(arms, block_steps=100, step_size=0.5, reward_scale=curiosity_scale)
    weight = 1.0 if name == "curiosity_q" else int(name.removeprefix("blend_")) / 100
    return CuriosityQLearning(weight=weight, curiosity_scale=curiosity_scale, epsilon=epsilon)


@dataclass(frozen=True)
class RunSettings:
    """One run: one behaviour, one condition, a batch of robots through wood then suspended."""

    band: float = 0.05
    """relative error band: a robot has converged from the first step after which its error
    stays within it to the end of the phase"""
    min_hold_steps: int = 1_000
    """a convergence must hold for at least this many steps before the phase ends"""
    curve_every: int = 200
    """keep the error curves every this many steps"""
    behaviour: BehaviourName = "square_wave_task"
    """the behaviour that drives the robots"""
    condition: Condition = "clean"
    """clean, encoder_noise (noisy velocity readings) or distractors (noise demons in r_c)"""
    epsilon: float = BEHAVIOUR_EPSILON
    """every behaviour's uniform-exploration share, so ρ ≤ 2/ε for every behaviour alike"""
    batch_size: int = 30
    """robots (seeds) simulated together"""
    wood_steps: int = 30_000
    """control steps on wood, from θ = 0 (convergence "from scratch")"""
    suspended_steps: int = 30_000
    """control steps suspended (convergence "after the change")"""
    demon: DemonSettings = field(default_factory=DemonSettings)
    """the time-to-stop demon's GQ(λ) settings, the same for every behaviour (Fig. 1's)"""
    curiosity_scale: float | None = None
    """r_c is divided by this before a curiosity learner sees it; None: the demon's α, since
    ‖Δθ‖ = α‖δ e − …‖, so r_c/α is of order 1 like the task reward, whatever α is"""
    wheel: WheelSettings = field(default_factory=WheelSettings)
    """control period (encoder noise is set by the condition)"""
    task: TaskSettings = field(default_factory=TaskSettings)
    """the square wave of the desired mode"""
    encoder_noise: float = 0.05
    """relative encoder noise in the "encoder_noise" condition"""
    n_distractors: int = 3
    """noise-predicting demons per robot in the "distractors" condition"""
    divergence_bound: float = 1e6
    """|θ| above this is divergence (stopping times are tens of steps)"""
    reward: RewardName = "eq1_fixed"
    """the curiosity reward: eq1_fixed, the seed's Eq. 1 from the fixed-α demon; or one from
    introspective (Autostep) demons (experiments/curiosity/rewards.py)"""
    introspective: IntrospectiveDemon = field(default_factory=IntrospectiveDemon)
    """the Autostep settings of the introspective demons (unused by eq1_fixed)"""

    def __post_init__(self) -> None:
        check_in("band", self.band, "(0, 1)")
        check_in("epsilon", self.epsilon, "(0, 1]")  # so that STOP has b > 0
        if self.curiosity_scale is not None and not self.curiosity_scale > 0:
            raise ValueError(f"curiosity_scale must be > 0 or None; got {self.curiosity_scale!r}")
        make_behaviour(self.behaviour, self.epsilon)  # validates the name
        conditions = get_args(Condition)
        if self.condition not in conditions:
            raise ValueError(f"condition must be one of {conditions}; got {self.condition!r}")
        positive = ("min_hold_steps", "curve_every", "batch_size", "wood_steps", "suspended_steps")
        for name in positive:
            check_positive_int(name, getattr(self, name))
        if not isinstance(self.n_distractors, int) or self.n_distractors < 0:
            raise ValueError(f"n_distractors must be an int >= 0; got {self.n_distractors!r}")
        if not 0 <= self.encoder_noise < 1:
            raise ValueError(f"encoder_noise must be in [0, 1); got {self.encoder_noise!r}")
        check_in("divergence_bound", self.divergence_bound, "> 0")
        if self.reward not in REWARDS:
            raise ValueError(f"reward must be one of {list(REWARDS)}; got {self.reward!r}")

    @property
    def r_c_scale(self) -> float:
        """What r_c is divided by: ``curiosity_scale``, or by default the step size behind ‖Δθ‖
        (the demon's α for eq1_fixed, α₀ for eq1_autostep) and 1 for every other reward."""
        if self.curiosity_scale is not None:
            return self.curiosity_scale
        if self.reward == "eq1_fixed":
            return float(self.demon.alpha)
        return self.introspective.alpha0 if self.reward == "eq1_autostep" else 1.0

    @property
    def phases(self) -> list[Phase]:
        return [Phase("wood", self.wood_steps), Phase("suspended", self.suspended_steps)]


@dataclass
class StudySettings:
    """The curiosity study: every behaviour, clean and under noise; writes data/curiosity/."""

    run: RunSettings = RunSettings()
    """settings shared by every run (its behaviour and condition are overridden)"""
    behaviours: tuple[BehaviourName, ...] = get_args(BehaviourName)
    """behaviours compared in the clean condition"""
    noise_behaviours: tuple[BehaviourName, ...] = (
        "square_wave_task",
        "curiosity_q",
        "curiosity_bandit",
    )
    """behaviours also run in the encoder_noise condition"""
    distractor_behaviours: tuple[BehaviourName, ...] = ("curiosity_q", "curiosity_bandit")
    """behaviours also run in the distractors condition (a behaviour that ignores r_c would run
    the clean stream; tested)"""
    seed: int = 0
    """the seed of every reported run (the B robots of a run get independent streams from it)"""
    selection_seed: int = selection_seeds(1)[0]
    """the seed of the selection runs (>= 1000, never reported), on which the alternation that
    curiosity is compared with is chosen"""
    selection_batch_size: int = 10
    """robots per selection run (fewer than reported: the choice needs less precision)"""
    out_dir: Path = RUNS_DIR / "curiosity"
    """where run files, tidy tables and results.json go"""
    executor: Literal["local", "serial", "submitit-local", "slurm"] = "local"
    """local (parallel processes), serial, submitit-local or slurm (:mod:`horde.sweep`)"""
    max_workers: int | None = 2
    """parallel processes for the local executor"""
    slurm_parameters: dict[str, Any] = field(default_factory=dict)
    """extra submitit parameters for executor="slurm" (e.g. slurm_partition)"""

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}; got {self.executor!r}")
        for name in (*self.behaviours, *self.noise_behaviours, *self.distractor_behaviours):
            make_behaviour(name)
        if self.selection_seed in (self.seed,) or self.selection_seed < selection_seeds(1)[0]:
            raise ValueError(
                f"selection_seed must be >= {selection_seeds(1)[0]} and differ from seed; "
                f"got {self.selection_seed!r}"
            )
        check_positive_int("selection_batch_size", self.selection_batch_size)

    @property
    def alternations(self) -> list[BehaviourName]:
        """The alternations among the clean behaviours: the selection's grid."""
        return [name for name in self.behaviours if name.startswith("alternate_")]

    def specs(self) -> list[RunSpec]:
        """One run per behaviour and condition, named ``<behaviour>-<condition>``, then one
        selection run per alternation (``select-<behaviour>``, ``selection_batch_size`` robots,
        ``selection_seed``)."""
        runs: list[tuple[BehaviourName, Condition]] = [(name, "clean") for name in self.behaviours]
        runs += [(name, "encoder_noise") for name in self.noise_behaviours]
        runs += [(name, "distractors") for name in self.distractor_behaviours]
        specs = [
            RunSpec(f"{b}-{c}", dataclasses.replace(self.run, behaviour=b, condition=c), self.seed)
            for b, c in runs
        ]
        small = dataclasses.replace(self.run, batch_size=self.selection_batch_size)
        specs += [
            RunSpec(
                f"{SELECTION_PREFIX}{b}",
                dataclasses.replace(small, behaviour=b, condition="clean"),
                self.selection_seed,
            )
            for b in self.alternations
        ]
        return specs
