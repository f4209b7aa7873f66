"""The horde's questions about the wheel, their features and their target policies.

Every question is a :class:`horde.Question` q = ⟨r, z, γ, π⟩ (seed, Sec. II) on a
:class:`WheelObservation`, and all of them share one :class:`WheelTiles` feature function, so
they are the D rows of the one :class:`horde.Horde`. The families (``FAMILIES`` in order):

=====================  =================================================================
``time_to_stop``       the seed's question: r = 1, z = 0, γ = 1{reading ≠ 0}, π = STOP
                       (:func:`horde.questions.stopping_time_question`)
``time_to_full_speed`` r = 1, z = 0, γ = 1{reading_{t+1} > (1 + f) · reading_t}, π = ROTATE:
                       steps until the speed stops growing by more than f = 2% a step
``speed|π``            r = reading_{t+1} / 1000 (kilo-ticks per step), z = 0, constant γ
``current|π``          r = motor current_{t+1} [A], z = 0, constant γ
``level>=k|π``         r = 1{velocity level_{t+1} ≥ k}, z = 0, constant γ: the discounted
                       time the wheel spends at or above level k (the seed's own state bits)
=====================  =================================================================

for π ∈ {STOP, ROTATE, task, b} and every γ of the settings
(:func:`horde.questions.discounted_return_question`). π = b is the task behaviour itself
(on-policy, ρ = 1): :class:`BehaviourPolicy` reads b(·|s) from the observation, which carries
it. π = task (:class:`TaskPolicy`) follows the desired mode without exploring: what the robot
would see once it stopped exploring, the classic off-policy target of a learned behaviour.
(π = uniform, ½ STOP and ½ ROTATE, was tried and dropped: it drives the wheel through the
middle speeds that the task behaviour crosses only in passing, and its off-policy answers at
γ ≥ 0.8 diverged with η = 0.) The velocity-level family is "more, with a good reason": these
are nexting predictions of the seed's own 16-bit state, the signals a planner over that state
would need.

Features (:class:`WheelTiles`), per action block (crossed with the action, as the seed's
φ(s, a)), all binary: a bias; ``speed_tilings`` tilings of the velocity reading over
[0, ``max_ticks``], one set per last command (the reading is the mean speed over the last
step, so the wheel's actual speed depends on whether it was driven or coasting); and, for the
questions whose π follows the task (π = task, π = b), for each desired mode
``clock_tilings`` tilings of the mode's clock (steps since the desired mode last changed):
the square wave is the task's own signal, and without its clock no feature can tell how long
the wheel will keep spinning, which is what those questions are about. Under π = STOP or
ROTATE the wheel's future depends on its speed (and last command) alone, so their questions
get the speed tiles only: two :class:`horde.Horde` objects, one per feature function. The
library's tile coder (:class:`horde.tiles.TileCoder`, one dimension: tilings staggered by
1/tilings of a tile) does the coding.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from experiments.common.settings import check_positive_int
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

__all__ = [
    "FAMILIES",
    "POLICIES",
    "BehaviourPolicy",
    "QuestionSpec",
    "TaskPolicy",
    "WheelObservation",
    "WheelTiles",
    "build_questions",
]

POLICIES = ("STOP", "ROTATE", "task", "b")
"""the target policies, in the order of the families; b is the behaviour (on-policy), task
follows the desired mode exactly (b without its exploration)"""
SIGNALS = ("speed", "current", "level")
#: the speed cumulant's unit: ticks per step / SPEED_SCALE (kilo-ticks per step, about 1)
SPEED_SCALE = 1000.0


class WheelObservation(NamedTuple):
    """What the demons see at step t: the sensors at t, the task's mode, and b(·|s_t)."""

    reading: int
    """the velocity reading the state s_t is built from [encoder ticks in the last step]"""
    level: int
    """its velocity level, 0..7"""
    mode: int
    """the desired mode m_t: 0 = STOP, 1 = ROTATE"""
    clock: int
    """steps since the desired mode last changed (0 at a change)"""
    current: float
    """the motor current at t [A]"""
    last_action: int
    """a_{t−1}, the command the reading was taken under (STOP at t = 0)"""
    behaviour: NDArray[np.float64]
    """b(·|s_t), the behaviour's action probabilities at t (read by :class:`BehaviourPolicy`)"""


class WheelTiles(FeatureFunction):
    """Binary features of a :class:`WheelObservation`, crossed with the action (see module).

    Block of action a: [bias | speed tiles after STOP | speed tiles after ROTATE | STOP-mode
    clock tiles | ROTATE-mode clock tiles]; 1 + speed_tilings + clock_tilings of its features
    are active. The speed tiles are kept apart by the last command because the reading is the
    mean speed over the last step: after STOP the wheel ends the step slower than it read, after
    ROTATE faster, so the same reading is a different physical state. With ``clock=False`` the
    block is [bias | speed tiles]: what a question about a fixed π needs, since under a fixed π
    the wheel's future depends on its speed alone, not on the task's clock.
    """

    is_sparse = True

    def __init__(self, tiles: TileSettings, mode_steps: int, clock: bool = True) -> None:
        check_positive_int("mode_steps", mode_steps)
        self.tiles = tiles
        self.mode_steps = mode_steps
        self.clock = bool(clock)
        self._speed_coder = TileCoder(
            (0.0,), (tiles.max_ticks,), n_tiles=tiles.speed_bins, n_tilings=tiles.speed_tilings
        )
        self._clock_coder = TileCoder(
            (0.0,), (float(mode_steps),), n_tiles=tiles.clock_bins, n_tilings=tiles.clock_tilings
        )
        self._speed_tiles = self._speed_coder.n_features
        self._speed_size = 2 * self._speed_tiles  # one copy per last command
        self._clock_size = self._clock_coder.n_features if clock else 0
        self.block = 1 + self._speed_size + 2 * self._clock_size
        self.n_actions = 2
        self.n_features = self.n_actions * self.block
        self.n_active = 1 + tiles.speed_tilings + (tiles.clock_tilings if clock else 0)
        self._offsets = (np.arange(self.n_actions, dtype=np.int64) * self.block)[:, None]
        self._bias = np.zeros(1, np.int64)

    def state_indices(self, observation: WheelObservation) -> NDArray[np.int64]:
        """The active indices within one action block, shape (n_active,)."""
        speed = self._speed_coder.encode([float(observation.reading)])[0]
        speed += 1 + int(observation.last_action) * self._speed_tiles
        if not self.clock:
            return np.concatenate([self._bias, speed])
        clock = self._clock_coder.encode([float(observation.clock)])[0]
        clock += 1 + self._speed_size + int(observation.mode) * self._clock_size
        return np.concatenate([self._bias, speed, clock])

    def active_indices(self, observation: Any) -> NDArray[np.int64]:
        return self._offsets + self.state_indices(observation)


