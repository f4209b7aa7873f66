"""A physics model of one Critterbot wheel: DC motor, gearbox, friction, surface, encoder.

The seed paper's wheel has two commands, "ROTATE at full speed and STOP" (applied motor
voltages), on a wood floor or "suspended in the air". With ω the wheel speed (the motor turns
at N ω):

=====================  ==========================================================
electrical             L di/dt = V − R i − K_e N ω
mechanics              J dω/dt = N K_t i − b ω − τ_c sgn ω        (slipping, ω ≠ 0)
stiction (Karnopp)     ω = 0 and dω/dt = 0 while |N K_t i| ≤ τ_s = stiction_ratio · τ_c
J, b, τ_c              J = N² J_rotor + J_wheel + J_body(surface); b, τ_c drivetrain + surface
ROTATE                 V = +V_s
STOP, ``coast``        H-bridge off: the diodes clamp V = −V_s sgn i until i = 0, then i ≡ 0
STOP, ``brake``        terminals shorted, V = 0
=====================  ==========================================================

STOP is ``coast`` by default, as the Critterbot firmware's (issue 3): the real log's current
reads 0 on 87–94 % of command-0 steps, and its 0.3–1 s slow-down matches coasting on wood.
Constants, units and sources: :mod:`horde.robot.wheel_params`. Between regime changes
(friction sign, stick/slip, coast current reaching 0) (i, ω) is linear and solved in closed
form; the changes are located by Illinois root-finding to 1e-13 s (``_wheel_kernels``), within
≈ 1e-11 rad/s and 3e-10 A of ``solve_ivp`` (DOP853, rtol 1e-12; ``tests/test_wheel.py``).

The reading is the encoder's tick count per control step (64 N = 1920 counts per wheel turn),
``floor`` of the accumulated count, optionally scaled by (1 + σ ε), ε ~ N(0, 1); a wheel that
does not move reads 0.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from horde._checks import check_number, check_positive_int
from horde._state import FlatState, restore_array, rng_state, set_rng_state
from horde.robot import _wheel_kernels as _k
from horde.robot.wheel_params import SURFACES as SURFACES  # re-exported with the wheel
from horde.robot.wheel_params import Surface, WheelParams, get_surface, make_params

STOP = 0
ROTATE = 1


# Speed edges [counts/s] between velocity levels 1..7, fixed in encoder units: level 7 starts
# at 6000 counts/s ≈ 19.6 rad/s, below every surface's free speed (carpet ≈ 26 rad/s), and one
# tick per 0.1 s (10 counts/s) reads level 1.
LEVEL_EDGES_COUNTS_PER_S: NDArray[np.float64] = np.array(
    [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]
)
N_LEVELS = len(LEVEL_EDGES_COUNTS_PER_S) + 2
"""velocity levels: 0 (no tick), 1 (below the first edge), …, one above the last edge (8)"""

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# The WheelParams attributes in the kernel's slots P_V .. P_T (then P_BRAKE, P_NCHECK, P_NOISE).
_PARAM_SLOTS = (
    "supply_voltage_v resistance_ohm inductance_h back_emf_v_s_per_rad torque_constant_nm_per_a "
    "gear_ratio inertia_kgm2 viscous_nms coulomb_torque_nm breakaway_torque_nm counts_per_rev "
    "control_period_s"
).split()


@functools.lru_cache(maxsize=64)
def _param_vector(params: WheelParams) -> FloatArray:
    brake = 1.0 if params.stop_mode == "brake" else 0.0
    values = [getattr(params, name) for name in _PARAM_SLOTS]
    p = np.array([*values, brake, params.n_check, params.encoder_noise], dtype=np.float64)
    p.flags.writeable = False
    return p


class WheelState(NamedTuple):
    """State of B independent wheels; every field has shape (B,)."""

    wheel_speed: FloatArray
    """ω, wheel angular speed [rad/s]."""
    current: FloatArray
    """i, armature current [A]."""
    encoder_residual: FloatArray
    """Fractional encoder count since the last edge, in [0, 1) [counts]."""


def rest_state(batch_size: int) -> WheelState:
    """B wheels at rest, no current, encoder on an edge."""
    z = np.zeros(batch_size)
    return WheelState(z, z.copy(), z.copy())


def steady_state(params: WheelParams, batch_size: int) -> WheelState:
    """B wheels at the analytic free-running speed under ROTATE."""
    return WheelState(
        np.full(batch_size, params.free_speed_rad_s),
        np.full(batch_size, params.free_current_a),
        np.zeros(batch_size),
    )


def _as_actions(action: Any, batch_size: int) -> IntArray:
    a = np.asarray(action)
    if a.ndim == 0:
        a = np.full(batch_size, a)
    if a.shape != (batch_size,):
        raise ValueError(f"action must have shape ({batch_size},), got {a.shape}")
    if not np.all((a == STOP) | (a == ROTATE)):
        raise ValueError(f"action must be STOP={STOP} or ROTATE={ROTATE}, got {a}")
    return a.astype(np.int64)


def _noise_draws(params: WheelParams, batch_size: int, rng: np.random.Generator | None) -> Any:
    if params.encoder_noise == 0.0:
        return np.zeros(batch_size)
    if rng is None:
        raise ValueError("rng is required when encoder_noise > 0")
    return rng.standard_normal(batch_size)


def step(
    params: WheelParams, state: WheelState, action: Any, rng: np.random.Generator | None = None
) -> tuple[WheelState, IntArray]:
    """Advance B wheels by one control period (the pure batched core of :class:`WheelBatch`).

    ``state`` has fields of shape (B,) at t; ``action`` is (B,) or a scalar, STOP or ROTATE,
    held during (t, t + T]; ``rng`` is needed only if ``params.encoder_noise > 0``. Returns
    the state at t + T and the reading over the period, (B,) int64 encoder ticks.
    """
    w, i, res = (np.array(f, dtype=np.float64) for f in state)
    if w.ndim != 1:
        raise ValueError(f"state.wheel_speed must have shape (B,), got {w.shape}")
    b = w.shape[0]
    if i.shape != (b,) or res.shape != (b,):
        raise ValueError("state fields must all have shape (B,)")
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(i)) and np.all(np.isfinite(res))):
        raise ValueError("state must be finite")
    a = _as_actions(action, b)
    eps = _noise_draws(params, b, rng)
    ticks = np.empty(b, dtype=np.int64)
    levels = np.empty(b, dtype=np.int64)
    _k.step_batch(i, w, res, a, eps, _param_vector(params), LEVEL_EDGES_COUNTS_PER_S, ticks, levels)
    return WheelState(w, i, res), ticks


def encoder_ticks(
    params: WheelParams, angle_rad: Any, residual: Any, rng: np.random.Generator | None = None
) -> tuple[IntArray, FloatArray]:
    """The sensing alone, as in :func:`step`'s kernel: ticks = ⌊residual + counts⌋ with
    counts = angle · CPR/2π · (1 + σ ε); returns (ticks, the residual left)."""
    angle = np.asarray(angle_rad, dtype=np.float64)
    res = np.asarray(residual, dtype=np.float64)
    eps = _noise_draws(params, angle.shape[0] if angle.ndim else 1, rng).reshape(angle.shape)
    pos = res + angle * (params.counts_per_rev / (2.0 * math.pi)) * (
        1.0 + params.encoder_noise * eps
    )
    ticks = np.floor(pos)
    return ticks.astype(np.int64), pos - ticks


def velocity_level(ticks: Any, control_period_s: float = 0.1) -> Any:
    """Velocity level 0..7 of readings: 0 iff 0, else 1 + the edges that |ticks|/T reaches."""
    check_number("control_period_s", control_period_s, 0.0, open_low=True)
    t = np.asarray(ticks)
    speed = np.abs(t) / control_period_s
    lev = 1 + np.searchsorted(LEVEL_EDGES_COUNTS_PER_S, speed, side="right")
    out = np.where(t == 0, 0, lev).astype(np.int64)
    return int(out) if out.ndim == 0 else out


def desired_mode(step_index: Any, rotate_steps: int = 50, stop_steps: int = 50) -> Any:
    """The seed's square wave m_spinning: ROTATE for ``rotate_steps`` from step 0, then STOP."""
    if rotate_steps < 0 or stop_steps < 0 or rotate_steps + stop_steps == 0:
        raise ValueError(
            f"rotate_steps and stop_steps must be >= 0 and not both 0, got "
            f"{rotate_steps}, {stop_steps}"
        )
    k = np.asarray(step_index) % (rotate_steps + stop_steps)
    out = np.where(k < rotate_steps, ROTATE, STOP)
    return int(out) if out.ndim == 0 else out


