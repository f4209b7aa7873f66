"""The wheel's constants (motor, gearbox, encoder, control) and the surfaces under it.

Each constant has its unit in its name and its source (a datasheet, the real log) or the word
"assumed"; the equations they enter are in :mod:`horde.robot.wheel`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from horde._checks import check_number

__all__ = ["STOP_MODES", "SURFACES", "Surface", "WheelParams", "get_surface", "make_params"]

STOP_MODES = ("coast", "brake")


@dataclass(frozen=True)
class Surface:
    """What the floor (or the air) adds at the wheel: on the floor the wheel drags its share of
    the robot's body (reflected inertia, rolling resistance); suspended, nothing."""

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
        for name in ("body_inertia_kgm2", "coulomb_torque_nm", "viscous_nms"):
            check_number(name, getattr(self, name), 0.0)


# Sources: body share (m/3) r² of one of three omni-wheels, m = 4.5 kg, r = 0.05 m (assumed);
# wood's rolling resistance is calibrated to a 0.6 s stop from cruise, inside the real log's
# 0.3–1 s (data/raw/critterbot/README.md); the others are assumed relative to wood.
_BODY_SHARE_KGM2 = 4.5 / 3.0 * 0.05**2
SURFACES: dict[str, Surface] = {
    s.name: s
    for s in (
        Surface("wood", _BODY_SHARE_KGM2, 0.29, 0.0, "calibrated to the log's 0.3–1 s stop"),
        Surface("carpet", _BODY_SHARE_KGM2, 0.45, 0.002, "assumed: 1.5× wood, pile damping"),
        Surface("low_friction", _BODY_SHARE_KGM2, 0.10, 0.0, "assumed: 1/3 of wood (tile, ice)"),
        Surface("suspended", 0.0, 0.0, 0.0, "lifted: 'greatly reduced friction and inertia'"),
    )
}


# Pololu 37D 12 V: R = 12 V / 5.5 A stall; K_e = (V_s − R i_free)/ω_free, 10 000 RPM, 0.15 A.
_R_POLOLU_OHM = 12.0 / 5.5
_KE_POLOLU_V_S = (12.0 - 0.15 * _R_POLOLU_OHM) / (10_000.0 * 2.0 * math.pi / 60.0)
_NO_LOAD_TORQUE_WHEEL_NM = 30.0 * _KE_POLOLU_V_S * 0.15  # N K_t i_free at the 30:1 output
_NO_LOAD_SPEED_WHEEL_RAD_S = 330.0 * 2.0 * math.pi / 60.0


_POSITIVE = (
    "supply_voltage_v resistance_ohm inductance_h back_emf_v_s_per_rad torque_constant_nm_per_a "
    "gear_ratio rotor_inertia_kgm2 wheel_inertia_kgm2 encoder_cpr_motor control_period_s"
).split()


@dataclass(frozen=True)
class WheelParams:
    """Motor, gearbox, encoder and control constants, plus the surface under the wheel.

    Pololu 30:1 Metal Gearmotor 37D 12 V, 64 CPR encoder (item #4752, pololu.com/product/1442):
    10 000 RPM and 0.15 A free-run at the motor, 5.5 A stall. It matches the Critterbot log
    (free speed ≈ 106 counts per 10 ms, firmware clamp ±100; data/raw/critterbot/README.md).
    """

    surface: Surface = field(default_factory=lambda: SURFACES["wood"])
    """The surface under the wheel; :data:`SURFACES` holds the named ones."""
    supply_voltage_v: float = 12.0
    """Full (ROTATE) voltage V_s [V] (Pololu 37D rating)."""
    resistance_ohm: float = _R_POLOLU_OHM
    """Armature resistance R [Ω] = V_s / 5.5 A stall (Pololu 37D)."""
    inductance_h: float = 1.0e-3
    """Armature inductance L [H]; assumed (typical of 35 mm can motors), L/R ≈ 0.46 ms."""
    back_emf_v_s_per_rad: float = _KE_POLOLU_V_S
    """K_e [V s/rad] = (V_s − R i_free) / ω_free, ω_free = 10 000 RPM (Pololu 37D)."""
    torque_constant_nm_per_a: float = _KE_POLOLU_V_S
    """K_t [N m/A]; equal to K_e in SI units for an ideal PM DC motor."""
    gear_ratio: float = 30.0
    """N, motor turns per wheel turn (Pololu 37D 30:1)."""
    rotor_inertia_kgm2: float = 3.0e-6
    """J_rotor [kg m²] at the motor shaft; assumed: ½ m r² of a 60 g, 10 mm armature."""
    wheel_inertia_kgm2: float = 1.5e-4
    """J_wheel [kg m²]; assumed: a 0.1 kg omni-wheel of radius 0.05 m, 0.6 m r²."""
    drivetrain_coulomb_nm: float = 0.7 * _NO_LOAD_TORQUE_WHEEL_NM
    """τ_c of brushes and gearbox [N m]: 70 % (assumed) of no-load N K_t i_free (Pololu 37D)."""
    drivetrain_viscous_nms: float = 0.3 * _NO_LOAD_TORQUE_WHEEL_NM / _NO_LOAD_SPEED_WHEEL_RAD_S
    """b of the drivetrain at the wheel [N m s/rad]: the other 30 % over 330 RPM (Pololu 37D)."""
    stiction_ratio: float = 1.3
    """τ_s / τ_c, breakaway over sliding friction; assumed (typical dry contact)."""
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
        for name in _POSITIVE:
            check_number(name, getattr(self, name), 0.0, open_low=True)
        for name in ("drivetrain_coulomb_nm", "drivetrain_viscous_nms", "encoder_noise"):
            check_number(name, getattr(self, name), 0.0)
        check_number("stiction_ratio", self.stiction_ratio, 1.0)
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
        n, kt, r = self.gear_ratio, self.torque_constant_nm_per_a, self.resistance_ohm
        stall = n * kt * self.supply_voltage_v / r
        if stall <= self.breakaway_torque_nm:
            return 0.0
        return (stall - self.coulomb_torque_nm) / (
            self.viscous_nms + n * n * kt * self.back_emf_v_s_per_rad / r
        )

    @property
    def free_current_a(self) -> float:
        """Steady current under ROTATE [A]."""
        w = self.free_speed_rad_s
        ke_n_w = 0.0 if w == 0.0 else self.back_emf_v_s_per_rad * self.gear_ratio * w
        return (self.supply_voltage_v - ke_n_w) / self.resistance_ohm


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
