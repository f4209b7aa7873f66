"""The one robot stream, batched over seeds: wheel + behaviour + time-to-stop demon, per step.

Every experiment drives this loop. For B independent robots at once, each control step t:

1. the task's desired mode m_t (the 5 s / 5 s square wave) and the wheel's velocity level give
   the seed's state s_t = 2 · level_t + m_t (:func:`horde.robot.encoding.seed_state`), which the
   behaviour sees; the demon sees its own features of (reading_t, level_t, m_t);
2. the behaviour gives b(·|s_t), and a_t is drawn from it;
3. the batched wheel runs one control period under a_t, giving the reading (ticks) at t + 1;
4. each robot's demon learns from (s_t, a_t, b(a_t|s_t), reading_{t+1}, s_{t+1}); its curiosity
   reward ‖θ_{t+1} − θ_t‖ (seed Eq. 1), plus any extra sources', goes back to the behaviour
   with the task reward 1{a_t = m_t};
5. the observers see the whole step (:class:`StreamStep`).

Randomness: one ``numpy.random.SeedSequence(seed)`` is split into independent children for the
wheel's sensor noise (0), the behaviour (1), the action draws (2) and each extra curiosity
source (3, 4, …), so the same (settings, seed) gives the same stream, bit for bit, whatever
hooks are added.

How a new experiment plugs in (all keyword arguments of :func:`run_stream`)
    ``features=``   a :class:`DemonFeatures`: ``n_states`` and ``encode(reading, level, mode,
                    previous_action)`` → the active state indices, (B,) one-hot or (B, k)
                    (e.g. the previous action a_{t−1} as one more bit, or tile codes of speed
                    × mode); a_{−1} = STOP, the robot at rest; default :data:`SEED_FEATURES`.
    ``learner=``    a :data:`horde.robot.stopping.LearnerFactory`, ``(n_demons, n_features, alpha,
                    eta, lam) → learner`` with GQLambda's ``update(phi, rho, r, z, gamma,
                    phi_bar)``; default GQLambda.
    ``observers=``  :class:`StreamObserver` objects: ``on_start(total_steps, batch_size,
                    n_states)``, ``on_step(step)`` with the step's physical state (wheel speed,
                    current, encoder residual before and after, surface, action, b, …), and
                    ``on_phase_end(index, phase, behaviour)``. :class:`StreamRecorder` keeps it
                    all; a truth observer can restore ``step.before`` in
                    :func:`horde.robot.truth.roll_out`.
    ``curiosity_sources=``  :class:`CuriositySource` objects whose (B,) output is added to r_c
                    (curiosity's distractor demons).
    ``divergence=`` a :class:`DivergenceGuard`: resets a demon whose |θ| exceeds a bound and
                    notes when.
    ``checkpoint=`` a :class:`~experiments.common.stream_checkpoint.StreamCheckpoint`: save
                    the whole loop every N steps and resume a run of the same settings bit
                    for bit (off by default; the layout is in that module's doc). Every hook
                    must then have ``get_state``/``set_state`` (the recorder, the guard and
                    the behaviours here do); one that has not is refused by name.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from experiments.common import stream_hooks
from experiments.common.settings import (
    DEFAULT_DEMON,
    DEFAULT_TASK,
    DEFAULT_WHEEL,
    DemonSettings,
    Phase,
    TaskSettings,
    WheelSettings,
)
from experiments.common.stream_checkpoint import (
    ActionDraws,
    StreamCheckpoint,
    StreamPosition,
    StreamSaver,
    stream_settings,
)
from experiments.common.stream_hooks import (
    SEED_FEATURES,
    CuriositySource,
    DemonFeatures,
    DivergenceGuard,
    StreamObserver,
    StreamStep,
)
from experiments.common.stream_hooks import SeedFeatures as SeedFeatures
from horde._state import FlatState, restore_array, saved_int
from horde._types import FloatArray, IntArray
from horde.robot.behaviours import Behaviour, sample_actions
from horde.robot.encoding import STOP, seed_state, stop_rho
from horde.robot.stopping import LearnerFactory, StoppingDemons
from horde.robot.wheel import WheelBatch, WheelState, desired_mode, rest_state

__all__ = [
    "StreamCheckpoint",
    "StreamRecord",
    "StreamRecorder",
    "record_stream",
    "run_stream",
]
__all__ += stream_hooks.__all__  # the hooks are imported from here


def run_stream(
    behaviour: Behaviour,
    phases: Sequence[Phase],
    batch_size: int,
    seed: int,
    demon: DemonSettings = DEFAULT_DEMON,
    wheel: WheelSettings = DEFAULT_WHEEL,
    task: TaskSettings = DEFAULT_TASK,
    *,
    features: DemonFeatures = SEED_FEATURES,
    learner: LearnerFactory | None = None,
    curiosity_sources: Sequence[CuriositySource] = (),
    divergence: DivergenceGuard | None = None,
    observers: Sequence[StreamObserver] = (),
    checkpoint: StreamCheckpoint | None = None,
) -> StoppingDemons:
    """Run B robots through ``phases`` (e.g. wood, then suspended); returns the demons."""
    if not phases:
        raise ValueError("phases must hold at least one Phase; got none")
    robots, actions, demons = _start(
        behaviour, phases[0].surface, batch_size, seed, demon, wheel, features, learner,
        curiosity_sources, divergence,
    )  # fmt: skip
    saver = None if checkpoint is None else StreamSaver(checkpoint, stream_settings(
        seed, batch_size, phases, demon=demon, wheel=wheel, task=task, behaviour=behaviour,
        features=features, learner=learner, curiosity_sources=curiosity_sources,
        divergence=divergence, observers=observers))  # fmt: skip
    total = sum(p.steps for p in phases)
    for observer in observers:
        observer.on_start(total, batch_size, features.n_states)
    modes = np.asarray(
        desired_mode(np.arange(total + 1), task.rotate_steps, task.stop_steps), np.int64
    )
    rows = np.arange(batch_size)
    at = _at_rest(batch_size, features, modes[0])
    if saver is not None:
        saver.start(_parts(curiosity_sources, observers, stream=at, action_draws=actions,
                           wheel=robots, behaviour=behaviour, demons=demons,
                           divergence=divergence))  # fmt: skip
    resumed_at, phase_end = at.t, 0
    for index, phase in enumerate(phases):
        phase_first, phase_end = phase_end, phase_end + phase.steps
        if phase_end <= resumed_at:
            continue  # done before the checkpoint
        robots.set_surface(phase.surface)
        uniforms = actions.phase(phase.steps, batch_size)
        for k in range(at.t - phase_first, phase.steps):
            t = at.t
            if saver is not None and t != resumed_at and saver.due(t):
                saver.save()
            before = robots.state
            probabilities = behaviour.probabilities(at.state, t)
            action = sample_actions(probabilities, uniforms[k])
            ticks, next_level, info = robots.step(action)
            step = StreamStep(
                t=t, surface=phase.surface, level=at.level,
                mode=np.broadcast_to(modes[t], at.level.shape), state=at.state,
                demon_state=at.demon_state, action=action, probabilities=probabilities,
                behaviour_probability=probabilities[rows, action], before=before,
                reading=ticks, next_level=next_level,
                next_mode=np.broadcast_to(modes[t + 1], at.level.shape),
                next_state=seed_state(next_level, modes[t + 1]),
                next_demon_state=features.encode(ticks, next_level, modes[t + 1], action),
                wheel_speed=info["wheel_speed"], current=info["current"],
                encoder_residual=robots.encoder_residual,
                task_reward=(action == modes[t]).astype(np.float64),
                delta=np.zeros(0), curiosity=np.zeros(0), demons=demons,
            )  # fmt: skip
            _learn(step, curiosity_sources, divergence)
            behaviour.observe(at.state, action, step.task_reward, step.curiosity,
                              step.next_state, t)  # fmt: skip
            for observer in observers:
                observer.on_step(step)
            at.advance(next_level.copy(), step.next_state, step.next_demon_state)
        for observer in observers:
            observer.on_phase_end(index, phase, behaviour)
    if saver is not None:
        saver.finish()
    return demons


def _parts(
    curiosity_sources: Sequence[CuriositySource],
    observers: Sequence[StreamObserver],
    **parts: Any,
) -> dict[str, Any]:
    """Every stateful part of a run a checkpoint holds, by name (the absent ones left out)."""
    parts |= {f"source{i}": source for i, source in enumerate(curiosity_sources)}
    parts |= {f"observer{i}": observer for i, observer in enumerate(observers)}
    return {name: part for name, part in parts.items() if part is not None}


def _at_rest(batch_size: int, features: DemonFeatures, mode: IntArray) -> StreamPosition:
    """Step 0: every robot at rest (level 0, no reading, a_{−1} = STOP)."""
    level = np.zeros(batch_size, np.int64)
    at_rest = np.full(batch_size, STOP, np.int64)
    demon_state = features.encode(np.zeros(batch_size, np.int64), level, mode, at_rest)
    return StreamPosition(0, level, seed_state(level, mode), demon_state)


def _start(
    behaviour: Behaviour,
    surface: str,
    batch_size: int,
    seed: int,
    demon: DemonSettings,
    wheel: WheelSettings,
    features: DemonFeatures,
    learner: LearnerFactory | None,
    curiosity_sources: Sequence[CuriositySource],
    divergence: DivergenceGuard | None,
) -> tuple[WheelBatch, ActionDraws, StoppingDemons]:
    """The wheels, the action stream and the demons, each hook started with its own stream."""
    children = np.random.SeedSequence(seed).spawn(3 + len(curiosity_sources))
    robots = WheelBatch(
        surface,
        batch_size,
        rng=np.random.default_rng(children[0]),
        control_period_s=wheel.control_period_s,
        encoder_noise=wheel.encoder_noise,
    )
    behaviour.reset(batch_size, np.random.default_rng(children[1]))
    actions = ActionDraws(np.random.default_rng(children[2]))
    demons = StoppingDemons(
        batch_size, demon.alpha, demon.eta, demon.lam, n_states=features.n_states, learner=learner
    )
    for source, child in zip(curiosity_sources, children[3:], strict=True):
        source.start(batch_size, demons.n_features, np.random.default_rng(child))
    if divergence is not None:
        divergence.start(batch_size)
    return robots, actions, demons


def _learn(
    step: StreamStep,
    curiosity_sources: Sequence[CuriositySource],
    divergence: DivergenceGuard | None,
) -> None:
    """The demon's update, r_c (with every extra source) and the divergence check of a step."""
    demons = step.demons
    step.delta = demons.update(
        step.demon_state,
        step.action,
        step.behaviour_probability,
        step.reading,
        step.next_demon_state,
    )
    curiosity = demons.curiosity()
    for source in curiosity_sources:
        curiosity = curiosity + source.step(step)
    step.curiosity = curiosity
    if divergence is not None:
        divergence.check(step.t, demons.learner)


