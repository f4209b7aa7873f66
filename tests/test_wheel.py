"""Tests of the wheel physics, the encoder, the levels and the empirical stopping time."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from horde.robot import wheel as W
from horde.robot.truth import empirical_stopping_steps
from horde.robot.wheel import ROTATE, STOP


# --- an independent reference: scipy's adaptive integrator with event location -------------
def _reference(params: W.WheelParams, actions, i0=0.0, w0=0.0):
    """(i, ω, θ) at every control boundary, integrated by solve_ivp (DOP853, rtol 1e-12).

    Written from the equations in horde.robot.wheel's docstring, not from the kernel: the regimes
    are stuck (ω = 0, |N K_t i| ≤ τ_s), slipping, and coasting with i = 0.
    """
    vs, r, ell = params.supply_voltage_v, params.resistance_ohm, params.inductance_h
    ke, kt, n = params.back_emf_v_s_per_rad, params.torque_constant_nm_per_a, params.gear_ratio
    jj, b, tc, ts = (
        params.inertia_kgm2,
        params.viscous_nms,
        params.coulomb_torque_nm,
        params.breakaway_torque_nm,
    )
    period = params.control_period_s
    tol = {"rtol": 1e-12, "atol": 1e-13, "method": "DOP853"}
    i, w = i0, w0
    out = []
    for a in actions:
        rotate = a == ROTATE
        coast = not rotate and params.stop_mode == "coast"
        t, theta, broke = 0.0, 0.0, False
        while period - t > 1e-15:
            if coast and i == 0.0:
                if w == 0.0:
                    break
                s = math.copysign(1.0, w)

                def ev_w(_t, y):
                    return y[0]

                ev_w.terminal, ev_w.direction = True, -s  # type: ignore[attr-defined]
                sol = solve_ivp(
                    lambda _t, y, s=s: [(-b * y[0] - s * tc) / jj, y[0]],
                    (t, period),
                    [w, theta],
                    events=ev_w,
                    **tol,
                )
                w, theta, t = sol.y[0, -1], sol.y[1, -1], sol.t[-1]
                if sol.status == 1:
                    w = 0.0
                continue
            v = vs if rotate else (0.0 if not coast else -vs * math.copysign(1.0, i))
            if w == 0.0 and abs(n * kt * i) <= ts and not broke:

                def ev_i(_t, y, coast=coast):
                    return y[0] if coast else abs(n * kt * y[0]) - ts

                ev_i.terminal = True  # type: ignore[attr-defined]
                ev_i.direction = -math.copysign(1.0, i) if coast else 1.0  # type: ignore[attr-defined]
                sol = solve_ivp(
                    lambda _t, y, v=v: [(v - r * y[0]) / ell], (t, period), [i], events=ev_i, **tol
                )
                i, t = sol.y[0, -1], sol.t[-1]
                if sol.status == 1:
                    if coast:
                        i = 0.0
                    else:
                        broke = True
                continue
            broke = False
            s = math.copysign(1.0, w) if w != 0.0 else math.copysign(1.0, i)
            i_sign = math.copysign(1.0, i)

            def f(_t, y, v=v, s=s):
                return [
                    (v - r * y[0] - ke * n * y[1]) / ell,
                    (n * kt * y[0] - b * y[1] - s * tc) / jj,
                    y[1],
                ]

            def ev_slip_w(_t, y):
                return y[1]

            ev_slip_w.terminal, ev_slip_w.direction = True, -s  # type: ignore[attr-defined]
            events = [ev_slip_w]
            if coast:

                def ev_slip_i(_t, y):
                    return y[0]

                ev_slip_i.terminal, ev_slip_i.direction = True, -i_sign  # type: ignore[attr-defined]
                events.append(ev_slip_i)
            sol = solve_ivp(f, (t, period), [i, w, theta], events=events, **tol)
            i, w, theta, t = sol.y[0, -1], sol.y[1, -1], sol.y[2, -1], sol.t[-1]
            if sol.status == 1:
                if len(sol.t_events[0]):
                    w = 0.0
                if coast and len(sol.t_events[1]):
                    i = 0.0
        out.append((i, w, theta))
    return np.array(out)


def _simulate(params, actions, i0=0.0, w0=0.0):
    state = W.WheelState(np.array([w0]), np.array([i0]), np.array([0.0]))
    out = []
    for a in actions:
        state, _ = W.step(params, state, np.array([a]))
        out.append((state.current[0], state.wheel_speed[0]))
    return np.array(out)


SEQUENCE = [ROTATE] * 12 + [STOP] * 28 + [ROTATE] * 3 + [STOP] * 3 + [ROTATE] * 2 + [STOP] * 12


@pytest.mark.parametrize(
    ("surface", "stop_mode"),
    [
        ("wood", "coast"),
        ("suspended", "coast"),
        ("low_friction", "coast"),
        ("carpet", "brake"),
        ("wood", "brake"),
    ],
)
def test_matches_solve_ivp_over_rotate_stop_sequence(surface, stop_mode):
    params = W.make_params(surface, stop_mode=stop_mode)
    ref = _reference(params, SEQUENCE)
    sim = _simulate(params, SEQUENCE)
    # Measured: max |Δω| ≈ 1e-11 rad/s and |Δi| ≈ 3e-10 A (wood, brake); bound tested: 1e-8.
    np.testing.assert_allclose(sim[:, 0], ref[:, 0], atol=1e-8, rtol=0)
    np.testing.assert_allclose(sim[:, 1], ref[:, 1], atol=1e-8, rtol=0)
    # The wheel truly comes to rest (exactly 0) where the reference found the stop.
    np.testing.assert_array_equal(sim[:, 1] == 0.0, ref[:, 1] == 0.0)


def test_encoder_counts_match_reference_angle():
    params = W.make_params("wood")
    ref = _reference(params, SEQUENCE)
    state = W.rest_state(1)
    ticks = []
    for a in SEQUENCE:
        state, tk = W.step(params, state, a)
        ticks.append(tk[0])
    counts_ref = np.cumsum(ref[:, 2]) * params.counts_per_rev / (2 * math.pi)
    np.testing.assert_allclose(np.cumsum(ticks), np.floor(counts_ref), atol=1)
    assert np.sum(ticks) == np.floor(counts_ref[-1] + 1e-9)


@pytest.mark.parametrize("surface", sorted(W.SURFACES))
def test_free_running_speed_equals_analytic(surface):
    params = W.make_params(surface)
    batch = W.WheelBatch(surface, 1)
    for _ in range(100):
        batch.step(np.array([ROTATE]))
    # Independent steady state: solve R i + K_e N ω = V and N K_t i = b ω + τ_c.
    a = np.array(
        [
            [params.resistance_ohm, params.back_emf_v_s_per_rad * params.gear_ratio],
            [params.gear_ratio * params.torque_constant_nm_per_a, -params.viscous_nms],
        ]
    )
    i_ss, w_ss = np.linalg.solve(a, [params.supply_voltage_v, params.coulomb_torque_nm])
    assert batch.wheel_speed[0] == pytest.approx(w_ss, rel=1e-9)
    assert batch.current[0] == pytest.approx(i_ss, rel=1e-7)
    assert params.free_speed_rad_s == pytest.approx(w_ss, rel=1e-12)


@pytest.mark.parametrize("surface", sorted(W.SURFACES))
def test_full_speed_reads_top_level_on_every_surface(surface):
    batch = W.WheelBatch(surface, 1)
    for _ in range(60):
        ticks, level, _ = batch.step(np.array([ROTATE]))
    assert level[0] == 7
    assert W.velocity_level(ticks[0]) == 7


def test_velocity_level_hand_values():
    assert W.velocity_level(0) == 0
    assert W.velocity_level(1) == 1  # the slowest nonzero reading, 10 counts/s at 10 Hz
    assert W.velocity_level(-1) == 1
    assert W.velocity_level(99) == 1  # 990 counts/s
    assert W.velocity_level(100) == 2  # 1000 counts/s
    assert W.velocity_level(599) == 6
    assert W.velocity_level(600) == 7
    assert W.velocity_level(5000) == 7
    assert W.velocity_level(50, control_period_s=0.05) == 2
    np.testing.assert_array_equal(W.velocity_level(np.array([0, 1, 250, 900])), [0, 1, 3, 7])


def test_kernel_levels_equal_velocity_level():
    batch = W.WheelBatch("wood", 3)
    for k in range(40):
        ticks, levels, _ = batch.step(np.array([ROTATE, k % 2, STOP]))
        np.testing.assert_array_equal(levels, W.velocity_level(ticks))


def test_encoder_ticks_hand_values():
    params = W.make_params("wood")
    cpr = params.counts_per_rev
    assert cpr == 1920.0
    ticks, res = W.encoder_ticks(
        params, np.array([2 * math.pi, 0.0, -2 * math.pi / cpr * 0.5]), np.array([0.0, 0.7, 0.25])
    )
    np.testing.assert_array_equal(ticks, [1920, 0, -1])
    np.testing.assert_allclose(res, [0.0, 0.7, 0.75])
    # A half count carried twice makes one tick.
    t1, r1 = W.encoder_ticks(params, np.array([math.pi / cpr]), np.array([0.0]))
    t2, _ = W.encoder_ticks(params, np.array([math.pi / cpr]), r1)
    assert (t1[0], t2[0]) == (0, 1)


def test_desired_mode_square_wave():
    modes = W.desired_mode(np.arange(201))
    assert np.all(modes[:50] == ROTATE) and np.all(modes[50:100] == STOP)
    assert modes[100] == ROTATE and modes[200] == ROTATE
    assert W.desired_mode(3, rotate_steps=2, stop_steps=3) == STOP
    assert W.desired_mode(5, rotate_steps=2, stop_steps=3) == ROTATE
    with pytest.raises(ValueError, match="rotate_steps"):
        W.desired_mode(0, rotate_steps=0, stop_steps=0)


def test_coast_kinetic_energy_never_increases():
    # Fine control steps so the check sees inside the seed's 0.1 s period.
    params = W.make_params("low_friction", control_period_s=0.002)
    batch = W.WheelBatch(params.surface, 1, control_period_s=0.002)
    batch.reset(W.steady_state(params, 1))
    ke = [0.5 * params.inertia_kgm2 * batch.wheel_speed[0] ** 2]
    for _ in range(1500):
        batch.step(np.array([STOP]))
        ke.append(0.5 * params.inertia_kgm2 * batch.wheel_speed[0] ** 2)
    assert np.all(np.diff(ke) <= 0.0)
    assert ke[-1] == 0.0
    assert batch.current[0] == 0.0  # the H-bridge is off


@settings(max_examples=25, deadline=None)
@given(
    w0=st.floats(-40.0, 40.0),
    surface=st.sampled_from(sorted(W.SURFACES)),
)
def test_coast_from_any_speed_decelerates_to_rest(w0, surface):
    params = W.make_params(surface)
    state = W.WheelState(np.array([w0]), np.array([0.0]), np.array([0.0]))
    speeds = [abs(w0)]
    for _ in range(60):
        state, _ = W.step(params, state, STOP)
        speeds.append(abs(state.wheel_speed[0]))
    assert np.all(np.diff(speeds) <= 0.0)
    assert speeds[-1] == 0.0


def test_stiction_holds_a_wheel_below_breakaway():
    base = W.make_params("wood")
    # Stall torque N K_t V/R just below τ_s: the wheel at rest must not move.
    v_hold = (
        0.95
        * base.breakaway_torque_nm
        * base.resistance_ohm
        / (base.gear_ratio * base.torque_constant_nm_per_a)
    )
    params = W.make_params("wood", supply_voltage_v=v_hold)
    state = W.rest_state(1)
    for _ in range(30):
        state, ticks = W.step(params, state, ROTATE)
        assert state.wheel_speed[0] == 0.0 and ticks[0] == 0
    assert state.current[0] == pytest.approx(v_hold / base.resistance_ohm)
    # Just above breakaway it moves.
    params = W.make_params("wood", supply_voltage_v=v_hold * 1.1)
    state, _ = W.step(params, W.rest_state(1), ROTATE)
    assert state.wheel_speed[0] > 0.0


def test_brake_stops_faster_than_coast_with_reverse_current():
    coast = empirical_stopping_steps("suspended", n_seeds=1)
    brake = empirical_stopping_steps("suspended", n_seeds=1, stop_mode="brake")
    assert brake.mean < coast.mean
    params = W.make_params("suspended", stop_mode="brake")
    state, _ = W.step(params, W.steady_state(params, 1), STOP)
    assert state.current[0] < 0.0  # back-EMF drives current against the motion


def _closed_form_steps(params, w0, stop_time, angle):
    """First k ≥ 1 with no encoder edge in ((k−1)T, kT], from a closed-form angle θ(t)."""
    per_rad = params.counts_per_rev / (2 * math.pi)
    period = params.control_period_s
    k = 1
    while True:
        t0, t1 = (k - 1) * period, k * period
        if math.floor(angle(min(t1, stop_time)) * per_rad) == math.floor(
            angle(min(t0, stop_time)) * per_rad
        ):
            return k
        k += 1


@pytest.mark.parametrize("w0", [5.0, 20.0, 33.3])
def test_stopping_steps_coulomb_alone_closed_form(w0):
    # Coulomb friction alone: ω(t) = ω₀ − τ_c t / J, stopping at t* = J ω₀ / τ_c.
    params = W.make_params("wood", drivetrain_viscous_nms=0.0)
    jj, tc = params.inertia_kgm2, params.coulomb_torque_nm
    t_star = jj * w0 / tc
    start = W.WheelState(np.array([w0]), np.array([0.0]), np.array([0.0]))
    got = empirical_stopping_steps("wood", start, n_seeds=1, drivetrain_viscous_nms=0.0)
    want = _closed_form_steps(params, w0, t_star, lambda t: w0 * t - 0.5 * tc * t * t / jj)
    assert got.counts == (want,)
    assert want in (math.ceil(t_star / 0.1), math.ceil(t_star / 0.1) + 1)
    # The true ω reaches 0 exactly at t*.
    state = start
    for k in range(1, 100):
        state, _ = W.step(params, state, STOP)
        if state.wheel_speed[0] == 0.0:
            assert (k - 1) * 0.1 < t_star <= k * 0.1
            break


def test_stopping_steps_coulomb_plus_viscous_closed_form():
    # J ω̇ = −b ω − τ_c: t* = (J/b) ln(1 + b ω₀/τ_c),
    # θ(t) = (ω₀ + τ_c/b)(1 − e^{−bt/J}) J/b − τ_c t/b.
    params = W.make_params("carpet")
    jj, b, tc = params.inertia_kgm2, params.viscous_nms, params.coulomb_torque_nm
    w0 = 24.0
    t_star = jj / b * math.log1p(b * w0 / tc)

    def angle(t):
        return (w0 + tc / b) * (1 - math.exp(-b * t / jj)) * jj / b - tc * t / b

    start = W.WheelState(np.array([w0]), np.array([0.0]), np.array([0.0]))
    got = empirical_stopping_steps("carpet", start, n_seeds=1)
    assert got.counts == (_closed_form_steps(params, w0, t_star, angle),)


def test_stopping_time_rises_with_inertia_and_falls_with_friction():
    by_inertia = [
        empirical_stopping_steps("wood", n_seeds=1, body_inertia_kgm2=j).mean
        for j in (0.002, 0.004, 0.008, 0.016)
    ]
    assert all(a < b for a, b in itertools.pairwise(by_inertia))
    by_friction = [
        empirical_stopping_steps("wood", n_seeds=1, coulomb_torque_nm=c).mean
        for c in (0.05, 0.1, 0.2, 0.4)
    ]
    assert all(a > b for a, b in itertools.pairwise(by_friction))


def test_surfaces_give_distinct_stopping_times_in_range():
    steps = {s: empirical_stopping_steps(s, n_seeds=4, noise=0.02) for s in W.SURFACES}
    for s, st_ in steps.items():
        assert 3 <= st_.mean <= 30, (s, st_)
    # The seed's two environments clearly differ.
    assert steps["suspended"].mean - steps["wood"].mean >= 5
    means = sorted(st_.mean for st_ in steps.values())
    assert all(b - a >= 2 for a, b in itertools.pairwise(means))


def test_empirical_stopping_steps_reports_seeds_and_is_deterministic():
    a = empirical_stopping_steps("wood", n_seeds=6, noise=0.1, seed=3)
    b = empirical_stopping_steps("wood", n_seeds=6, noise=0.1, seed=3)
    assert a == b
    assert len(a.counts) == 6 and a.surface == "wood"
    assert a.mean == pytest.approx(np.mean(a.counts)) and a.std == pytest.approx(np.std(a.counts))
    # At 20 Hz the same stop takes about twice as many steps.
    fast = empirical_stopping_steps("wood", n_seeds=1, control_period=0.05)
    assert abs(fast.mean - 2 * a.mean) <= 2


def test_stopping_from_rest_is_one_step():
    assert empirical_stopping_steps("wood", W.rest_state(1), n_seeds=1).counts == (1,)


def test_batch_equals_pure_step_and_surface_switch():
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    batch = W.WheelBatch("wood", 5, rng=rng_a, encoder_noise=0.05)
    params = W.make_params("wood", encoder_noise=0.05)
    state = W.rest_state(5)
    actions = np.random.default_rng(0).integers(0, 2, size=(60, 5))
    for t, a in enumerate(actions):
        if t == 30:
            batch.set_surface("suspended")
            params = W.make_params("suspended", encoder_noise=0.05)
        ticks, _, info = batch.step(a)
        state, ticks_ref = W.step(params, state, a, rng_b)
        np.testing.assert_array_equal(ticks, ticks_ref)
        np.testing.assert_array_equal(info["wheel_speed"], state.wheel_speed)
        np.testing.assert_array_equal(batch.current, state.current)
    assert batch.params.surface.name == "suspended"


def test_wheels_in_a_batch_are_independent():
    params = W.make_params("wood")
    state = W.rest_state(3)
    single = W.rest_state(1)
    for k in range(30):
        a = np.array([ROTATE, k % 3 == 0, STOP], dtype=np.int64)
        state, _ = W.step(params, state, a)
        single, _ = W.step(params, single, a[1:2])
    assert state.wheel_speed[1] == single.wheel_speed[0]
    assert state.wheel_speed[2] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"resistance_ohm": -1.0}, "resistance_ohm"),
        ({"rotor_inertia_kgm2": 0.0}, "rotor_inertia_kgm2"),
        ({"wheel_inertia_kgm2": 0.0}, "wheel_inertia_kgm2"),
        ({"inductance_h": 0.0}, "inductance_h"),
        ({"control_period_s": 0.0}, "control_period_s"),
        ({"control_period_s": -0.1}, "control_period_s"),
        ({"body_inertia_kgm2": -1.0}, "body_inertia_kgm2"),
        ({"stop_mode": "reverse"}, "stop_mode"),
        ({"stiction_ratio": 0.5}, "stiction_ratio"),
        ({"gear_ratio": math.nan}, "gear_ratio"),
        ({"not_a_field": 1.0}, "not_a_field"),
    ],
)
def test_bad_parameters_raise_naming_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        W.make_params("wood", **kwargs)


def test_unknown_surface_lists_known_ones():
    with pytest.raises(ValueError, match="suspended") as e:
        W.make_params("ice")
    assert "'ice'" in str(e.value) and "wood" in str(e.value)
    with pytest.raises(ValueError, match="surface"):
        W.WheelBatch("wood", 1).set_surface("mud")


def test_bad_calls_raise():
    params = W.make_params("wood")
    with pytest.raises(ValueError, match="action"):
        W.step(params, W.rest_state(2), np.array([0, 2]))
    with pytest.raises(ValueError, match="action"):
        W.step(params, W.rest_state(2), np.array([0, 1, 1]))
    with pytest.raises(ValueError, match="rng"):
        W.step(W.make_params("wood", encoder_noise=0.1), W.rest_state(1), ROTATE)
    with pytest.raises(ValueError, match="finite"):
        W.step(params, W.WheelState(np.array([np.nan]), np.zeros(1), np.zeros(1)), STOP)
    with pytest.raises(ValueError, match="control_period"):
        empirical_stopping_steps("wood", control_period=0.0)
    with pytest.raises(ValueError, match="n_seeds"):
        empirical_stopping_steps("wood", n_seeds=0)
    with pytest.raises(ValueError, match="batch_size"):
        W.WheelBatch("wood", 0)


def test_batch_settings_have_one_name_and_scalar_actions_broadcast():
    batch = W.WheelBatch("carpet", 4, control_period_s=0.05, encoder_noise=0.1, rng=1)
    assert batch.params.control_period_s == 0.05 and batch.params.encoder_noise == 0.1
    ticks, levels, info = batch.step(ROTATE)  # a scalar is broadcast to the batch
    assert ticks.shape == levels.shape == info["current"].shape == (4,)
    with pytest.raises(ValueError, match="action"):
        batch.step(np.array([0, 1, 2, 1]))
    batch.reset()
    assert np.all(batch.wheel_speed == 0.0) and batch.state.current.shape == (4,)
    with pytest.raises(ValueError, match="unknown parameter"):
        W.WheelBatch("carpet", 4, noise=0.1)  # the old second name is gone


def test_wheel_batch_rejects_a_bad_action_before_stepping_any_wheel() -> None:
    from horde.robot.wheel import WheelBatch

    batch = WheelBatch("wood", 3, rng=0)
    batch.step(np.array([1, 1, 1]))
    before = batch.state
    with pytest.raises(ValueError, match="action must be STOP=0 or ROTATE=1"):
        batch.step(np.array([1, 0, 2]))
    after = batch.state
    for old, new in zip(before, after, strict=True):
        np.testing.assert_array_equal(old, new)
    batch.step([1, 0, 1])  # a list of ints is converted
