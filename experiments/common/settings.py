"""The pieces every experiment's settings are composed of, in one neutral place.

Each experiment has one flat frozen dataclass of its own (CleanRL style): its fields, each with
a docstring, and a ``__post_init__`` that checks them one by one. The pieces below are what
those fields are turned into for the stream (:func:`experiments.common.stream.run_stream`):

* :class:`DemonSettings`: the demon's GQ(λ) α, η and λ (the defaults are Fig. 1's);
* :class:`WheelSettings`: the simulated wheel's control period and encoder noise;
* :class:`TaskSettings`: the 5 s / 5 s square wave of the desired mode;
* :class:`Phase`: ``steps`` control steps on one surface.

The checks (:func:`check_positive_int`, :func:`check_in`) raise a ``ValueError`` that names the
field, what it got and what is allowed.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from horde.robot.wheel import SURFACES

__all__ = [
    "BEHAVIOUR_EPSILON",
    "DEFAULT_DEMON",
    "DEFAULT_TASK",
    "DEFAULT_WHEEL",
    "DemonSettings",
    "Phase",
    "TaskSettings",
    "WheelSettings",
    "check_in",
    "check_positive_int",
    "settings_record",
]

BEHAVIOUR_EPSILON = 0.01
"""every behaviour's uniform-exploration share (Fig. 1's task behaviour), so b(STOP|s) ≥ ε/2"""


def check_positive_int(name: str, value: object) -> None:
    """Raise ``ValueError`` unless ``value`` is an int ≥ 1 (a bool is not an int here)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive int; got {value!r}")


def check_in(name: str, value: float, interval: str) -> None:
    """Raise ``ValueError`` unless ``value`` lies in ``interval``, one of ``"[0, 1]"``,
    ``"(0, 1)"``, ``"(0, 1]"`` or ``"> 0"``."""
    ok = {
        "[0, 1]": lambda v: 0 <= v <= 1,
        "(0, 1)": lambda v: 0 < v < 1,
        "(0, 1]": lambda v: 0 < v <= 1,
        "> 0": lambda v: v > 0,
    }[interval](value)
    if not ok:
        where = interval if interval.startswith(">") else f"in {interval}"
        raise ValueError(f"{name} must be {where}; got {value!r}")


@dataclass(frozen=True)
class DemonSettings:
    """A demon's GQ(λ) settings; the defaults are Fig. 1's time-to-stop demon's."""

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

    def __post_init__(self) -> None:
        check_in("alpha", self.alpha, "> 0")
        check_in("lam", self.lam, "[0, 1]")
        if not self.eta >= 0:
            raise ValueError(f"eta must be >= 0; got {self.eta!r}")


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


DEFAULT_DEMON = DemonSettings()
DEFAULT_WHEEL = WheelSettings()
DEFAULT_TASK = TaskSettings()


def settings_record(settings: Any) -> dict[str, Any]:
    """The settings as results.json records them: every field but the output folder."""
    return {k: v for k, v in dataclasses.asdict(settings).items() if k != "out_dir"}
