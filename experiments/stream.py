"""One robot stream, batched over seeds: wheel + behaviour + time-to-stop demon, step by step.

This is the loop that every experiment drives. For B independent robots at once, each control
step t:

1. the environment's desired mode m_t (the 5 s / 5 s square wave) and the wheel's velocity
   level give the seed's state s_t = 2 · level_t + m_t;
2. the behaviour gives b(·|s_t), and a_t is drawn from it;
3. the batched wheel runs one control period under a_t, giving the reading (ticks) at t + 1;
4. each robot's demon learns from (s_t, a_t, b(a_t|s_t), reading_{t+1}, s_{t+1}), and its
   curiosity reward ‖θ_{t+1} − θ_t‖ (seed Eq. 1) goes back to the behaviour with the task
   reward 1{a_t = m_t}.

Randomness: one ``numpy.random.SeedSequence(seed)`` is split into independent streams for the
wheel's sensor noise and the behaviour's choices, so the same (settings, seed) gives the same
stream, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from horde.behaviours import Behaviour, sample_actions
from horde.stopping import N_SEED_STATES, StoppingDemons
from horde.wheel import SURFACES, WheelBatch, WheelState, desired_mode, rest_state

__all__ = [
    "DemonSettings",
    "Phase",
    "StreamRecord",
    "WheelSettings",
    "run_stream",
    "situation_before",
]


@dataclass(frozen=True)
class Phase:
    """Run ``steps`` control steps on ``surface``."""

    surface: str
    steps: int

    def __post_init__(self) -> None:
        if self.surface not in SURFACES:
            raise ValueError(f"surface must be one of {sorted(SURFACES)}; got {self.surface!r}")
        if not isinstance(self.steps, int) or self.steps < 1:
            raise ValueError(f"steps must be a positive int; got {self.steps!r}")


@dataclass(frozen=True)
class DemonSettings:
    """GQ(λ) settings of the time-to-stop demon."""

    alpha: float = 0.1
    """step size α of θ"""
    eta: float = 0.0
    """ratio η of w's step size to α (tabular features: the gradient correction is not needed)"""
    lam: float = 0.9
    """trace decay λ"""


@dataclass(frozen=True)
class WheelSettings:
    """The simulated wheel and the task's square wave."""

    control_period_s: float = 0.1
    """control period T [s] (10 Hz, the seed's rate)"""
    encoder_noise: float = 0.0
    """relative standard deviation of the encoder reading"""
    rotate_steps: int = 50
    """control steps of ROTATE in each period of the desired mode (5 s)"""
    stop_steps: int = 50
    """control steps of STOP in each period of the desired mode (5 s)"""


@dataclass
class StreamRecord:
    """Everything one batched stream logged; arrays are (T, B) unless noted."""

    surface: list[str]
    """the surface during each step, length T"""
    level: NDArray[np.int64]
    mode: NDArray[np.int64]
    action: NDArray[np.int64]
    behaviour_probability: NDArray[np.float64]
    rho: NDArray[np.float64]
    delta: NDArray[np.float64]
    curiosity: NDArray[np.float64]
    task_reward: NDArray[np.float64]
    ticks: NDArray[np.int64]
    """the velocity reading at t + 1"""
    wheel_speed: NDArray[np.float64]
    """the true wheel speed at t + 1 [rad/s]"""
    current: NDArray[np.float64]
    """the true motor current at t + 1 [A]"""
    encoder_residual: NDArray[np.float64]
    """the encoder's fractional count at t + 1; with wheel_speed and current, the wheel's whole
    physical state, from which the simulator can measure the true stopping time of any visit"""
    stop_values: NDArray[np.float64]
    """Q(s, STOP) after the update of step t, (T, B, 16)"""
    extra: dict[str, object] = field(default_factory=dict)


def run_stream(
    behaviour: Behaviour,
    phases: list[Phase],
    batch_size: int,
    seed: int,
    demon: DemonSettings = DemonSettings(),
    wheel: WheelSettings = WheelSettings(),
) -> StreamRecord:
    """Run B robots through ``phases`` (e.g. wood, then suspended) and log every step."""
    if not phases:
        raise ValueError("phases must hold at least one Phase; got none")
    sequence = np.random.SeedSequence(seed)
    wheel_seq, behaviour_seq, action_seq = sequence.spawn(3)
    robots = WheelBatch(
        phases[0].surface,
        batch_size,
        rng=np.random.default_rng(wheel_seq),
        control_period_s=wheel.control_period_s,
        encoder_noise=wheel.encoder_noise,
    )
    behaviour.reset(batch_size, np.random.default_rng(behaviour_seq))
    action_rng = np.random.default_rng(action_seq)
    demons = StoppingDemons(batch_size, demon.alpha, demon.eta, demon.lam)

    total = sum(p.steps for p in phases)
    shape = (total, batch_size)
    rec = StreamRecord(
        surface=[],
        level=np.zeros(shape, np.int64),
        mode=np.zeros(shape, np.int64),
        action=np.zeros(shape, np.int64),
        behaviour_probability=np.zeros(shape),
        rho=np.zeros(shape),
        delta=np.zeros(shape),
        curiosity=np.zeros(shape),
        task_reward=np.zeros(shape),
        ticks=np.zeros(shape, np.int64),
        wheel_speed=np.zeros(shape),
        current=np.zeros(shape),
        encoder_residual=np.zeros(shape),
        stop_values=np.zeros((total, batch_size, N_SEED_STATES)),
    )
    rows = np.arange(batch_size)
    level = np.zeros(batch_size, np.int64)
    modes = np.asarray(
        desired_mode(np.arange(total + 1), wheel.rotate_steps, wheel.stop_steps), np.int64
    )
    t = 0
    for phase in phases:
        robots.set_surface(phase.surface)
        uniforms = action_rng.random((phase.steps, batch_size))
        for k in range(phase.steps):
            mode_t = modes[t]
            state = 2 * level + mode_t
            probabilities = behaviour.probabilities(state, t)
            action = sample_actions(probabilities, uniforms[k])
            b = probabilities[rows, action]
            ticks, next_level, info = robots.step(action)
            next_state = 2 * next_level + modes[t + 1]
            task_reward = (action == mode_t).astype(np.float64)
            rec.delta[t] = demons.update(state, action, b, ticks, next_state)
            curiosity = demons.curiosity()
            behaviour.observe(state, action, task_reward, curiosity, next_state, t)
            rec.level[t] = level
            rec.mode[t] = mode_t
            rec.action[t] = action
            rec.behaviour_probability[t] = b
            rec.rho[t] = (action == 0) / b
            rec.curiosity[t] = curiosity
            rec.task_reward[t] = task_reward
            rec.ticks[t] = ticks
            rec.wheel_speed[t] = info["wheel_speed"]
            rec.current[t] = info["current"]
            rec.encoder_residual[t] = robots.state.encoder_residual
            rec.stop_values[t] = demons.stop_values()
            level = next_level.copy()
            t += 1
        rec.surface.extend([phase.surface] * phase.steps)
    return rec


def situation_before(rec: StreamRecord, t: int) -> WheelState:
    """The wheel's physical state at step t, before a_t (rest at t = 0): (B,) arrays."""
    if t == 0:
        return rest_state(rec.level.shape[1])
    return WheelState(
        rec.wheel_speed[t - 1].copy(), rec.current[t - 1].copy(), rec.encoder_residual[t - 1].copy()
    )
