"""The one robot stream, batched over seeds: wheel + behaviour + time-to-stop demon, per step.

For B robots at once, step t: a_t ~ b(·|s_t), the seed state s_t = 2 · level_t + m_t (m_t the
task's square wave); the wheel runs one control period, giving the reading at t + 1; each demon
learns on its own features of (reading, level, mode, a_{t−1}); its curiosity reward
‖θ_{t+1} − θ_t‖ (seed Eq. 1), plus every extra source's, goes back to the behaviour with the task
reward 1{a_t = m_t}; then the observers see the step. Randomness: ``SeedSequence(seed)`` is split
into children for the wheel's noise (0), the behaviour (1), the action draws (2) and each extra
curiosity source (3, 4, …), so (settings, seed) gives the same stream whatever hooks are added.
Checkpoints: :mod:`experiments.common.stream_checkpoint`.
"""

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from experiments.common.stream_checkpoint import StreamCheckpoint, stream_settings
from horde._state import FlatState, restore_array, rng_state, saved_int, set_rng_state
from horde._types import FloatArray, IntArray
from horde.checkpoint import remove_checkpoint
from horde.robot.behaviours import Behaviour, sample_actions
from horde.robot.encoding import N_MODES, N_SEED_STATES, STOP, seed_state, stop_rho
from horde.robot.stopping import Learner, LearnerFactory, StoppingDemons
from horde.robot.wheel import SURFACES, WheelBatch, WheelState, desired_mode, rest_state

BEHAVIOUR_EPSILON = 0.01
"""every behaviour's uniform-exploration share (Fig. 1's task behaviour), so b(STOP|s) ≥ ε/2"""


