"""The horde's questions about the wheel, their shared features and their target policies.

Every question is a :class:`horde.Question` q = ⟨r, z, γ, π⟩ (seed, Sec. II) on a
:class:`WheelObservation`. The families (:data:`FAMILIES`, in order):

=====================  =================================================================
``time_to_stop``       the seed's question: r = 1, z = 0, γ = 1{reading ≠ 0}, π = STOP
``time_to_full_speed`` r = 1, z = 0, γ = 1{reading_{t+1} > (1 + f) · reading_t}, π = ROTATE
``speed|π``            r = reading_{t+1} / 1000 (kilo-ticks per step), constant γ
``current|π``          r = motor current_{t+1} [A], constant γ
``level>=k|π``         r = 1{velocity level_{t+1} ≥ k}, constant γ (the seed's state bits)
=====================  =================================================================

for π ∈ {STOP, ROTATE, task, b} and every γ of the settings. π = b is the task behaviour itself
(on-policy, ρ = 1; :class:`BehaviourPolicy` reads b(·|s) from the observation); π = task
(:class:`TaskPolicy`) follows the desired mode without exploring. (π = uniform was dropped: its
off-policy answers at γ ≥ 0.8 diverged with η = 0.)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from experiments.common.stream import check_positive_int
from experiments.many_questions.settings import ManyQuestionsSettings, TileSettings
from horde import (
    ROTATE,
    STOP,
    DeterministicPolicy,
    FeatureFunction,
    Policy,
    Question,
    constant,
    discounted_return_question,
    stopping_time_question,
)
from horde.robot.wheel import N_LEVELS
from horde.tiles import TileCoder

POLICIES = ("STOP", "ROTATE", "task", "b")
SIGNALS = ("speed", "current", "level")
#: the speed cumulant's unit: ticks per step / SPEED_SCALE (kilo-ticks per step, about 1)
SPEED_SCALE = 1000.0
FAMILIES = ("time_to_stop", "time_to_full_speed", *(f"{s}|{p}" for s in SIGNALS for p in POLICIES))


class WheelObservation(NamedTuple):
    """What the demons see at step t."""

    reading: int  # the velocity reading [encoder ticks in the last step]
    level: int  # its velocity level, 0..7
    mode: int  # the desired mode m_t: 0 = STOP, 1 = ROTATE
    clock: int  # steps since the desired mode last changed (0 at a change)
    current: float  # the motor current at t [A]
    last_action: int  # a_{t−1}, the command the reading was taken under (STOP at t = 0)
    behaviour: NDArray[np.float64]  # b(·|s_t)


class WheelTiles(FeatureFunction):
    """Binary features of a :class:`WheelObservation`, crossed with the action.

    Block of action a: [bias | speed tiles after STOP | speed tiles after ROTATE | STOP-mode
    clock tiles | ROTATE-mode clock tiles] (:class:`horde.tiles.TileCoder`, one dimension
    each). The speed tiles are kept apart by the last command, since the reading is the mean
    speed over the last step. With ``clock=False`` the block is [bias | speed tiles]: under a
    fixed π the wheel's future depends on its speed alone, not on the task's clock.
    """

    is_sparse = True
    n_actions = 2

    def __init__(self, tiles: TileSettings, mode_steps: int, clock: bool = True) -> None:
        check_positive_int("mode_steps", mode_steps)
        self.clock = bool(clock)
        self._speed_coder = TileCoder(
            (0.0,), (tiles.max_ticks,), n_tiles=tiles.speed_bins, n_tilings=tiles.speed_tilings
        )
        self._clock_coder = TileCoder(
            (0.0,), (float(mode_steps),), n_tiles=tiles.clock_bins, n_tilings=tiles.clock_tilings
        )
        self._speed_tiles = self._speed_coder.n_features
        self._clock_size = self._clock_coder.n_features if clock else 0
        self.block = 1 + 2 * self._speed_tiles + 2 * self._clock_size
        self.n_features = self.n_actions * self.block
        self.n_active = 1 + tiles.speed_tilings + (tiles.clock_tilings if clock else 0)
        self._offsets = (np.arange(self.n_actions, dtype=np.int64) * self.block)[:, None]

    def state_indices(self, observation: WheelObservation) -> NDArray[np.int64]:
        """The active indices within one action block, shape (n_active,)."""
        speed = self._speed_coder.encode([float(observation.reading)])[0]
        speed += 1 + int(observation.last_action) * self._speed_tiles
        parts = [np.zeros(1, np.int64), speed]
        if self.clock:
            clock = self._clock_coder.encode([float(observation.clock)])[0]
            clock += 1 + 2 * self._speed_tiles + int(observation.mode) * self._clock_size
            parts.append(clock)
        return np.concatenate(parts)

    def active_indices(self, observation: Any) -> NDArray[np.int64]:
        return self._offsets + self.state_indices(observation)


def wheel_features(settings: ManyQuestionsSettings, clock: bool) -> WheelTiles:
    """The horde's tile features with the task's clock (``clock``) or without."""
    task = settings.task
    return WheelTiles(settings.tiles, max(task.rotate_steps, task.stop_steps), clock=clock)


def uses_clock(policy: str) -> bool:
    """Whether a question about π = ``policy`` gets the task's clock in its features: π follows
    the task (task, b); under STOP or ROTATE the wheel's future depends on its speed alone."""
    return policy in ("task", "b")


