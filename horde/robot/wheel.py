"""A physics model of one Critterbot wheel: DC motor, gearbox, friction, surface, encoder.

The seed paper's robot has two wheel commands, "specified in terms of applied motor voltages:
ROTATE at full speed and STOP", and a demon that predicts how many 10 Hz steps the wheel takes
to stop, first on a wood floor and then "suspended in the air—where stopping characteristics
are different due to greatly reduced friction and inertia". This module is that wheel.

Equations (wheel side; ω is the wheel speed, the motor turns at N ω)
---------------------------------------------------------------------
=====================  ==========================================================
electrical             L di/dt = V − R i − K_e N ω
torque                 τ_motor = K_t i,  wheel torque N K_t i (gearbox losses
                       folded into the friction below)
mechanics              J dω/dt = N K_t i − b ω − τ_c sgn ω        (slipping, ω ≠ 0)
stiction (Karnopp)     ω = 0 and dω/dt = 0 while |N K_t i| ≤ τ_s = stiction_ratio · τ_c
J (effective)          J = N² J_rotor + J_wheel + J_body(surface)
friction               b = b_drivetrain + b_surface,  τ_c = τ_c,drivetrain + τ_c,surface
ROTATE                 V = +V_s (full voltage)
STOP, ``coast``        H-bridge off: while i ≠ 0 the freewheel diodes clamp V = −V_s sgn i,
                       so i decays to 0 within ~L|i|/V_s (< 1 ms); then i ≡ 0.
STOP, ``brake``        terminals shorted, V = 0: back-EMF current brakes the wheel.
=====================  ==========================================================

Coasting assumes the back-EMF stays below V_s (so the diodes never regenerate), which holds
because no state exceeds the no-load speed V_s/(K_e N). Under coast the kinetic energy never
increases once the drive current has decayed, and from the steady ROTATE state it never
increases at all (the decaying current's torque stays below the friction it balanced).

The default STOP is ``coast``: the Critterbot firmware's STOP is velocity command 0 with the
H-bridge released, not a shorted motor (issue 3). The real log (``data/raw/critterbot/``)
is consistent with this: its current channel (a magnitude) reads exactly 0 on 87–94 % of the
command-0 steps of each wheel, whereas a braking motor carries |i| = K_e N ω / R ≈ 4.5 A at
cruise for as long as the wheel turns. The slow-down it shows (0.3–1 s from cruise) matches
the coasting model on wood (0.58 s to ω = 0, 7 steps to a zero reading).

The constants (motor, gearbox, encoder, surfaces), each with its unit and source, are
:class:`~horde.robot.wheel_params.WheelParams` and :data:`~horde.robot.wheel_params.SURFACES`
(:mod:`horde.robot.wheel_params`); this module re-exports them with the wheel itself.

Integration
-----------
Between regime changes (the friction sign, stick/slip, the coast current reaching 0) the
(i, ω) system is linear time-invariant, and each segment is solved in closed form with a 2×2
matrix exponential; the regime changes are found by sign checks on ``n_check`` sub-intervals
per control period and located by Illinois root-finding to 1e-13 s
(``horde.robot._wheel_kernels``). No step is taken that must resolve L/R. Measured against
``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-12, with inductance and event location) over
a 60-step ROTATE/STOP sequence on four surfaces and both STOP modes, the largest error at
control-step boundaries is ≈ 1e-11 rad/s in ω and ≈ 3e-10 A in i; the test asserts 1e-8
(``tests/test_wheel.py``). The wheel stops at exactly ω = 0 in the same control step as the
reference.

Sensing
-------
A quadrature encoder on the motor shaft with 64 counts per motor revolution (Pololu 37D
encoder), i.e. 64 N = 1920 counts per wheel revolution. The velocity reading is the tick
count per control step, ``floor`` of the accumulated count, so it is quantised; optional
relative noise scales the counts moved in a step by (1 + σ ε), ε ~ N(0, 1), as from
slip and encoder eccentricity. A wheel that does not move produces no edges, so it always
reads 0.

Stopping time convention
------------------------
The demon's question is q = ⟨r = 1, z = 0, γ = 1{reading ≠ 0}, π = STOP⟩. After STOP is taken
at time t, its return is the number k ≥ 1 of steps until the first reading of 0 at t + k,
counting that step (k = 1 if the very next reading is 0).
:func:`horde.robot.truth.empirical_stopping_steps` measures exactly this count in the simulator.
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
from horde.robot.wheel_params import (
    SURFACES,
    Surface,
    WheelParams,
    get_surface,
    make_params,
)

__all__ = [
    "LEVEL_EDGES_COUNTS_PER_S",
    "N_LEVELS",
    "ROTATE",
    "STOP",
    "SURFACES",
    "Surface",
    "WheelBatch",
    "WheelParams",
    "WheelState",
    "desired_mode",
    "encoder_ticks",
    "get_surface",
    "make_params",
    "rest_state",
    "steady_state",
    "step",
    "velocity_level",
]

STOP = 0
ROTATE = 1


# Speed edges (encoder counts per second) between velocity levels 1..7. Fixed in encoder
# units, not per surface: level 7 starts at 6000 counts/s ≈ 19.6 rad/s, below the slowest
# free-running speed of any surface (carpet, ≈ 26 rad/s), so full speed reads level 7
# everywhere, while one tick per 0.1 s (10 counts/s) reads level 1.
LEVEL_EDGES_COUNTS_PER_S: NDArray[np.float64] = np.array(
    [1000.0, 2000.0, 3000.0, 4000.0, 5000.0, 6000.0]
)
N_LEVELS = len(LEVEL_EDGES_COUNTS_PER_S) + 2
"""velocity levels: 0 (no tick), 1 (below the first edge), …, one above the last edge (8)"""

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


#: The kernel's parameter slots and the WheelParams attribute each holds.
_PARAM_SLOTS = {
    _k.P_V: "supply_voltage_v",
    _k.P_R: "resistance_ohm",
    _k.P_L: "inductance_h",
    _k.P_KE: "back_emf_v_s_per_rad",
    _k.P_KT: "torque_constant_nm_per_a",
    _k.P_N: "gear_ratio",
    _k.P_J: "inertia_kgm2",
    _k.P_B: "viscous_nms",
    _k.P_TC: "coulomb_torque_nm",
    _k.P_TS: "breakaway_torque_nm",
    _k.P_CPR: "counts_per_rev",
    _k.P_T: "control_period_s",
    _k.P_NCHECK: "n_check",
    _k.P_NOISE: "encoder_noise",
}


@functools.lru_cache(maxsize=64)
def _param_vector(params: WheelParams) -> FloatArray:
    p = np.empty(_k.N_PARAMS)
    for slot, name in _PARAM_SLOTS.items():
        p[slot] = getattr(params, name)
    p[_k.P_BRAKE] = 1.0 if params.stop_mode == "brake" else 0.0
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
    params: WheelParams,
    state: WheelState,
    action: Any,
    rng: np.random.Generator | None = None,
) -> tuple[WheelState, IntArray]:
    """Advance B wheels by one control period: the pure batched core.

    Args:
      params: one parameter set for the whole batch (pass other params to switch surface).
      state: :class:`WheelState` with fields of shape (B,), at time t.
      action: (B,) ints or a scalar, ``STOP`` or ``ROTATE``, held during (t, t + T].
      rng: source of encoder noise; required only if ``params.encoder_noise > 0``.

    Returns:
      (state_tp1, ticks_tp1): the state at t + T and the encoder reading over the period,
      (B,) int64 counts (the velocity reading).
    """
    w = np.array(state.wheel_speed, dtype=np.float64)
    if w.ndim != 1:
        raise ValueError(f"state.wheel_speed must have shape (B,), got {w.shape}")
    b = w.shape[0]
    i = np.array(state.current, dtype=np.float64)
    res = np.array(state.encoder_residual, dtype=np.float64)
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
    """Encoder reading for wheel angles travelled in one step (the sensing alone).

    counts = angle · CPR/2π · (1 + σ ε); ticks = ⌊residual + counts⌋; residual' = the rest.
    Returns (ticks, residual_tp1). :func:`step` does the same inside the compiled kernel.
    """
    angle = np.asarray(angle_rad, dtype=np.float64)
    res = np.asarray(residual, dtype=np.float64)
    eps = _noise_draws(params, angle.shape[0] if angle.ndim else 1, rng).reshape(angle.shape)
    pos = res + angle * (params.counts_per_rev / (2.0 * math.pi)) * (
        1.0 + params.encoder_noise * eps
    )
    ticks = np.floor(pos)
    return ticks.astype(np.int64), pos - ticks


def velocity_level(ticks: Any, control_period_s: float = 0.1) -> Any:
    """Velocity level in 0..7 of encoder readings (ticks per control step).

    Level 0 iff the reading is 0 (no motion seen); otherwise 1 + the number of edges of
    :data:`LEVEL_EDGES_COUNTS_PER_S` that |ticks|/T reaches. Works on scalars and arrays.
    """
    check_number("control_period_s", control_period_s, 0.0, open_low=True)
    t = np.asarray(ticks)
    speed = np.abs(t) / control_period_s
    lev = 1 + np.searchsorted(LEVEL_EDGES_COUNTS_PER_S, speed, side="right")
    out = np.where(t == 0, 0, lev).astype(np.int64)
    return int(out) if out.ndim == 0 else out


def desired_mode(step_index: Any, rotate_steps: int = 50, stop_steps: int = 50) -> Any:
    """The seed's square wave m_spinning: ROTATE for ``rotate_steps``, then STOP for
    ``stop_steps`` (5 s each at 10 Hz), starting with ROTATE at step 0."""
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

    Args:
      surface: a name in :data:`SURFACES` or a :class:`Surface`; the same for the whole batch.
      batch_size: B.
      rng: a Generator or a seed for the encoder noise.
      **overrides: :class:`WheelParams` or :class:`Surface` fields, e.g. ``control_period_s``
        (seconds per step, default 0.1) and ``encoder_noise`` (relative σ, default 0).

    ``step(actions)`` runs one control period of the same compiled kernel as :func:`step` on
    preallocated arrays and returns (ticks, levels, info); arrays returned are reused by the
    next call, so copy them to keep them.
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
        b = self.batch_size
        self._w = np.zeros(b)
        self._i = np.zeros(b)
        self._res = np.zeros(b)
        self._zeros = np.zeros(b)
        self._ticks = np.zeros(b, dtype=np.int64)
        self._levels = np.zeros(b, dtype=np.int64)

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
        s = rest_state(self.batch_size) if state is None else state
        self._w[:] = s.wheel_speed
        self._i[:] = s.current
        self._res[:] = s.encoder_residual
        self._ticks[:] = 0
        self._levels[:] = 0

    def step(self, actions: Any) -> tuple[IntArray, IntArray, dict[str, FloatArray]]:
        """One control period; returns (ticks, levels, {"wheel_speed", "current"})."""
        a = np.asarray(actions)
        if a.shape != (self.batch_size,) or a.dtype != np.int64 or a.min() < 0 or a.max() > 1:
            # broadcasts a scalar, or raises before any wheel is stepped
            a = _as_actions(actions, self.batch_size)
        eps = (
            self._zeros
            if self.params.encoder_noise == 0.0
            else self.rng.standard_normal(self.batch_size)
        )
        _k.step_batch(
            self._i,
            self._w,
            self._res,
            a,
            eps,
            self._p,
            LEVEL_EDGES_COUNTS_PER_S,
            self._ticks,
            self._levels,
        )
        return self._ticks, self._levels, {"wheel_speed": self._w, "current": self._i}

    def _arrays(self) -> dict[str, NDArray[Any]]:
        return {
            "wheel_speed": self._w,
            "current": self._i,
            "encoder_residual": self._res,
            "ticks": self._ticks,
            "levels": self._levels,
        }

    def get_state(self) -> FlatState:
        """Everything a checkpoint needs to go on (:mod:`horde._state`): the wheels'
        physical state, the last reading and the noise generator's state. The parameters
        (surface, control period, noise) are settings: the caller rebuilds them."""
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
