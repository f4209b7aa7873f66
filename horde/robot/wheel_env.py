"""``horde/Wheel-v0``: one :class:`~horde.robot.wheel.WheelBatch` wheel as a Gymnasium env.

Actions ``Discrete(2)``: 0 = STOP (``coast`` by default, or ``brake``), 1 = ROTATE (full 12 V).
Observations ``Dict``: ``ticks`` (``Box(-M, M, (1,), int64)``, encoder counts over the last
step, M bounding the no-load speed), ``level`` (``Discrete(8)``, 0 = no motion) and
``desired_mode`` (``Discrete(2)``, m_spinning for the *next* action: ``rotate_steps`` ROTATE
then ``stop_steps`` STOP). Reward r_{t+1} = 1 if a_t equals the desired mode shown at t.
Reset puts the wheel at rest at step 0 of the square wave (``options={"surface": name}``
changes the surface); ``step`` before ``reset`` raises ``gymnasium.error.ResetNeeded``. It
never terminates; it is truncated after ``max_episode_steps`` unless that is ``None``. Info:
``wheel_speed`` (true ω, rad/s), ``current`` (A), ``surface``, ``desired_mode``, ``step``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from horde.robot.wheel import ROTATE, STOP, Surface, WheelBatch, desired_mode

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as err:
    raise ImportError(
        "horde's wheel environment needs gymnasium: pip install 'horde[gym]'"
    ) from err

__all__ = ["ROTATE", "STOP", "WheelEnv"]


class WheelEnv(gym.Env[dict[str, Any], int]):
    """One wheel on ``surface`` (a name in :data:`~horde.robot.wheel.SURFACES` or a Surface),
    stepped every ``control_period`` s, with relative encoder ``noise``; ``overrides`` are
    further :class:`~horde.robot.wheel.WheelParams` or Surface fields."""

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
        self._t = self._ticks = self._level = 0
        self._has_reset = False

    @property
    def surface(self) -> Surface:
        """The surface under the wheel."""
        return self._batch.params.surface

    def set_surface(self, surface: str | Surface) -> None:
        """Change the surface mid-run, as when the robot is lifted; the wheel keeps its state."""
        self._batch.set_surface(surface)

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
        self._t = self._ticks = self._level = 0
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