class TaskPolicy(Policy):
    """π = task: the desired mode's action, always (π(a|s) = 1{a = m})."""

    n_actions = 2
    name = "task"

    def probabilities(self, observation: Any) -> NDArray[np.float64]:
        return np.eye(2)[int(observation.mode)]


class BehaviourPolicy(Policy):
    """π = b: the behaviour's own probabilities, carried by the observation (so ρ = 1)."""

    n_actions = 2
    name = "b"

    def probabilities(self, observation: Any) -> NDArray[np.float64]:
        return np.asarray(observation.behaviour, dtype=np.float64)


@dataclass(frozen=True)
class QuestionSpec:
    """One question's place in the horde and how its ground truth is computed."""

    name: str
    family: str
    policy: str  # one of POLICIES
    kind: str  # "discounted" (constant γ, cumulant ``signal``), "stop" or "settle"
    signal: str = ""  # for "discounted": speed, current or level
    gamma: float = 1.0
    level: int = 0  # for signal "level": the threshold k of 1{level ≥ k}

    @property
    def off_policy(self) -> bool:
        return self.policy != "b"


def _signal(spec: QuestionSpec) -> Callable[[Any], float]:
    if spec.signal == "speed":
        return lambda o: o.reading / SPEED_SCALE
    if spec.signal == "current":
        return lambda o: o.current
    k = spec.level
    return lambda o: 1.0 if o.level >= k else 0.0


def build_questions(settings: ManyQuestionsSettings) -> tuple[list[Question], list[QuestionSpec]]:
    """The horde's questions and their specs, in the same order (sorted by family)."""
    if N_LEVELS != 8:  # the level family's thresholds 1..7 assume the seed's 8 levels
        raise RuntimeError(f"the wheel has {N_LEVELS} velocity levels; expected 8")
    policies: dict[str, Policy] = {
        "STOP": DeterministicPolicy(STOP, 2, name="STOP"),
        "ROTATE": DeterministicPolicy(ROTATE, 2, name="ROTATE"),
        "task": TaskPolicy(),
        "b": BehaviourPolicy(),
    }
    settle = 1.0 + settings.settle_fraction

    def accelerating(observation: Any, action: int, next_observation: Any) -> float:
        return 1.0 if next_observation.reading > settle * observation.reading else 0.0

    specs = [
        QuestionSpec("time_to_stop", "time_to_stop", "STOP", "stop"),
        QuestionSpec("time_to_full_speed", "time_to_full_speed", "ROTATE", "settle"),
    ]
    questions = [
        stopping_time_question(lambda o: o.reading != 0, stop_action=STOP, name="time_to_stop"),
        Question(constant(1.0), constant(0.0), accelerating, policies["ROTATE"],
                 "time_to_full_speed"),
    ]  # fmt: skip
    for signal in SIGNALS:
        levels = settings.level_thresholds if signal == "level" else (0,)
        for policy in POLICIES:
            for level in levels:
                what = f"level>={level}" if signal == "level" else signal
                for gamma in settings.gammas:
                    name = f"{what}|{policy}|γ={gamma:g}"
                    spec = QuestionSpec(
                        name,
                        f"{signal}|{policy}",
                        policy,
                        "discounted",
                        signal,
                        float(gamma),
                        level,
                    )
                    specs.append(spec)
                    q = discounted_return_question(
                        _signal(spec), gamma, policies[policy], name=name
                    )
                    questions.append(q)
    return questions, specs
