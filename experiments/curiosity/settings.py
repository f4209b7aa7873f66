"""The curiosity study's settings: one run (:class:`RunSettings`) and the sweep
(:class:`StudySettings`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

from experiments.common.settings import (
    BEHAVIOUR_EPSILON,
    DemonSettings,
    Phase,
    TaskSettings,
    WheelSettings,
    check_in,
    check_positive_int,
)
from experiments.curiosity.behaviours import (
    CONDITIONS,
    DISTRACTOR_BEHAVIOURS,
    NOISE_BEHAVIOURS,
    BehaviourName,
    Condition,
    make_behaviour,
)
from experiments.paths import DATA_DIR
from horde.sweep import EXECUTORS, RunSpec

__all__ = ["Executor", "RunSettings", "StudySettings"]

Executor = Literal["local", "serial", "submitit-local", "slurm"]
"""how the runs are executed (:data:`horde.sweep.EXECUTORS`)"""
if get_args(Executor) != EXECUTORS:
    raise RuntimeError("Executor must list horde.sweep.EXECUTORS")


@dataclass(frozen=True)
class RunSettings:
    """One run: one behaviour, one condition, a batch of robots through wood then suspended."""

    band: float = 0.05
    """relative error band of convergence: a robot has converged at the first step from which
    its error stays within it to the end of the phase"""
    min_hold_steps: int = 1_000
    """a convergence must hold for at least this many steps before the phase ends"""
    curve_every: int = 200
    """keep the error curves every this many steps"""
    behaviour: BehaviourName = "square_wave_task"
    """the behaviour that drives the robots"""
    condition: Condition = "clean"
    """clean, encoder_noise (noisy velocity readings) or distractors (noise demons in r_c)"""
    epsilon: float = BEHAVIOUR_EPSILON
    """every behaviour's uniform-exploration share (Fig. 1's task behaviour: 0.01), so
    b(STOP|s) ≥ ε/2 and ρ ≤ 2/ε = 200 for every behaviour alike"""
    batch_size: int = 30
    """robots (seeds) simulated together"""
    wood_steps: int = 30_000
    """control steps on wood, from θ = 0 (convergence "from scratch")"""
    suspended_steps: int = 30_000
    """control steps suspended, after the change (convergence "after the change")"""
    demon: DemonSettings = field(default_factory=DemonSettings)
    """the time-to-stop demon's GQ(λ) settings, the same for every behaviour (Fig. 1's)"""
    curiosity_scale: float | None = None
    """r_c is divided by this before a curiosity learner sees it; None: the demon's α, since
    ‖Δθ‖ = α‖δ e − …‖, so r_c/α is in steps of prediction, of order 1 like the task reward,
    whatever α is (a blend then weighs the two on a common scale)"""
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

    def __post_init__(self) -> None:
        check_in("band", self.band, "(0, 1)")
        check_in("epsilon", self.epsilon, "(0, 1]")  # so that STOP has b > 0
        if self.curiosity_scale is not None and not self.curiosity_scale > 0:
            raise ValueError(f"curiosity_scale must be > 0 or None; got {self.curiosity_scale!r}")
        make_behaviour(self.behaviour, self.epsilon)  # validates the name
        if self.condition not in CONDITIONS:
            raise ValueError(f"condition must be one of {CONDITIONS}; got {self.condition!r}")
        for name in ("min_hold_steps", "curve_every", "batch_size", "wood_steps",
                     "suspended_steps"):  # fmt: skip
            check_positive_int(name, getattr(self, name))
        if not isinstance(self.n_distractors, int) or self.n_distractors < 0:
            raise ValueError(f"n_distractors must be an int >= 0; got {self.n_distractors!r}")
        if not 0 <= self.encoder_noise < 1:
            raise ValueError(f"encoder_noise must be in [0, 1); got {self.encoder_noise!r}")
        if not self.divergence_bound > 0:
            raise ValueError(f"divergence_bound must be > 0; got {self.divergence_bound!r}")

    @property
    def r_c_scale(self) -> float:
        return float(self.demon.alpha) if self.curiosity_scale is None else self.curiosity_scale

    @property
    def name(self) -> str:
        """The run's file name: what was run."""
        return f"{self.behaviour}-{self.condition}"

    @property
    def phases(self) -> list[Phase]:
        return [Phase("wood", self.wood_steps), Phase("suspended", self.suspended_steps)]

    @property
    def noise(self) -> float:
        return self.encoder_noise if self.condition == "encoder_noise" else 0.0

    @property
    def distractors(self) -> int:
        return self.n_distractors if self.condition == "distractors" else 0


@dataclass
class StudySettings:
    """The curiosity study: every behaviour, clean and under noise; writes data/curiosity/."""

    run: RunSettings = RunSettings()
    """settings shared by every run (its behaviour and condition are overridden)"""
    behaviours: tuple[BehaviourName, ...] = get_args(BehaviourName)
    """behaviours compared in the clean condition"""
    noise_behaviours: tuple[BehaviourName, ...] = NOISE_BEHAVIOURS
    """behaviours also run in the encoder_noise condition"""
    distractor_behaviours: tuple[BehaviourName, ...] = DISTRACTOR_BEHAVIOURS
    """behaviours also run in the distractors condition"""
    seed: int = 0
    """the seed of every run (the B robots of a run get independent streams from it)"""
    out_dir: Path = DATA_DIR / "curiosity"
    """where run files, tidy tables and results.json go"""
    executor: Executor = "local"
    """local (parallel processes), serial, submitit-local or slurm"""
    max_workers: int | None = 2
    """parallel processes for the local executor"""
    slurm_parameters: dict[str, Any] = field(default_factory=dict)
    """extra submitit parameters for executor="slurm" (e.g. slurm_partition)"""

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}; got {self.executor!r}")
        for name in (*self.behaviours, *self.noise_behaviours, *self.distractor_behaviours):
            make_behaviour(name)

    def specs(self) -> list[RunSpec]:
        runs = [
            dataclasses.replace(self.run, behaviour=name, condition="clean")
            for name in self.behaviours
        ]
        runs += [
            dataclasses.replace(self.run, behaviour=name, condition="encoder_noise")
            for name in self.noise_behaviours
        ]
        runs += [
            dataclasses.replace(self.run, behaviour=name, condition="distractors")
            for name in self.distractor_behaviours
        ]
        return [RunSpec(name=r.name, settings=r, seed=self.seed) for r in runs]
