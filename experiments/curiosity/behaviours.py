"""The behaviours the curiosity study compares, by name, and the conditions it runs them in."""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal, get_args

from horde.robot.behaviours import (
    Alternation,
    Behaviour,
    CuriosityQLearning,
    GradientBandit,
    TaskQLearning,
    UniformRandom,
)

__all__ = [
    "BEHAVIOURS",
    "CONDITIONS",
    "DISTRACTOR_BEHAVIOURS",
    "NOISE_BEHAVIOURS",
    "BehaviourName",
    "Condition",
    "make_behaviour",
]

ALTERNATION_HALF_PERIODS = (1, 2, 5, 10, 25, 50)
BLEND_WEIGHTS = (0.25, 0.5)
Constructor = Callable[[float, float], Behaviour]


def _bandit(epsilon: float, curiosity_scale: float) -> Behaviour:
    # The arms are the behaviour choices a designer would offer: the task behaviour, random,
    # and alternation from every step up to the square wave's own period.
    arms: list[Behaviour] = [TaskQLearning(epsilon=epsilon), UniformRandom()]
    arms += [Alternation(h, epsilon=epsilon) for h in (1, 5, 25)]
    return GradientBandit(arms, block_steps=100, step_size=0.5, reward_scale=curiosity_scale)


def _random(epsilon: float, curiosity_scale: float) -> Behaviour:
    return UniformRandom()  # ε is moot: it is all exploration


def _task(epsilon: float, curiosity_scale: float) -> Behaviour:
    return TaskQLearning(epsilon=epsilon)


def _alternation(half_period: int) -> Constructor:
    def make(epsilon: float, curiosity_scale: float) -> Behaviour:
        return Alternation(half_period, epsilon=epsilon)

    return make


def _curiosity(weight: float) -> Constructor:
    def make(epsilon: float, curiosity_scale: float) -> Behaviour:
        return CuriosityQLearning(weight=weight, curiosity_scale=curiosity_scale, epsilon=epsilon)

    return make


BehaviourName = Literal[
    "square_wave_task", "alternate_1", "alternate_2", "alternate_5", "alternate_10",
    "alternate_25", "alternate_50", "random", "curiosity_q", "curiosity_bandit", "blend_25",
    "blend_50",
]  # fmt: skip
"""the name of a behaviour in :data:`BEHAVIOURS`"""
Condition = Literal["clean", "encoder_noise", "distractors"]
"""where curiosity may be fooled (see :data:`CONDITIONS`)"""

#: name → constructor(ε, curiosity scale); a run builds its behaviour from the name, so
#: settings stay plain data.
BEHAVIOURS: dict[str, Constructor] = {
    "square_wave_task": _task,
    **{f"alternate_{h}": _alternation(h) for h in ALTERNATION_HALF_PERIODS},
    "random": _random,
    "curiosity_q": _curiosity(1.0),
    "curiosity_bandit": _bandit,
    # blend_<100·w>: no dot in the name, so report paths like curiosity.blend_25 resolve
    **{f"blend_{round(100 * w)}": _curiosity(w) for w in BLEND_WEIGHTS},
}

#: Where curiosity may be fooled: "clean" (the study), "encoder_noise" (relative noise on the
#: velocity reading keeps θ moving) and "distractors" (extra demons predicting pure noise add
#: their never-vanishing ‖Δθ‖ to r_c).
CONDITIONS: tuple[Condition, ...] = get_args(Condition)
if tuple(BEHAVIOURS) != get_args(BehaviourName):
    raise RuntimeError("BehaviourName must list the names of BEHAVIOURS, in order")


def make_behaviour(name: str, epsilon: float = 0.01, curiosity_scale: float = 1.0) -> Behaviour:
    """A fresh behaviour by its name in :data:`BEHAVIOURS`, with exploration share ε; a
    curiosity learner divides r_c by ``curiosity_scale``."""
    if not isinstance(name, str):
        raise TypeError(f"behaviour must be a str; got {type(name).__name__} {name!r}")
    if name not in BEHAVIOURS:
        raise ValueError(f"behaviour must be one of {sorted(BEHAVIOURS)}; got {name!r}")
    return BEHAVIOURS[name](epsilon, curiosity_scale)


#: behaviours run under encoder noise (the task baseline and the two curiosity learners)
NOISE_BEHAVIOURS: tuple[BehaviourName, ...] = (
    "square_wave_task",
    "curiosity_q",
    "curiosity_bandit",
)
#: behaviours run with distractor demons: only those that read r_c (a fixed or task behaviour
#: ignores r_c, so its stream is the clean one; tested)
DISTRACTOR_BEHAVIOURS: tuple[BehaviourName, ...] = ("curiosity_q", "curiosity_bandit")
