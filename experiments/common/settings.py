"""Settings every experiment shares, in one neutral place (no experiment imports another's).

A new experiment nests :class:`DemonSettings`, :class:`WheelSettings` and :class:`TaskSettings`
in its own frozen settings dataclass (tyro then offers ``--demon.alpha`` etc.), or builds its
settings from the flat field groups below, as Fig. 1 and the studies grown from it do:

* :class:`RobotsSettings`: the seed and the number of robots (the base of every group);
* :class:`StepSizeSettings`: the demon's α (Fig. 1's);
* :class:`OffPolicySettings`: the demon's η and λ and the behaviour's ε (Fig. 1's);
* :class:`TaskPhasesSettings`: the task Q-learner, wood then suspended;
* :class:`BandConvergenceSettings`: the per-robot band criterion of convergence
  (:func:`experiments.common.convergence.convergence_step`), shared by the curiosity study and
  the adaptation study;
* :class:`Fig1RunSettings`: Fig. 1's protocol (every other surface alone, the window
  convergence criterion), the base of ``experiments.fig1`` and ``experiments.fig1_full_speed``.

A group checks its own fields in ``__post_init__`` (each class lists its positive ints in
``POSITIVE_INTS``). The fields of a class built from several groups come in the reverse order
of its bases (dataclasses walk the reversed method resolution order): a class's bases are
listed so that its settings records (``metadata.json``, ``results.json``) keep their key order.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

from experiments.common.checks import check_positive_int
from horde.robot.behaviours import TaskQLearning
from horde.robot.wheel import SURFACES

__all__ = [
    "BEHAVIOUR_EPSILON",
    "DEFAULT_DEMON",
    "DEFAULT_TASK",
    "DEFAULT_WHEEL",
    "BandConvergenceSettings",
    "DemonSettings",
    "Fig1RunSettings",
    "OffPolicySettings",
    "Phase",
    "RobotsSettings",
    "StepSizeSettings",
    "TaskPhasesSettings",
    "TaskSettings",
    "WheelSettings",
    "check_positive_int",
    "settings_record",
]


@dataclass(frozen=True)
class DemonSettings:
    """A demon's GQ(λ) settings; the defaults are Fig. 1's time-to-stop demon's, shared by every
    study."""

    alpha: float = 0.005
    """GQ(λ) step size α; Fig. 1's 0.005 is small, because online accumulating traces bias the
    estimate of an aliased state visited n times in a row by about −α n²/2 steps (n ≈ 9 on
    suspended)"""
    eta: float = 0.0
    """GQ(λ) η, the secondary weights' step size relative to α; Fig. 1's λ = 1 makes the
    gradient-correction term γ(1 − λ)(wᵀe)φ̄ vanish, so η is moot there"""
    lam: float = 1.0
    """GQ(λ) trace decay λ; Fig. 1's 1 is a Monte-Carlo average, no bootstrapping through
    aliased states"""


DEFAULT_DEMON = DemonSettings()
BEHAVIOUR_EPSILON = 0.01
"""every behaviour's uniform-exploration share (Fig. 1's task behaviour), so b(STOP|s) ≥ ε/2"""


@dataclass(frozen=True)
class WheelSettings:
    """The simulated wheel."""

    control_period_s: float = 0.1
    """control period T [s] (10 Hz, the seed's rate)"""
    encoder_noise: float = 0.0
    """relative standard deviation of the encoder reading"""


@dataclass(frozen=True)
class TaskSettings:
    """The task: the square wave of the desired mode m (ROTATE, then STOP)."""

    rotate_steps: int = 50
    """control steps of ROTATE in each period of the desired mode (5 s)"""
    stop_steps: int = 50
    """control steps of STOP in each period of the desired mode (5 s)"""

    @property
    def period_steps(self) -> int:
        return self.rotate_steps + self.stop_steps


@dataclass(frozen=True)
class Phase:
    """Run ``steps`` control steps on ``surface``."""

    surface: str
    steps: int

    def __post_init__(self) -> None:
        if self.surface not in SURFACES:
            raise ValueError(f"surface must be one of {sorted(SURFACES)}; got {self.surface!r}")
        check_positive_int("steps", self.steps)


DEFAULT_WHEEL = WheelSettings()
DEFAULT_TASK = TaskSettings()


def settings_record(settings: Any) -> dict[str, Any]:
    """The settings as results.json records them: every field but the output folder."""
    return {k: v for k, v in dataclasses.asdict(settings).items() if k != "out_dir"}


def _class_lists(settings: object, name: str) -> list[str]:
    """The field names listed in the class attribute ``name`` of every class of ``settings``."""
    return [f for cls in reversed(type(settings).__mro__) for f in vars(cls).get(name, ())]


@dataclass(frozen=True)
class RobotsSettings:
    """A batch of simulated robots, each its own seed stream, learning from θ = 0."""

    seed: int = 0
    """seed of the whole run (split into the robots' wheel, behaviour and action streams)"""
    n_seeds: int = 30
    """robots run at once, each its own seed stream (≥ 2: every interval is over the robots)"""

    POSITIVE_INTS: ClassVar[tuple[str, ...]] = ("n_seeds",)

    def __post_init__(self) -> None:
        for name in _class_lists(self, "POSITIVE_INTS"):
            check_positive_int(name, getattr(self, name))
        if self.n_seeds < 2:
            raise ValueError(f"n_seeds must be >= 2 for a 95% band; got {self.n_seeds}")

    def wheel(self) -> WheelSettings:
        return WheelSettings()

    def task(self) -> TaskSettings:
        return TaskSettings()


@dataclass(frozen=True)
class StepSizeSettings(RobotsSettings):
    """The demon's step size."""

    alpha: float = DEFAULT_DEMON.alpha
    """GQ(λ) step size α: small, because online accumulating traces bias the estimate of an
    aliased state visited n times in a row by about −α n²/2 steps (n ≈ 9 on suspended)"""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.alpha > 0:
            raise ValueError(f"every α must be > 0; got {self.alpha!r}")


@dataclass(frozen=True)
class OffPolicySettings(RobotsSettings):
    """The demon's GQ(λ) η and λ and the behaviour's exploration, Fig. 1's by default."""

    eta: float = DEFAULT_DEMON.eta
    """GQ(λ) η; with λ = 1 the gradient-correction term γ(1 − λ)(wᵀe)φ̄ vanishes, so η is moot"""
    lam: float = DEFAULT_DEMON.lam
    """GQ(λ) λ = 1: a Monte-Carlo average, no bootstrapping through aliased states"""
    epsilon: float = BEHAVIOUR_EPSILON
    """the behaviour's exploration ε (Fig. 1's): the planned action has probability 1 − ε/2"""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (0 <= self.epsilon <= 1):
            raise ValueError(f"epsilon must be in [0, 1]; got {self.epsilon!r}")
        if not (0 <= self.lam <= 1):
            raise ValueError(f"lam must be in [0, 1]; got {self.lam!r}")

    def demon(self, alpha: float | None = None) -> DemonSettings:
        """The demon's settings at step size ``alpha`` (default: Fig. 1's α)."""
        return DemonSettings(alpha=DEFAULT_DEMON.alpha if alpha is None else alpha,
                             eta=self.eta, lam=self.lam)  # fmt: skip


@dataclass(frozen=True)
class TaskPhasesSettings(OffPolicySettings):
    """Fig. 1's task behaviour (ε-greedy Q-learning of the square wave) on wood, then suspended."""

    behaviour_step_size: float = 0.5
    """the task Q-learner's step size"""
    wood_steps: int = 40_000
    """control steps on wood (10 Hz) from θ = 0 (convergence "from scratch"), before the robot
    is suspended"""
    suspended_steps: int = 20_000
    """control steps suspended (convergence "after the change")"""

    POSITIVE_INTS: ClassVar[tuple[str, ...]] = ("wood_steps", "suspended_steps")

    def phases(self) -> list[Phase]:
        return [Phase("wood", self.wood_steps), Phase("suspended", self.suspended_steps)]

    def behaviour(self) -> TaskQLearning:
        return TaskQLearning(step_size=self.behaviour_step_size, epsilon=self.epsilon)


@dataclass(frozen=True)
class Fig1RunSettings(TaskPhasesSettings, StepSizeSettings):
    """Fig. 1's protocol: wood then suspended, every other surface alone from θ = 0, and the
    convergence criterion over consecutive windows of the seed-mean prediction."""

    epsilon: float = BEHAVIOUR_EPSILON
    """the behaviour's exploration ε: STOP is greedy where the plotted state is visited; more
    exploration interrupts STOP runs and bootstraps them from the poorly known ROTATE-mode
    values"""
    other_surface_steps: int = 60_000
    """control steps for each other surface of the model, run alone from θ = 0"""
    window_steps: int = 2_000
    """the convergence criterion's window, and the span over which the converged prediction
    (and its empirical truth) is averaged (the phase's last window)"""
    tolerance: float = 0.005
    """the convergence criterion's relative change between consecutive windows"""
    encoder_noise: float = 0.0
    """relative encoder noise of the simulated wheel"""
    record_every: int = 100
    """steps between rows of predictions.csv"""

    POSITIVE_INTS: ClassVar[tuple[str, ...]] = ("other_surface_steps", "window_steps",
                                                "record_every")  # fmt: skip
    WINDOWED: ClassVar[tuple[str, ...]] = ("wood_steps", "suspended_steps", "other_surface_steps")
    """the phase lengths the convergence criterion is applied to (each ≥ 3 windows)"""

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in _class_lists(self, "WINDOWED"):
            if getattr(self, name) < 3 * self.window_steps:
                raise ValueError(
                    f"{name} must be >= 3 * window_steps = {3 * self.window_steps} for the "
                    f"convergence criterion; got {getattr(self, name)}"
                )
        if not (0 < self.tolerance < 1):
            raise ValueError(f"tolerance must be in (0, 1); got {self.tolerance!r}")

    def demon(self, alpha: float | None = None) -> DemonSettings:
        """The demon's settings at step size ``alpha`` (default: this run's α)."""
        return super().demon(self.alpha if alpha is None else alpha)

    def wheel(self) -> WheelSettings:
        return WheelSettings(encoder_noise=self.encoder_noise)


@dataclass(frozen=True)
class BandConvergenceSettings:
    """The per-robot band criterion of convergence
    (:func:`experiments.common.convergence.convergence_step`) and the error curves kept."""

    band: float = 0.05
    """relative error band of convergence: a robot has converged at the first step from which
    its error stays within it to the end of the phase"""
    min_hold_steps: int = 1_000
    """a convergence must hold for at least this many steps before the phase ends"""
    curve_every: int = 200
    """keep the error curves every this many steps"""

    def __post_init__(self) -> None:
        parent = getattr(super(), "__post_init__", None)  # the next group's checks, if any
        if parent is not None:
            parent()
        for name in ("min_hold_steps", "curve_every"):
            check_positive_int(name, getattr(self, name))
        if not 0 < self.band < 1:
            raise ValueError(f"band must be in (0, 1); got {self.band!r}")
