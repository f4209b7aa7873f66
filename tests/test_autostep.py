"""Tests of AutostepGQLambda's own behaviour: hand-computed steps, μ = 0 is the
base method, the step sizes' adaptation and ceiling, the forward view with the adapted step
sizes, reset of the step sizes. The checks every learner shares (fused = numpy, bad input,
including μ, τ and α_max, reset, convergence) are in tests/test_learners_common.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from horde.learners.autostep import AutostepGQLambda
from horde.learners.true_online import TrueOnlineGQLambda
from tests import test_learners_common as common

BACKENDS = ["numba", "numpy"]


# --- 1. hand-computed values -------------------------------------------------------------------
# n = 1, α_0 = 0.1, μ = ½, τ = 10, λ = ½, η = 0.
# step 1: φ = 1, ρ = 1, r = 1, γ_1 = ½, φ̄ = 0; δ = 1; ē = 1; h = 0 so g = 0, v = 0 and α
#   stays 0.1 (M = max(0.1·1, 1) = 1); e = α φ = 0.1; θ_1 = 0.1; h = 0 + α δ ē = 0.1.
# step 2: φ = 1, ρ = 2, r = 0, γ_2 = 0, φ̄ = 0; c = ½·½·2 = ½; δ = −θ_1 = −0.1; ē = 1.5;
#   u = 1.5; g = δ ē h = −0.015; v = max(0.015, 0 + 0.1·0.1·1.5·0.015) = 0.015;
#   α = 0.1·exp(½·(−1)) = 0.1 e^{−½} (M = 1); e = ½·0.1 + (1 − ½·0.1)·α = 0.05 + 0.95 α;
#   θ_2 = θ_1 + δ e + (e − α)(θ_1 − θ_0) = 0.1 − 0.1 α (δ + Δθᵀφ = 0);
#   h = 0.1·(1 − 1.5 α) + α·(−0.1)·1.5 = 0.1 − 0.3 α.
A1 = 0.1 * math.exp(-0.5)
INPUTS = dict(  # one entry per step
    phi=[[1.0], [1.0]],
    rho=[1.0, 2.0],
    r=[1.0, 0.0],
    z=[0.0, 0.0],
    gamma=[0.5, 0.0],
    phi_bar=[[0.0], [0.0]],
)
EXPECTED = dict(
    delta=[1.0, -0.1],
    step_size=[0.1, A1],
    e=[0.1, 0.05 + 0.95 * A1],
    theta=[0.1, 0.1 - 0.1 * A1],
    h=[0.1, 0.1 - 0.3 * A1],
    v=[0.0, 0.015],
)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("form", common.FEATURE_FORMS)
def test_hand_computed_two_steps(backend: str, form: str) -> None:
    learner = AutostepGQLambda(1, 1, 0.1, 0.0, 0.5, mu=0.5, tau=10.0, backend=backend)
    common.check_hand_computed_steps(learner, INPUTS, EXPECTED, form, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(learner.last_theta_change_norm(1), [0.1 * A1], rtol=1e-13)


# --- 2. limiting cases --------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_meta_step_size_zero_is_true_online_gq_with_fixed_alpha(backend: str) -> None:
    """μ = 0 and a small α_0 (so that M = 1 throughout): the base method with fixed α."""
    rng = np.random.default_rng(1)
    d, n = 3, 5
    auto = AutostepGQLambda(d, n, 0.02, 0.5, 0.7, mu=0.0, backend=backend)
    base = TrueOnlineGQLambda(d, n, 0.02, 0.5, 0.7, backend="numpy")
    for args in common.random_stream(rng, 50, d, n):
        np.testing.assert_allclose(auto.update(*args), base.update(*args), rtol=1e-11, atol=1e-12)
        np.testing.assert_array_equal(auto.step_size, 0.02)
        for name in ("theta", "w", "e", "e_bar", "e_w"):
            np.testing.assert_allclose(
                getattr(auto, name), getattr(base, name), rtol=1e-11, atol=1e-12, err_msg=name
            )


@pytest.mark.parametrize("backend", BACKENDS)
def test_normaliser_caps_the_effective_step(backend: str) -> None:
    """With a large α_0 the first step's Σ α_i u_i = 3·5 > 1 is divided down to exactly 1."""
    learner = AutostepGQLambda(1, 3, 5.0, 0.0, 0.0, mu=0.0, backend=backend)
    learner.update(np.ones(3), 1.0, 1.0, 0.0, 0.0, np.zeros(3))
    np.testing.assert_allclose(learner.step_size[0], [1 / 3] * 3)
    np.testing.assert_allclose(learner.predict(np.ones(3)), [1.0])  # δ fully corrected


def test_step_sizes_grow_while_the_errors_agree_and_shrink_when_they_alternate() -> None:
    """Autostep's point: a target that keeps moving the same way raises α; noise lowers it."""
    rising = AutostepGQLambda(1, 1, 0.01, 0.0, 0.0, mu=0.05, backend="numpy")
    noisy = AutostepGQLambda(1, 1, 0.01, 0.0, 0.0, mu=0.05, backend="numpy")
    for t in range(300):
        rising.update(np.ones(1), 1.0, 10.0, 0.0, 0.0, np.zeros(1))
        noisy.update(np.ones(1), 1.0, 10.0 * (-1) ** t, 0.0, 0.0, np.zeros(1))
    assert rising.step_size[0, 0] > 0.05 and noisy.step_size[0, 0] < 0.01