@dataclass
class StreamRecord:
    """Everything one batched stream logged; arrays are (T, B) unless noted."""

    surface: list[str]
    """the surface during each step, length T"""
    level: IntArray
    mode: IntArray
    action: IntArray
    behaviour_probability: FloatArray
    rho: FloatArray
    """ρ_t for π = STOP (:func:`horde.robot.encoding.stop_rho`)"""
    delta: FloatArray
    curiosity: FloatArray
    task_reward: FloatArray
    ticks: IntArray
    """the velocity reading at t + 1"""
    wheel_speed: FloatArray
    """the true wheel speed at t + 1 [rad/s]"""
    current: FloatArray
    """the true motor current at t + 1 [A]"""
    encoder_residual: FloatArray
    """the encoder's fractional count at t + 1; with wheel_speed and current, the wheel's whole
    physical state, from which the simulator can measure the true stopping time of any visit"""
    stop_values: FloatArray
    """Q(s, STOP) after the update of step t, (T, B, n_states)"""
    arm_probabilities: list[FloatArray] = field(default_factory=list)
    """for a behaviour with arms (GradientBandit): softmax(H) at each phase's end, (B, n_arms)"""

    @property
    def state(self) -> IntArray:
        """The seed state s_t the behaviour saw, (T, B)."""
        return seed_state(self.level, self.mode)

    def before(self, t: int | slice | None = None) -> WheelState:
        """The wheel's physical state before a_t (rest at t = 0), fields (B,) for an int t, or
        (T', B) for a slice (all steps for None)."""
        fields = (self.wheel_speed, self.current, self.encoder_residual)
        if isinstance(t, int):
            if t == 0:
                return rest_state(self.level.shape[1])
            return WheelState(*(f[t - 1].copy() for f in fields))
        shifted = [np.vstack([np.zeros((1, f.shape[1])), f[:-1]]) for f in fields]
        whole = WheelState(*shifted)
        return whole if t is None else WheelState(*(f[t] for f in whole))