def check_positive_int(name: str, value: object) -> None:
    """Raise ``ValueError`` unless ``value`` is an int ≥ 1 (a bool is not an int here)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive int; got {value!r}")


def check_in(name: str, value: float, interval: str) -> None:
    """Raise ``ValueError`` unless ``value`` lies in ``interval``: "[0, 1]", "(0, 1)", "(0, 1]"
    or "> 0"."""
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
    """A demon's GQ(λ) α, η and λ; the defaults are Fig. 1's. α is small because online
    accumulating traces bias an aliased state visited n times in a row by about −α n²/2 steps
    (n ≈ 9 on suspended); λ = 1 is a Monte-Carlo average (no bootstrapping through aliased
    states) and makes η moot (γ(1 − λ)(wᵀe)φ̄ = 0)."""

    alpha: float = 0.005
    eta: float = 0.0
    lam: float = 1.0

    def __post_init__(self) -> None:
        check_in("alpha", self.alpha, "> 0")
        check_in("lam", self.lam, "[0, 1]")
        if not self.eta >= 0:
            raise ValueError(f"eta must be >= 0; got {self.eta!r}")


@dataclass(frozen=True)
class WheelSettings:
    """The simulated wheel: control period T [s] (10 Hz, the seed's rate) and the relative
    standard deviation of the encoder reading."""

    control_period_s: float = 0.1
    encoder_noise: float = 0.0


@dataclass(frozen=True)
class TaskSettings:
    """The square wave of the desired mode m: ROTATE, then STOP, 5 s each."""

    rotate_steps: int = 50
    stop_steps: int = 50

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


DEFAULT_DEMON, DEFAULT_WHEEL, DEFAULT_TASK = DemonSettings(), WheelSettings(), TaskSettings()


#: Fields that say where and how a run ran, never what it computes: results.json leaves them out.
NOT_RECORDED = ("out_dir", "jobs")


def settings_record(settings: Any) -> dict[str, Any]:
    """The settings as results.json records them: every field but :data:`NOT_RECORDED`."""
    return {k: v for k, v in dataclasses.asdict(settings).items() if k not in NOT_RECORDED}


class DemonFeatures(Protocol):
    """The demon's ``n_states`` states (× 2 actions) and ``encode``: the active state indices,
    (B,) or (B, k), from the reading at t (0 at t = 0), the level, the desired mode (a scalar)
    and a_{t−1} (STOP at t = 0), as a new array (the inputs are the wheel's buffers)."""

    @property
    def n_states(self) -> int: ...

    def encode(
        self, reading: IntArray, level: IntArray, mode: IntArray, previous_action: IntArray
    ) -> IntArray: ...


@dataclass(frozen=True)
class SeedFeatures:
    """The seed's 16 states, one active: s = 2 · level + mode."""

    n_states: int = N_SEED_STATES

    def encode(
        self, reading: IntArray, level: IntArray, mode: IntArray, previous_action: IntArray
    ) -> IntArray:
        # levels and modes are in range by construction (the demons check every index)
        return np.asarray(N_MODES * level + mode, dtype=np.int64)


SEED_FEATURES = SeedFeatures()


@dataclass
class StreamStep:
    """Step t of the batch: arrays (B,), owned by the loop (copy to keep). ``state`` is the seed
    state s_t, ``demon_state`` the demon's active states, ``probabilities`` b(·|s_t) (B, n_actions),
    ``before`` the wheel's physical state before a_t; ``reading`` (ticks), ``wheel_speed``
    [rad/s], ``current`` [A] and ``encoder_residual`` are at t + 1; ``curiosity`` is r_c as the
    behaviour received it (the demon's ‖Δθ‖ plus every extra source's)."""

    t: int
    surface: str
    level: IntArray
    mode: IntArray
    state: IntArray
    demon_state: IntArray
    action: IntArray
    probabilities: FloatArray
    behaviour_probability: FloatArray
    before: WheelState
    reading: IntArray
    next_level: IntArray
    next_mode: IntArray
    next_state: IntArray
    next_demon_state: IntArray
    wheel_speed: FloatArray
    current: FloatArray
    encoder_residual: FloatArray
    task_reward: FloatArray
    delta: FloatArray
    curiosity: FloatArray
    demons: StoppingDemons


class StreamObserver:
    """Sees the stream; override what you need (every method is a no-op here)."""

    def on_start(self, total_steps: int, batch_size: int, n_states: int) -> None:
        """Before step 0."""

    def on_step(self, step: StreamStep) -> None:
        """After step t's learning (and any divergence reset)."""

    def on_phase_end(self, index: int, phase: Phase, behaviour: Behaviour) -> None:
        """After the last step of phase ``index``."""


class CuriositySource(Protocol):
    """An extra contributor to r_c: ``start`` before step 0 with its own random stream, then
    ``step`` learns from each step (``step.curiosity`` not yet set) and returns each robot's
    share."""

    def start(self, batch_size: int, n_features: int, rng: np.random.Generator) -> None: ...

    def step(self, step: StreamStep) -> FloatArray: ...


class CuriosityReward(Protocol):
    """What replaces the demon's own r_c = ‖Δθ‖ (the seed's Eq. 1): ``start`` before step 0
    with the batch, the demon's feature count and its own random stream, then ``step`` reads
    each step after the demon's update (``step.delta`` set, ``step.curiosity`` not yet) and
    returns each robot's r_c, (B,); the :class:`CuriositySource` shares are added to it."""

    def start(self, batch_size: int, n_features: int, rng: np.random.Generator) -> None: ...

    def step(self, step: StreamStep) -> FloatArray: ...


class DivergenceGuard:
    """A demon whose |θ| exceeds ``bound`` has diverged: its learner rows are reset to 0 (so the
    batch's arithmetic stays finite) and ``diverged_at[b]`` keeps the first such step (−1)."""

    def __init__(self, bound: float) -> None:
        if not bound > 0:
            raise ValueError(f"bound must be > 0; got {bound!r}")
        self.bound = bound
        self.diverged_at: IntArray = np.zeros(0, np.int64)

    def start(self, batch_size: int) -> None:
        self.diverged_at = np.full(batch_size, -1, np.int64)

    def get_state(self) -> FlatState:
        return {"diverged_at": self.diverged_at}

    def set_state(self, state: FlatState) -> None:
        restore_array(state, "diverged_at", self.diverged_at)

    def check(self, t: int, learner: Learner) -> None:
        blown = np.abs(learner.theta).max(axis=1) > self.bound
        if blown.any():
            self.diverged_at[blown & (self.diverged_at < 0)] = t
            for name in ("theta", "w", "e"):
                weights = getattr(learner, name, None)
                if weights is not None:
                    weights[blown] = 0.0


class _Position:
    """Where the loop is: the next step t, what it carries into it (the levels, seed states and
    demon's active states at t), and the action generator's state at the start of t's phase (a
    phase's uniforms are drawn at once, so a resume draws them again from there)."""

    def __init__(
        self, features: DemonFeatures, batch_size: int, mode: IntArray, rng: np.random.Generator
    ) -> None:
        self.t, self.rng, self.at_phase_start = 0, rng, rng_state(rng)
        self.level = np.zeros(batch_size, np.int64)  # at rest: no reading, a_{−1} = STOP
        at_rest = np.full(batch_size, STOP, np.int64)
        self.demon_state = features.encode(
            np.zeros(batch_size, np.int64), self.level, mode, at_rest
        )
        self.state = seed_state(self.level, mode)

    def uniforms(self, steps: int, batch_size: int) -> FloatArray:
        """The action uniforms of a phase's steps."""
        self.at_phase_start = rng_state(self.rng)
        return self.rng.random((steps, batch_size))

    def get_state(self) -> FlatState:
        arrays = {"level": self.level, "state": self.state, "demon_state": self.demon_state}
        return {"t": self.t, **arrays, "rng_at_phase_start": self.at_phase_start}

    def set_state(self, saved: FlatState) -> None:
        self.t = saved_int(saved, "t")
        for key in ("level", "state", "demon_state"):
            restore_array(saved, key, getattr(self, key))
        set_rng_state(self.rng, saved.get("rng_at_phase_start"), "rng_at_phase_start")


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
    curiosity_reward: CuriosityReward | None = None,
) -> StoppingDemons:
    """Run B robots through ``phases`` (e.g. wood, then suspended); returns the demons. r_c is
    the demon's ‖Δθ‖ (Eq. 1) unless ``curiosity_reward`` gives it, plus every source's share."""
    if not phases:
        raise ValueError("phases must hold at least one Phase; got none")
    total = sum(p.steps for p in phases)
    steps = np.arange(total + 1)
    modes = np.asarray(desired_mode(steps, task.rotate_steps, task.stop_steps), np.int64)
    parts = _start(behaviour, phases[0].surface, batch_size, seed, demon, wheel, features,
                   learner, curiosity_sources, divergence, modes[0], curiosity_reward)  # fmt: skip
    robots, demons, at = parts["wheel"], parts["demons"], parts["stream"]
    for i, observer in enumerate(observers):
        observer.on_start(total, batch_size, features.n_states)
        parts[f"observer{i}"] = observer
    if checkpoint is not None:
        settings = stream_settings(seed, batch_size, phases, demon=demon, wheel=wheel, task=task,
            behaviour=behaviour, features=features, learner=learner, observers=observers,
            curiosity_sources=curiosity_sources, divergence=divergence,
            curiosity_reward=curiosity_reward)  # fmt: skip
        checkpoint.resume(settings, parts)
    rows, resumed_at, phase_end = np.arange(batch_size), at.t, 0
    for index, phase in enumerate(phases):
        phase_first, phase_end = phase_end, phase_end + phase.steps
        if phase_end <= resumed_at:
            continue  # done before the checkpoint
        robots.set_surface(phase.surface)
        uniforms = at.uniforms(phase.steps, batch_size)
        for k in range(at.t - phase_first, phase.steps):
            t = at.t
            if checkpoint is not None and t != resumed_at and t % checkpoint.every == 0:
                checkpoint.save(settings, parts)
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
            _learn(step, curiosity_sources, divergence, curiosity_reward)
            behaviour.observe(at.state, action, step.task_reward, step.curiosity,
                              step.next_state, t)  # fmt: skip
            for observer in observers:
                observer.on_step(step)
            at.t, at.level = t + 1, next_level.copy()
            at.state, at.demon_state = step.next_state, step.next_demon_state
        for observer in observers:
            observer.on_phase_end(index, phase, behaviour)
    if checkpoint is not None:
        remove_checkpoint(checkpoint.path)
    return demons


def _learn(
    step: StreamStep,
    curiosity_sources: Sequence[CuriositySource],
    divergence: DivergenceGuard | None,
    curiosity_reward: CuriosityReward | None = None,
) -> None:
    """The demon's update, r_c (with every extra source's) and the divergence check of a step."""
    step.delta = step.demons.update(step.demon_state, step.action, step.behaviour_probability,
                                    step.reading, step.next_demon_state)  # fmt: skip
    if curiosity_reward is None:
        curiosity = step.demons.curiosity()
    else:
        curiosity = curiosity_reward.step(step)
    for source in curiosity_sources:
        curiosity = curiosity + source.step(step)
    step.curiosity = curiosity
    if divergence is not None:
        divergence.check(step.t, step.demons.learner)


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
    mode: IntArray,
    curiosity_reward: CuriosityReward | None = None,
) -> dict[str, Any]:
    """The wheels, the loop's position, the demons and each hook, started (each with its own
    random stream), by the names of their checkpoint parts."""
    children = np.random.SeedSequence(seed).spawn(3 + len(curiosity_sources))
    parts: dict[str, Any] = {"behaviour": behaviour}
    parts["wheel"] = WheelBatch(surface, batch_size, rng=np.random.default_rng(children[0]),
                                **vars(wheel))  # fmt: skip
    behaviour.reset(batch_size, np.random.default_rng(children[1]))
    parts["stream"] = _Position(features, batch_size, mode, np.random.default_rng(children[2]))
    demons = StoppingDemons(batch_size, demon.alpha, demon.eta, demon.lam,
                            n_states=features.n_states, learner=learner)  # fmt: skip
    for i, (source, child) in enumerate(zip(curiosity_sources, children[3:], strict=True)):
        source.start(batch_size, demons.n_features, np.random.default_rng(child))
        parts[f"source{i}"] = source
    if divergence is not None:
        divergence.start(batch_size)
        parts["divergence"] = divergence
    if curiosity_reward is not None:  # its stream is spawned after the others, which it leaves
        child = np.random.SeedSequence(seed).spawn(4 + len(curiosity_sources))[-1]
        curiosity_reward.start(batch_size, demons.n_features, np.random.default_rng(child))
        parts["curiosity_reward"] = curiosity_reward
    return parts | {"demons": demons}


