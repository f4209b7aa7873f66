"""``horde/Wheel-v0``: one Critterbot wheel as a Gymnasium environment.

A thin wrapper of a batch of one :class:`horde.robot.wheel.WheelBatch`; the physics, the encoder and
their sources are documented in :mod:`horde.robot.wheel`.

## Action Space

``Discrete(2)``:

=====  =========  ==============================================
 Num   Name       Meaning
=====  =========  ==============================================
 0     STOP       the motor's STOP (``coast`` by default, or ``brake``)
 1     ROTATE     full supply voltage (12 V) on the motor
=====  =========  ==============================================

## Observation Space

``Dict``:

================  ====================================  ==========================================
 Key              Space                                 Meaning
================  ====================================  ==========================================
 ``ticks``        ``Box(-M, M, (1,), int64)``           encoder counts over the last control step
                                                        (the measured velocity); M bounds the
                                                        no-load speed
 ``level``        ``Discrete(8)``                       velocity level of ``ticks``; 0 = no motion
 ``desired_mode``  ``Discrete(2)``                      m_spinning for the *next* action: the
                                                        square wave, ``rotate_steps`` ROTATE then
                                                        ``stop_steps`` STOP
================  ====================================  ==========================================

## Reward

The task reward for following the desired mode: r_{t+1} = 1 if a_t equals the desired mode
shown in the observation at t, else 0.

## Starting State and Episode End

Reset puts the wheel at rest (ω = 0, i = 0) at step 0 of the square wave; with
``options={"surface": name}`` it also changes the surface. ``step`` before the first ``reset``
raises ``gymnasium.error.ResetNeeded``, as Gymnasium's order enforcer does. The episode never
terminates; it is truncated after ``max_episode_steps`` steps if that is not ``None``.

## Info

``wheel_speed`` (true ω, rad/s; a stable contract), ``current`` (A), ``surface`` (name),
``desired_mode``, ``step`` (index of the next step).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from horde.robot.wheel import ROTATE, STOP, Surface, WheelBatch, desired_mode, get_surface

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as err:
    raise ImportError(
        "horde's wheel environment needs gymnasium: pip install 'horde[gym]'"
    ) from err

__all__ = ["ROTATE", "STOP", "WheelEnv"]


class WheelEnv(gym.Env[dict[str, Any], int]):
    """One wheel on a named surface, stepped at ``control_period`` seconds.

    Args:
      surface: a name in :data:`~horde.robot.wheel.SURFACES` or a
        :class:`~horde.robot.wheel.Surface`.
      control_period: seconds per step (0.1 = the seed's 10 Hz).
      stop_mode: ``"coast"`` (default; the Critterbot firmware's STOP) or ``"brake"``.
      noise: relative std of the encoder counts per step (0 = noiseless).
      rotate_steps, stop_steps: the square wave of the desired mode.
      max_episode_steps: truncate after this many steps; ``None`` never truncates.
      **overrides: further :class:`~horde.robot.wheel.WheelParams` or Surface fields.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (gymnasium's own pattern)

    def __init__(
        self,
        surface: str | Surface = "wood",
        control_period: float = 0.1,
        stop_mode: str = "coast",
        noise: float = 0.0,
        rotate_steps: int = 50,
        stop_steps: int = 50,
        max_episode_steps: int | None = None,
        **overrides: Any,
    ) -> None:
        desired_mode(0, rotate_steps, stop_steps)  # validates the square wave
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1 or None, got {max_episode_steps}")
        self._batch = WheelBatch(
            surface,
            1,
            control_period_s=control_period,
            stop_mode=stop_mode,
            encoder_noise=noise,
            **overrides,
        )
        self.rotate_steps = rotate_steps
        self.stop_steps = stop_steps
        self.max_episode_steps = max_episode_steps
        p = self._batch.params
        no_load_rad_s = p.supply_voltage_v / (p.back_emf_v_s_per_rad * p.gear_ratio)
        max_ticks = math.ceil(no_load_rad_s * p.counts_per_rev / (2 * math.pi) * control_period)
        # Noise can scale a step's counts; leave generous headroom so the Box always holds.
        max_ticks = int(2 * max_ticks * (1.0 + 10.0 * noise)) + 2
        self.observation_space = spaces.Dict(
            {
                "ticks": spaces.Box(-max_ticks, max_ticks, shape=(1,), dtype=np.int64),
                "level": spaces.Discrete(8),
                "desired_mode": spaces.Discrete(2),
            }
        )
        # Discrete is a Space[np.int64]; gymnasium's Env typing wants Space[int].
        self.action_space = spaces.Discrete(2)  # type: ignore[assignment]
        self._t = 0
        self._ticks = 0
        self._level = 0
        self._has_reset = False

    @property
    def surface(self) -> Surface:
        """The surface under the wheel."""
        return self._batch.params.surface

    def set_surface(self, surface: str | Surface) -> None:
        """Change the surface mid-run, as when the robot is lifted; the wheel keeps its state."""
        self._batch.set_surface(get_surface(surface))

    def _obs(self) -> dict[str, Any]:
        return {
            "ticks": np.array([self._ticks], dtype=np.int64),
            "level": self._level,
            "desired_mode": desired_mode(self._t, self.rotate_steps, self.stop_steps),
        }

    def _info(self) -> dict[str, Any]:
        return {
            "wheel_speed": float(self._batch.wheel_speed[0]),
            "current": float(self._batch.current[0]),
            "surface": self.surface.name,
            "desired_mode": desired_mode(self._t, self.rotate_steps, self.stop_steps),
            "step": self._t,
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        if options and "surface" in options:
            self.set_surface(options["surface"])
        self._batch.rng = self.np_random
        self._batch.reset()
        self._t = 0
        self._ticks = 0
        self._level = 0
        self._has_reset = True
        return self._obs(), self._info()

    def step(self, action: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        if not self._has_reset:
            # As gymnasium's OrderEnforcing wrapper does for gym.make, so that WheelEnv() used
            # directly does not run silently from an unseeded, unreset state.
            raise gym.error.ResetNeeded("Cannot call env.step() before calling env.reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be STOP={STOP} or ROTATE={ROTATE}, got {action!r}")
        m_t = desired_mode(self._t, self.rotate_steps, self.stop_steps)
        ticks, levels, _ = self._batch.step(np.array([int(action)], dtype=np.int64))
        self._ticks = int(ticks[0])
        self._level = int(levels[0])
        self._t += 1
        reward = 1.0 if int(action) == m_t else 0.0
        truncated = self.max_episode_steps is not None and self._t >= self.max_episode_steps
        return self._obs(), reward, False, truncated, self._info()
