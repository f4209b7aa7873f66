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

Integration
-----------
Between regime changes (the friction sign, stick/slip, the coast current reaching 0) the
(i, ω) system is linear time-invariant, and each segment is solved in closed form with a 2×2
matrix exponential; the regime changes are found by sign checks on ``n_check`` sub-intervals
per control period and located by Illinois root-finding to 1e-13 s
(``horde._wheel_kernels``). No step is taken that must resolve L/R. Measured against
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
:func:`horde.truth.empirical_stopping_steps` measures exactly this count in the simulator.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from horde import _wheel_kernels as _k

__all__ = [
    "LEVEL_EDGES_COUNTS_PER_S",
    "N_LEVELS",
    "ROTATE",
    "STOP",
    "STOP_MODES",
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

STOP_MODES = ("coast", "brake")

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


def _check_finite(name: str, value: float) -> None:
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")


def _check_positive(name: str, value: float) -> None:
    _check_finite(name, value)
    if value <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")


def _check_nonnegative(name: str, value: float) -> None:
    _check_finite(name, value)
    if value < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")


@dataclass(frozen=True)
class Surface:
    """What the floor (or the air) adds at the wheel.

    On the floor the wheel drags its share of the robot's body: a reflected inertia and a
    rolling resistance (tyre and the omni-wheel rollers scrubbing). Suspended, it adds nothing.
    """

    name: str
    body_inertia_kgm2: float
    """Share of the robot's body inertia reflected to this wheel [kg m²]."""
    coulomb_torque_nm: float
    """Rolling resistance as a Coulomb torque at the wheel [N m]."""
    viscous_nms: float
    """Speed-proportional drag at the wheel [N m s/rad]."""
    source: str = ""
    """Where the numbers come from."""

    def __post_init__(self) -> None:
        _check_nonnegative("body_inertia_kgm2", self.body_inertia_kgm2)
        _check_nonnegative("coulomb_torque_nm", self.coulomb_torque_nm)
        _check_nonnegative("viscous_nms", self.viscous_nms)


# Robot body: 4.5 kg (assumed: a ~0.5 m battery-powered three-wheeled base), three omni-wheels
# of radius 0.05 m (assumed), so one wheel carries about (m/3) r² = 1.5 · 0.05² kg m².
_ROBOT_MASS_KG = 4.5
_WHEEL_RADIUS_M = 0.05
_BODY_SHARE_KGM2 = _ROBOT_MASS_KG / 3.0 * _WHEEL_RADIUS_M**2

SURFACES: dict[str, Surface] = {
    "wood": Surface(
        "wood",
        body_inertia_kgm2=_BODY_SHARE_KGM2,
        coulomb_torque_nm=0.29,
        viscous_nms=0.0,
        source=(
            "body share (m/3) r² with m = 4.5 kg, r = 0.05 m (assumed); rolling resistance "
            "calibrated so a wheel slows from cruise to 0 in ≈ 0.6 s, inside the 0.3–1 s the "
            "real Critterbot log shows on its floor (data/raw/critterbot/README.md)"
        ),
    ),
    "carpet": Surface(
        "carpet",
        body_inertia_kgm2=_BODY_SHARE_KGM2,
        coulomb_torque_nm=0.45,
        viscous_nms=0.002,
        source=(
            "same body share as wood; rolling resistance ≈ 1.5× wood and a little pile "
            "damping (assumed: tyres sink into the pile), giving the fastest stop"
        ),
    ),
    "low_friction": Surface(
        "low_friction",
        body_inertia_kgm2=_BODY_SHARE_KGM2,
        coulomb_torque_nm=0.10,
        viscous_nms=0.0,
        source=(
            "same body share as wood; rolling resistance ≈ 1/3 of wood (assumed: polished "
            "tile or the seed's 'ice' example)"
        ),
    ),
    "suspended": Surface(
        "suspended",
        body_inertia_kgm2=0.0,
        coulomb_torque_nm=0.0,
        viscous_nms=0.0,
        source=(
            "robot lifted: the wheel turns only itself and the drivetrain (seed paper: "
            "'greatly reduced friction and inertia')"
        ),
    ),
}


# Pololu 37D 12 V motor: K_e = (V_s − R i_free)/ω_free with 10 000 RPM and 0.15 A free-run,
# R = 12 V / 5.5 A stall.
_R_POLOLU_OHM = 12.0 / 5.5
_KE_POLOLU_V_S = (12.0 - 0.15 * _R_POLOLU_OHM) / (10_000.0 * 2.0 * math.pi / 60.0)
_NO_LOAD_TORQUE_WHEEL_NM = 30.0 * _KE_POLOLU_V_S * 0.15  # N K_t i_free at the 30:1 output
_NO_LOAD_SPEED_WHEEL_RAD_S = 330.0 * 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class WheelParams:
    """Motor, gearbox, encoder and control constants, plus the surface under the wheel.

    Motor and encoder: Pololu 30:1 Metal Gearmotor 37D 12 V with 64 CPR encoder (item #4752;
    pololu.com/product/1442 family table): at 12 V, 10 000 RPM and 0.15 A free-run at the motor
    (330 RPM at the 30:1 output), 5.5 A stall. The Critterbot's own motors are not public; this
    gearmotor matches the log's magnitudes (free speed ≈ 106 counts per 10 ms, the public
    firmware's setpoint clamp of ±100 clicks per 10 ms; data/raw/critterbot/README.md).
    """

    surface: Surface = field(default_factory=lambda: SURFACES["wood"])
    """The surface under the wheel; :data:`SURFACES` holds the named ones."""
    supply_voltage_v: float = 12.0
    """Full (ROTATE) voltage V_s [V]; the gearmotor's rated voltage (Pololu 37D)."""
    resistance_ohm: float = _R_POLOLU_OHM
    """Armature resistance R [Ω] = V_s / stall current 5.5 A (Pololu 37D 12 V)."""
    inductance_h: float = 1.0e-3
    """Armature inductance L [H]; assumed (not in the datasheet; typical of 35 mm can
    motors), L/R ≈ 0.46 ms."""
    back_emf_v_s_per_rad: float = _KE_POLOLU_V_S
    """K_e [V s/rad] = (V_s − R i_free) / ω_free with ω_free = 10 000 RPM (Pololu 37D)."""
    torque_constant_nm_per_a: float = _KE_POLOLU_V_S
    """K_t [N m/A]; equal to K_e in SI units for an ideal PM DC motor."""
    gear_ratio: float = 30.0
    """N, motor turns per wheel turn (Pololu 37D 30:1)."""
    rotor_inertia_kgm2: float = 3.0e-6
    """J_rotor [kg m²] at the motor shaft; assumed (not published): ≈ ½ m r² of a 60 g,
    10 mm-radius armature in the 34.5 mm can."""
    wheel_inertia_kgm2: float = 1.5e-4
    """J_wheel [kg m²]; assumed: a 0.1 kg omni-wheel of radius 0.05 m, 0.6 m r²."""
    drivetrain_coulomb_nm: float = 0.7 * _NO_LOAD_TORQUE_WHEEL_NM
    """τ_c of motor brushes and gearbox at the wheel [N m]: 70 % of the no-load torque
    N K_t i_free (i_free = 0.15 A, Pololu 37D); the 70/30 Coulomb/viscous split is assumed."""
    drivetrain_viscous_nms: float = 0.3 * _NO_LOAD_TORQUE_WHEEL_NM / _NO_LOAD_SPEED_WHEEL_RAD_S
    """b of the drivetrain at the wheel [N m s/rad]: the other 30 % of the no-load torque,
    divided by the no-load wheel speed 330 RPM (Pololu 37D)."""
    stiction_ratio: float = 1.3
    """τ_s / τ_c, breakaway over sliding friction; assumed (typical dry-contact ratio)."""
    encoder_cpr_motor: float = 64.0
    """Encoder counts per motor revolution, quadrature (Pololu 37D encoder)."""
    control_period_s: float = 0.1
    """Control period [s]: the seed's 10 Hz."""
    stop_mode: str = "coast"
    """``coast`` (H-bridge off; the Critterbot firmware's STOP) or ``brake`` (shorted)."""
    encoder_noise: float = 0.0
    """Relative std σ of the counts moved per step (0 = noiseless)."""
    n_check: int = 8
    """Sub-intervals per control period on which regime changes are looked for."""

    def __post_init__(self) -> None:
        if not isinstance(self.surface, Surface):
            raise ValueError(f"surface must be a Surface, got {self.surface!r}")
        for name in (
            "supply_voltage_v",
            "resistance_ohm",
            "inductance_h",
            "back_emf_v_s_per_rad",
            "torque_constant_nm_per_a",
            "gear_ratio",
            "rotor_inertia_kgm2",
            "wheel_inertia_kgm2",
            "encoder_cpr_motor",
            "control_period_s",
        ):
            _check_positive(name, getattr(self, name))
        for name in ("drivetrain_coulomb_nm", "drivetrain_viscous_nms", "encoder_noise"):
            _check_nonnegative(name, getattr(self, name))
        _check_finite("stiction_ratio", self.stiction_ratio)
        if self.stiction_ratio < 1.0:
            raise ValueError(f"stiction_ratio must be >= 1, got {self.stiction_ratio!r}")
        if self.stop_mode not in STOP_MODES:
            raise ValueError(f"stop_mode must be one of {STOP_MODES}, got {self.stop_mode!r}")
        if int(self.n_check) != self.n_check or self.n_check < 1:
            raise ValueError(f"n_check must be a positive integer, got {self.n_check!r}")

    @property
    def inertia_kgm2(self) -> float:
        """J = N² J_rotor + J_wheel + J_body [kg m²]."""
        return (
            self.gear_ratio**2 * self.rotor_inertia_kgm2
            + self.wheel_inertia_kgm2
            + self.surface.body_inertia_kgm2
        )

    @property
    def coulomb_torque_nm(self) -> float:
        """Total sliding friction τ_c at the wheel [N m]."""
        return self.drivetrain_coulomb_nm + self.surface.coulomb_torque_nm

    @property
    def viscous_nms(self) -> float:
        """Total viscous coefficient b at the wheel [N m s/rad]."""
        return self.drivetrain_viscous_nms + self.surface.viscous_nms

    @property
    def breakaway_torque_nm(self) -> float:
        """τ_s = stiction_ratio · τ_c [N m]."""
        return self.stiction_ratio * self.coulomb_torque_nm

    @property
    def counts_per_rev(self) -> float:
        """Encoder counts per wheel revolution."""
        return self.encoder_cpr_motor * self.gear_ratio

    @property
    def free_speed_rad_s(self) -> float:
        """Analytic steady ω under ROTATE: N K_t (V_s − K_e N ω)/R = b ω + τ_c."""
        n, kt, ke, r = (
            self.gear_ratio,
            self.torque_constant_nm_per_a,
            self.back_emf_v_s_per_rad,
            self.resistance_ohm,
        )
        stall = n * kt * self.supply_voltage_v / r
        if stall <= self.breakaway_torque_nm:
            return 0.0
        return (stall - self.coulomb_torque_nm) / (self.viscous_nms + n * n * kt * ke / r)

    @property
    def free_current_a(self) -> float:
        """Steady current under ROTATE [A]."""
        w = self.free_speed_rad_s
        if w == 0.0:
            return self.supply_voltage_v / self.resistance_ohm
        return (
            self.supply_voltage_v - self.back_emf_v_s_per_rad * self.gear_ratio * w
        ) / self.resistance_ohm


def get_surface(surface: str | Surface) -> Surface:
    """The named surface, or ``surface`` itself; an unknown name lists the known ones."""
    if isinstance(surface, Surface):
        return surface
    try:
        return SURFACES[surface]
    except (KeyError, TypeError):
        raise ValueError(f"surface must be one of {sorted(SURFACES)}, got {surface!r}") from None


_PARAM_FIELDS = frozenset(f.name for f in dataclasses.fields(WheelParams)) - {"surface"}
_SURFACE_FIELDS = frozenset(f.name for f in dataclasses.fields(Surface)) - {"name"}


def make_params(surface: str | Surface = "wood", **overrides: Any) -> WheelParams:
    """Parameters on a named surface; keyword overrides may name WheelParams or Surface fields.

    >>> make_params("suspended", control_period_s=0.05, stop_mode="brake").stop_mode
    'brake'
    """
    surf = get_surface(surface)
    surf_over = {k: overrides.pop(k) for k in list(overrides) if k in _SURFACE_FIELDS}
    unknown = set(overrides) - _PARAM_FIELDS
    if unknown:
        raise ValueError(
            f"unknown parameter(s) {sorted(unknown)}; known: "
            f"{sorted(_PARAM_FIELDS | _SURFACE_FIELDS)}"
        )
    if surf_over:
        surf = dataclasses.replace(surf, **surf_over)
    return WheelParams(surface=surf, **overrides)


#: The kernel's parameter slots and the WheelParams attribute each holds.
_PARAM_SLOTS = {
    _k.P_V: "supply_voltage_v", _k.P_R: "resistance_ohm", _k.P_L: "inductance_h",
    _k.P_KE: "back_emf_v_s_per_rad", _k.P_KT: "torque_constant_nm_per_a", _k.P_N: "gear_ratio",
    _k.P_J: "inertia_kgm2", _k.P_B: "viscous_nms", _k.P_TC: "coulomb_torque_nm",
    _k.P_TS: "breakaway_torque_nm", _k.P_CPR: "counts_per_rev", _k.P_T: "control_period_s",
    _k.P_NCHECK: "n_check", _k.P_NOISE: "encoder_noise",
}  # fmt: skip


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
    _check_positive("control_period_s", control_period_s)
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
        if isinstance(batch_size, bool) or not isinstance(batch_size, (int, np.integer)):
            raise TypeError(f"batch_size must be a positive int, got {batch_size!r}")
        if batch_size < 1:
            raise ValueError(f"batch_size must be a positive integer, got {batch_size!r}")
        self.batch_size = int(batch_size)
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
            self._i, self._w, self._res, a, eps, self._p, LEVEL_EDGES_COUNTS_PER_S,
            self._ticks, self._levels,
        )  # fmt: skip
        return self._ticks, self._levels, {"wheel_speed": self._w, "current": self._i}

    def get_state(self) -> dict[str, Any]:
        """Everything a checkpoint needs to go on (:mod:`horde.state_checkpoint`): the wheels'
        physical state, the last reading and the noise generator's state. The parameters
        (surface, control period, noise) are settings: the caller rebuilds them."""
        from horde._state import rng_state

        return {
            "wheel_speed": self._w, "current": self._i, "encoder_residual": self._res,
            "ticks": self._ticks, "levels": self._levels, "rng": rng_state(self.rng),
        }  # fmt: skip

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`get_state`'s result (a batch of the same size and settings)."""
        from horde._state import restore_array, set_rng_state

        for key, target in (("wheel_speed", self._w), ("current", self._i),
                            ("encoder_residual", self._res), ("ticks", self._ticks),
                            ("levels", self._levels)):  # fmt: skip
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


def __getattr__(name: str) -> Any:
    """``horde.wheel.empirical_stopping_steps`` and ``StoppingTime`` now live in
    :mod:`horde.truth`; they are forwarded so that older imports keep working."""
    if name in ("empirical_stopping_steps", "StoppingTime"):
        from horde import truth

        return getattr(truth, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