@dataclass
class StreamRecord:
    """Everything one batched stream logged; arrays are (T, B) unless noted. ``rho`` is ρ_t for
    π = STOP; ``ticks`` (the reading), ``wheel_speed``, ``current`` and ``encoder_residual`` are
    at t + 1 (the wheel's whole physical state, from which the simulator measures the true
    stopping time of any visit); ``stop_values`` is Q(s, STOP) after step t's update,
    (T, B, n_states); ``arm_probabilities``, for a behaviour with arms (GradientBandit), is
    softmax(H) at each phase's end, (B, n_arms)."""

    surface: list[str]
    level: IntArray
    mode: IntArray
    action: IntArray
    behaviour_probability: FloatArray
    rho: FloatArray
    delta: FloatArray
    curiosity: FloatArray
    task_reward: FloatArray
    ticks: IntArray
    wheel_speed: FloatArray
    current: FloatArray
    encoder_residual: FloatArray
    stop_values: FloatArray
    arm_probabilities: list[FloatArray] = field(default_factory=list)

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
        whole = WheelState(*(np.vstack([np.zeros((1, f.shape[1])), f[:-1]]) for f in fields))
        return whole if t is None else WheelState(*(f[t] for f in whole))


#: The record's (T, B, ...) arrays (every field but the lists, first and last), filled one row
#: per step, and the step field each is copied from (rho and stop_values are computed).
_ARRAYS = [f.name for f in dataclasses.fields(StreamRecord)][1:-1]
_FROM_STEP = {name: name for name in _ARRAYS if name not in ("rho", "stop_values")}
_FROM_STEP["ticks"] = "reading"