@pytest.mark.parametrize("backend", BACKENDS)
def test_alpha_max_caps_every_step_size(backend: str) -> None:
    """The rising target of the test above, with a ceiling: α stops at α_max, exactly."""
    capped = AutostepGQLambda(1, 1, 0.01, 0.0, 0.0, mu=0.05, alpha_max=0.03, backend=backend)
    free = AutostepGQLambda(1, 1, 0.01, 0.0, 0.0, mu=0.05, backend=backend)
    for _ in range(300):
        capped.update(np.ones(1), 1.0, 10.0, 0.0, 0.0, np.zeros(1))
        free.update(np.ones(1), 1.0, 10.0, 0.0, 0.0, np.zeros(1))
    assert capped.step_size[0, 0] == 0.03 and free.step_size[0, 0] > 0.05
    assert capped.alpha_max[0] == 0.03 and free.alpha_max[0] == np.finfo(np.float64).max


# --- 3. the forward view with the adapted step sizes ----------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_online_weights_equal_the_forward_view_with_the_step_sizes_used(backend: str) -> None:
    n, n_steps, lam = 4, 15, 0.8
    stream = common.short_stream(0, n_steps, n)
    learner = AutostepGQLambda(1, n, 0.1, 0.0, lam, mu=0.3, tau=50.0, backend=backend)
    thetas, alphas = common.run_one_demon(learner, stream)
    assert np.ptp(np.array(alphas)) > 1e-3  # the step sizes did move
    common.assert_online_weights_equal_the_forward_view(stream, thetas, alphas, lam)


# --- 4. the step sizes on reset ---------------------------------------------------------------
def test_state_and_reset() -> None:
    learner = AutostepGQLambda(2, 3, alpha=[0.1, 0.2], eta=0.0, lam=1.0, mu=0.5)
    np.testing.assert_array_equal(learner.step_size, [[0.1] * 3, [0.2] * 3])
    for _ in range(3):
        learner.update(np.ones(3), 1.0, 1.0, 0.0, 0.5, np.zeros(3))
    assert learner.steps == 3 and learner.theta.any() and learner.h.any()
    assert not np.array_equal(learner.step_size, [[0.1] * 3, [0.2] * 3])
    learner.reset()
    assert learner.steps == 0 and not (learner.theta.any() or learner.h.any() or learner.v.any())
    np.testing.assert_array_equal(learner.step_size, [[0.1] * 3, [0.2] * 3])
    with pytest.raises(ValueError, match="read-only"):
        learner.step_size[0, 0] = 1.0


# --- 5. the truncation of ρ in the traces (issue 19) -------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_rho_max_is_the_ratio_truncated_in_the_traces(backend: str) -> None:
    """ρ_max = 1 on ratios in {0, 1, 200} is exactly the untruncated learner fed min(ρ, 1)."""
    rng = np.random.default_rng(5)
    d, n = 2, 4
    truncated = AutostepGQLambda(d, n, 0.05, 0.5, 0.9, mu=0.1, rho_max=1.0, backend=backend)
    fed = AutostepGQLambda(d, n, 0.05, 0.5, 0.9, mu=0.1, backend=backend)
    for phi, _, r, z, gamma, phi_bar in common.random_stream(rng, 60, d, n):
        rho = rng.choice([0.0, 1.0, 200.0], size=d)
        np.testing.assert_array_equal(
            truncated.update(phi, rho, r, z, gamma, phi_bar),
            fed.update(phi, np.minimum(rho, 1.0), r, z, gamma, phi_bar),
        )
    for name in ("theta", "w", "e", "e_bar", "e_w", "step_size", "h", "v"):
        np.testing.assert_array_equal(getattr(truncated, name), getattr(fed, name), err_msg=name)
    assert truncated.rho_max[0] == 1.0 and fed.rho_max[0] == np.finfo(np.float64).max


def _jolt(rho_max: float, backend: str) -> tuple[AutostepGQLambda, float, float]:
    """The adaptation study's blow-up in three features: state 0 (φ̄ = φ, γ = 1, a time
    cumulant) for 5 steps, then state 1 with ρ = 200 (a STOP in ROTATE mode) and next state 2.
    Returns the learner, state 0's Δθ at the last step and that step's δ."""
    learner = AutostepGQLambda(1, 3, 0.05, 0.0, 1.0, mu=0.0, rho_max=rho_max, backend=backend)
    eye = np.eye(3)
    for _ in range(5):
        learner.update(eye[0], 1.0, 1.0, 0.0, 1.0, eye[0])
    before = learner.theta[0, 0]
    delta = learner.update(eye[1], 200.0, 1.0, 0.0, 1.0, eye[2])[0]
    return learner, learner.theta[0, 0] - before, delta


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_large_ratio_jolts_an_inactive_feature_unless_truncated(backend: str) -> None:
    """u_0 = ē_0 (φ_0 − γ φ̄_0) = 0 at the jolt (state 0 is neither here nor next), so M = 1
    cannot see that ē_0 goes from 5 to 1000 and θ_0 moves by about 45 δ; with ρ_max = 1 ē_0
    stays 5 and θ_0 moves by less than δ."""
    free, free_move, free_delta = _jolt(math.inf, backend)
    capped, capped_move, capped_delta = _jolt(1.0, backend)
    assert free.e_bar[0, 0] == 1000.0 and capped.e_bar[0, 0] == 5.0
    assert free_delta == capped_delta == 1.0  # the same past: θ_1 = θ_2 = 0
    assert abs(free_move) > 40.0 * abs(free_delta)
    assert 0.0 < abs(capped_move) < abs(capped_delta)