class WheelBatch:
    """B independent wheels stepped together in place: the fast path the experiments drive.

    ``surface`` (a name in :data:`SURFACES` or a :class:`Surface`) is the whole batch's; ``rng``
    (a Generator or a seed) draws the encoder noise; ``overrides`` are :class:`WheelParams` or
    :class:`Surface` fields, e.g. ``control_period_s`` (default 0.1 s), ``encoder_noise``.
    ``step`` runs :func:`step`'s kernel on arrays it reuses: copy what it returns to keep it.
    """

    def __init__(
        self,
        surface: str | Surface = "wood",
        batch_size: int = 1,
        *,
        rng: np.random.Generator | int | None = None,
        **overrides: Any,
    ) -> None:
        self.batch_size = check_positive_int("batch_size", batch_size)
        self.params = make_params(surface, **overrides)
        self._p = _param_vector(self.params)
        if not (
            rng is None
            or isinstance(rng, np.random.Generator)
            or (isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) and rng >= 0)
        ):
            raise TypeError(
                f"rng must be a numpy Generator, a non-negative int seed or None, got {rng!r}"
            )
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self._w, self._i, self._res, self._zeros = np.zeros((4, self.batch_size))
        self._ticks, self._levels = np.zeros((2, self.batch_size), dtype=np.int64)

    def set_surface(self, surface: str | Surface) -> None:
        """Change the surface of the whole batch; the wheels keep their state."""
        self.set_params(dataclasses.replace(self.params, surface=get_surface(surface)))

    def set_params(self, params: WheelParams) -> None:
        """Replace all parameters of the batch; the wheels keep their state."""
        if not isinstance(params, WheelParams):
            raise ValueError(f"params must be a WheelParams, got {params!r}")
        self.params = params
        self._p = _param_vector(params)

    def reset(self, state: WheelState | None = None) -> None:
        """Put every wheel at ``state`` (default: at rest)."""
        self._w[:], self._i[:], self._res[:] = (
            rest_state(self.batch_size) if state is None else state
        )
        self._ticks[:] = 0
        self._levels[:] = 0

    def step(self, actions: Any) -> tuple[IntArray, IntArray, dict[str, FloatArray]]:
        """One control period; returns (ticks, levels, {"wheel_speed", "current"})."""
        a = np.asarray(actions)
        if a.shape != (self.batch_size,) or a.dtype != np.int64 or a.min() < 0 or a.max() > 1:
            # broadcasts a scalar, or raises before any wheel is stepped
            a = _as_actions(actions, self.batch_size)
        eps = self._zeros
        if self.params.encoder_noise != 0.0:
            eps = self.rng.standard_normal(self.batch_size)
        i, w, res, edges = self._i, self._w, self._res, LEVEL_EDGES_COUNTS_PER_S
        _k.step_batch(i, w, res, a, eps, self._p, edges, self._ticks, self._levels)
        return self._ticks, self._levels, {"wheel_speed": self._w, "current": self._i}

    def _arrays(self) -> dict[str, NDArray[Any]]:
        arrays = (self._w, self._i, self._res, self._ticks, self._levels)
        return dict(zip((*WheelState._fields, "ticks", "levels"), arrays, strict=True))

    def get_state(self) -> FlatState:
        """For a checkpoint (:mod:`horde._state`): the wheels' physical state, the last reading
        and the noise generator's state; the caller rebuilds the parameters (settings)."""
        return {**self._arrays(), "rng": rng_state(self.rng)}

    def set_state(self, state: FlatState) -> None:
        """Continue from :meth:`get_state`'s result (a batch of the same size and settings)."""
        for key, target in self._arrays().items():
            restore_array(state, key, target)
        set_rng_state(self.rng, state.get("rng"), "rng")

    @property
    def state(self) -> WheelState:
        """A copy of the current state."""
        return WheelState(self._w.copy(), self._i.copy(), self._res.copy())

    @property
    def wheel_speed(self) -> FloatArray:
        """True ω [rad/s], (B,) (a view, updated in place by ``step``)."""
        return self._w

    @property
    def current(self) -> FloatArray:
        """True i [A], (B,) (a view)."""
        return self._i

    @property
    def encoder_residual(self) -> FloatArray:
        """The encoder's fractional count, (B,) (a view)."""
        return self._res