class TaskPolicy(Policy):
    """π = task: take the desired mode's action, always (π(a|s) = 1{a = m}); the behaviour's
    greedy policy once it has learned the task, without its exploration."""

    n_actions = 2
    name = "task"

    def __init__(self) -> None:
        self._rows = np.eye(2)
        self._rows.setflags(write=False)

    def probabilities(self, observation: Any) -> NDArray[np.float64]:
        return self._rows[int(observation.mode)]

    @property
    def key(self) -> Hashable:
        return ("task",)


class BehaviourPolicy(Policy):
    """π = b: the behaviour's own probabilities, carried by the observation (so ρ = 1)."""

    n_actions = 2
    name = "b"

    def probabilities(self, observation: Any) -> NDArray[np.float64]:
        return np.asarray(observation.behaviour, dtype=np.float64)

    @property
    def key(self) -> Hashable:
        return ("behaviour",)


@dataclass(frozen=True)
class QuestionSpec:
    """One question's place in the horde and how its ground truth is computed."""

    name: str
    family: str
    policy: str
    """one of :data:`POLICIES`"""
    kind: str
    """"discounted" (constant γ, cumulant ``signal``), "stop" (γ = 1{reading ≠ 0}) or
    "settle" (γ = 1{reading grows by more than the settle fraction})"""
    signal: str = ""
    """for "discounted": speed, current or level"""
    gamma: float = 1.0
    level: int = 0
    """for signal "level": the threshold k of 1{level ≥ k}"""

    @property
    def off_policy(self) -> bool:
        return self.policy != "b"


def _policies() -> dict[str, Policy]:
    return {
        "STOP": DeterministicPolicy(STOP, 2, name="STOP"),
        "ROTATE": DeterministicPolicy(ROTATE, 2, name="ROTATE"),
        "task": TaskPolicy(),
        "b": BehaviourPolicy(),
    }


def _signal(spec: QuestionSpec) -> Callable[[Any], float]:
    if spec.signal == "speed":
        return lambda o: o.reading / SPEED_SCALE
    if spec.signal == "current":
        return lambda o: o.current
    k = spec.level
    return lambda o: 1.0 if o.level >= k else 0.0


def family_names(settings: ManyQuestionsSettings) -> list[str]:
    """The families in the horde's order (``FAMILIES`` for the default settings)."""
    names = ["time_to_stop", "time_to_full_speed"]
    names += [f"{signal}|{policy}" for signal in SIGNALS for policy in POLICIES]
    return names


FAMILIES = tuple(family_names(ManyQuestionsSettings()))


def build_questions(settings: ManyQuestionsSettings) -> tuple[list[Question], list[QuestionSpec]]:
    """The horde's questions and their specs, in the same order (sorted by family)."""
    policies = _policies()
    settle = 1.0 + settings.settle_fraction

    def accelerating(observation: Any, action: int, next_observation: Any) -> float:
        return 1.0 if next_observation.reading > settle * observation.reading else 0.0

    specs = [
        QuestionSpec("time_to_stop", "time_to_stop", "STOP", "stop"),
        QuestionSpec("time_to_full_speed", "time_to_full_speed", "ROTATE", "settle"),
    ]
    questions = [
        stopping_time_question(lambda o: o.reading != 0, stop_action=STOP, name="time_to_stop"),
        Question(
            cumulant=constant(1.0),
            outcome=constant(0.0),
            continuation=accelerating,
            policy=policies["ROTATE"],
            name="time_to_full_speed",
        ),
    ]
    for signal in SIGNALS:
        levels = settings.level_thresholds if signal == "level" else (0,)
        for policy in POLICIES:
            for level in levels:
                for gamma in settings.gammas:
                    what = f"level>={level}" if signal == "level" else signal
                    spec = QuestionSpec(
                        f"{what}|{policy}|γ={gamma:g}",
                        f"{signal}|{policy}",
                        policy,
                        "discounted",
                        signal,
                        float(gamma),
                        level,
                    )
                    specs.append(spec)
                    questions.append(
                        discounted_return_question(
                            _signal(spec), gamma, policies[policy], name=spec.name
                        )
                    )
    if N_LEVELS != 8:  # the level family's thresholds 1..7 assume the seed's 8 levels
        raise RuntimeError(f"the wheel has {N_LEVELS} velocity levels; expected 8")
    return questions, specs