class StreamRecorder(StreamObserver):
    """Keeps every step of the stream in a :class:`StreamRecord` (``record``)."""

    def __init__(self) -> None:
        self.record: StreamRecord | None = None
        self._t = 0

    def on_start(self, total_steps: int, batch_size: int, n_states: int) -> None:
        shape = (total_steps, batch_size)
        arrays: dict[str, Any] = {
            name: np.zeros(shape, np.int64 if name in _INT_ARRAYS else np.float64)
            for name in _RECORDED_ARRAYS
        }
        arrays["stop_values"] = np.zeros((total_steps, batch_size, n_states))
        self.record = StreamRecord(surface=[], **arrays)

    def on_step(self, step: StreamStep) -> None:
        rec = self.record
        assert rec is not None, "on_start was not called"
        t = step.t
        rec.surface.append(step.surface)
        for name, source in _FROM_STEP.items():
            getattr(rec, name)[t] = getattr(step, source)
        rec.rho[t] = stop_rho(step.action, step.behaviour_probability)
        rec.stop_values[t] = step.demons.stop_values()

    def on_phase_end(self, index: int, phase: Phase, behaviour: Behaviour) -> None:
        arms = getattr(behaviour, "arm_probabilities", None)
        if self.record is not None and callable(arms):
            self.record.arm_probabilities.append(np.array(arms()))

    def get_state(self) -> FlatState:
        """The steps recorded so far: every array's first rows, the surfaces, the arms."""
        rec = self.record
        assert rec is not None, "on_start was not called"
        n = len(rec.surface)
        state: FlatState = {"steps": n, "surface": list(rec.surface)}
        state |= {name: getattr(rec, name)[:n] for name in _RECORDED_ARRAYS}
        state["n_arm_probabilities"] = len(rec.arm_probabilities)
        state |= {f"arm_probabilities/{i}": p for i, p in enumerate(rec.arm_probabilities)}
        return state

    def set_state(self, state: FlatState) -> None:
        rec = self.record
        assert rec is not None, "on_start was not called"
        n = saved_int(state, "steps")
        surface = state.get("surface")
        if not (isinstance(surface, list) and len(surface) == n <= rec.level.shape[0]
                and all(isinstance(s, str) for s in surface)):  # fmt: skip
            raise ValueError(f"surface must be {n} surface names; got {surface!r:.80}")
        rec.surface[:] = surface
        for name in _RECORDED_ARRAYS:
            restore_array(state, name, getattr(rec, name)[:n])
        rec.arm_probabilities[:] = []
        for i in range(saved_int(state, "n_arm_probabilities")):
            arms = state.get(f"arm_probabilities/{i}")
            if not isinstance(arms, np.ndarray) or arms.ndim != 2:
                raise ValueError(f"arm_probabilities/{i} must be a 2-d array; got {arms!r:.80}")
            rec.arm_probabilities.append(arms.copy())


#: The StreamRecord fields that are (T, B, ...) arrays, filled one row per step.
_RECORDED_ARRAYS = tuple(
    f.name for f in fields(StreamRecord) if f.name not in ("surface", "arm_probabilities")
)
_INT_ARRAYS = ("level", "mode", "action", "ticks")
#: The record's arrays copied from the step as they are: record field → StreamStep field.
_FROM_STEP = {name: name for name in _RECORDED_ARRAYS if name not in ("rho", "stop_values")}
_FROM_STEP["ticks"] = "reading"


def record_stream(
    *args: Any, observers: Sequence[StreamObserver] = (), **kwargs: Any
) -> StreamRecord:
    """:func:`run_stream` (the same arguments and hooks) with a :class:`StreamRecorder` added
    after ``observers``; returns what it kept."""
    recorder = StreamRecorder()
    run_stream(*args, observers=[*observers, recorder], **kwargs)
    assert recorder.record is not None
    return recorder.record