class StreamRecorder(StreamObserver):
    """Keeps every step of the stream in a :class:`StreamRecord` (``record``)."""

    def __init__(self) -> None:
        self.record: StreamRecord | None = None

    def on_start(self, total_steps: int, batch_size: int, n_states: int) -> None:
        ints = ("level", "mode", "action", "ticks")
        shape = (total_steps, batch_size)
        arrays: dict[str, Any] = {
            a: np.zeros(shape, np.int64 if a in ints else np.float64) for a in _ARRAYS
        }
        arrays["stop_values"] = np.zeros((*shape, n_states))
        self.record = StreamRecord(surface=[], **arrays)

    def on_step(self, step: StreamStep) -> None:
        rec = self.record
        assert rec is not None, "on_start was not called"
        rec.surface.append(step.surface)
        for name, source in _FROM_STEP.items():
            getattr(rec, name)[step.t] = getattr(step, source)
        rec.rho[step.t] = stop_rho(step.action, step.behaviour_probability)
        rec.stop_values[step.t] = step.demons.stop_values()

    def on_phase_end(self, index: int, phase: Phase, behaviour: Behaviour) -> None:
        arms = getattr(behaviour, "arm_probabilities", None)
        if self.record is not None and callable(arms):
            self.record.arm_probabilities.append(np.array(arms()))

    def get_state(self) -> FlatState:
        """The steps recorded so far: every array's first rows, the surfaces, the arms."""
        rec = self.record
        assert rec is not None, "on_start was not called"
        n, arms = len(rec.surface), rec.arm_probabilities
        state: FlatState = {"steps": n, "surface": list(rec.surface), "n_arms": len(arms)}
        state |= {name: getattr(rec, name)[:n] for name in _ARRAYS}
        return state | {f"arm_probabilities/{i}": p for i, p in enumerate(arms)}

    def set_state(self, state: FlatState) -> None:
        rec = self.record
        assert rec is not None, "on_start was not called"
        n, surface = saved_int(state, "steps"), state.get("surface")
        if not (isinstance(surface, list) and len(surface) == n <= rec.level.shape[0]
                and all(isinstance(s, str) for s in surface)):  # fmt: skip
            raise ValueError(f"surface must be {n} surface names; got {surface!r:.80}")
        rec.surface[:] = surface
        for name in _ARRAYS:
            restore_array(state, name, getattr(rec, name)[:n])
        arms = [state.get(f"arm_probabilities/{i}") for i in range(saved_int(state, "n_arms"))]
        if not all(isinstance(a, np.ndarray) and a.ndim == 2 for a in arms):
            raise ValueError(f"arm_probabilities must be 2-d arrays; got {arms!r:.80}")
        rec.arm_probabilities[:] = [np.array(a) for a in arms]


def record_stream(
    *args: Any, observers: Sequence[StreamObserver] = (), **kwargs: Any
) -> StreamRecord:
    """:func:`run_stream` (the same arguments and hooks) with a :class:`StreamRecorder` added
    after ``observers``; returns what it kept."""
    recorder = StreamRecorder()
    run_stream(*args, observers=[*observers, recorder], **kwargs)
    assert recorder.record is not None
    return recorder.record
