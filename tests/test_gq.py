"""Tests of GQLambda's own behaviour: hand-computed steps, limiting cases (off-policy
TD(λ), TDC) and the λ ≡ 0 sparse fast path. The checks every learner shares (fused = numpy,
bad input, reset, convergence) are in tests/test_learners_common.py."""

from __future__ import annotations

import numpy as np
import pytest

from horde.learners.gq import GQLambda
from horde.sparse import SparseFeatures
from tests import test_learners_common as common

BACKENDS = ["numba", "numpy"]


# --- 1. hand-computed values -------------------------------------------------------------------
# α = η = λ = 1/2, n = 3, one demon. Written out from the equations:
# step 1: γ_0 = 0, so e_0 = φ_0 = [1,0,1]; δ_0 = 1 + (1−½)·2 + 0 − 0 = 2;
#         θ_1 = ½·2·e_0 = [1,0,1]; w_1 = ¼·2·e_0 = [½,0,½].
# step 2: δ_1 = 1 + 0.2·1 + 0.8·θ_1ᵀ[1,1,0] − θ_1ᵀ[0,1,1] = 1.2 + 0.8 − 1 = 1;
#         e_1 = [0,1,1] + ½·½·½·[1,0,1] = [⅛, 1, 9/8]; w_1ᵀe_1 = 1/16 + 9/16 = 5/8;
#         θ_2 = θ_1 + ½(e_1 − 0.8·½·⅝·[1,1,0]) = [15/16, 3/8, 25/16];
#         w_1ᵀφ_1 = ½; w_2 = w_1 + ¼(e_1 − ½[0,1,1]) = [17/32, 1/8, 21/32].
# step 3: θ_2ᵀφ̄ = ½(15/16 + 25/16) = 5/4, θ_2ᵀφ = 21/16, δ_2 = −1 + 5/4 − 21/16 = −17/16;
#         e_2 = [1,1,0] + 0.8·½·1.5·e_1 = [43/40, 8/5, 27/40]; w_2ᵀe_2 = 1.2140625;
#         θ_3 = θ_2 + ½(δ_2 e_2 − 1·½·1.2140625·φ̄); w_3 = w_2 + ¼(δ_2 e_2 − (w_2ᵀφ_2) φ_2).
INPUTS = dict(  # one entry per step
    phi=[[1, 0, 1], [0, 1, 1], [1, 1, 0]],
    rho=[2.0, 0.5, 1.5],
    r=[1.0, 1.0, -1.0],
    z=[2.0, 1.0, 0.0],
    gamma=[0.5, 0.8, 1.0],
    phi_bar=[[0, 1, 1], [1, 1, 0], [0.5, 0, 0.5]],
)
EXPECTED = dict(
    delta=[2.0, 1.0, -17 / 16],
    e=[[1, 0, 1], [1 / 8, 1, 9 / 8], [43 / 40, 8 / 5, 27 / 40]],
    theta=[[1, 0, 1], [15 / 16, 3 / 8, 25 / 16], [1099 / 5120, -19 / 40, 5387 / 5120]],
    w=[[0.5, 0, 0.5], [17 / 32, 1 / 8, 21 / 32], [209 / 2560, -297 / 640, 1221 / 2560]],
)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("form", common.FEATURE_FORMS)
def test_hand_computed_three_steps(backend: str, form: str) -> None:
    gq = GQLambda(1, 3, alpha=0.5, eta=0.5, lam=0.5, backend=backend)
    common.check_hand_computed_steps(gq, INPUTS, EXPECTED, form, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(gq.predict(np.ones(3)), [sum(EXPECTED["theta"][-1])])


# --- 2. limiting cases --------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_eta_zero_is_off_policy_td_lambda(backend: str) -> None:
    """η = 0, w = 0: θ += α δ e with e = φ + γλρ e (per-decision importance sampling)."""
    rng = np.random.default_rng(0)
    d, n, alpha, lam = 3, 6, 0.05, 0.7
    gq = GQLambda(d, n, alpha, 0.0, lam, backend=backend)
    theta, e, gamma_t = np.zeros((d, n)), np.zeros((d, n)), np.zeros(d)
    for phi, rho, r, z, gamma, pbar in common.random_stream(rng, 40, d, n):
        got = gq.update(phi, rho, r, z, gamma, pbar)
        for k in range(d):  # reference, one demon at a time
            dk = r[k] + (1 - gamma[k]) * z[k] + gamma[k] * theta[k] @ pbar[k] - theta[k] @ phi[k]
            e[k] = phi[k] + gamma_t[k] * lam * rho[k] * e[k]
            theta[k] = theta[k] + alpha * dk * e[k]
            assert got[k] == pytest.approx(dk, rel=1e-12, abs=1e-12)
        gamma_t = gamma
    np.testing.assert_allclose(gq.theta, theta, rtol=1e-12, atol=1e-12)
    assert not gq.w.any()


@pytest.mark.parametrize("backend", BACKENDS)
def test_lambda_zero_is_tdc(backend: str) -> None:
    """λ = 0, ρ ≡ 1: linear TDC (Sutton et al. 2009), with β = α η."""
    rng = np.random.default_rng(1)
    n, alpha, eta = 5, 0.1, 0.5
    gq = GQLambda(1, n, alpha, eta, 0.0, backend=backend)
    theta, w = np.zeros(n), np.zeros(n)
    for phi, _, r, z, gamma, pbar in common.random_stream(rng, 40, 1, n):
        g = gamma[0]
        gq.update(phi[0], 1.0, r, z, gamma, pbar[0])
        dt = r[0] + (1 - g) * z[0] + g * theta @ pbar[0] - theta @ phi[0]
        theta, w = (
            theta + alpha * (dt * phi[0] - g * pbar[0] * (phi[0] @ w)),
            w + alpha * eta * (dt - phi[0] @ w) * phi[0],
        )
        np.testing.assert_allclose(gq.theta[0], theta, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(gq.w[0], w, rtol=1e-12, atol=1e-12)


def test_accumulating_trace_decays_by_gamma_lambda_rho() -> None:
    """e_t = φ_t + γ_t λ ρ_t e_{t−1}: with γ_t λ ρ = 0.5 and φ ≡ 1, e_1 = 1 + 0.5 = 1.5."""
    gq = GQLambda(2, 3, alpha=[0.1, 0.2], eta=0.0, lam=1.0)
    gq.update(np.ones(3), 1.0, 1.0, 0.0, 0.5, np.ones(3))
    gq.update(np.ones(3), 1.0, 1.0, 0.0, 0.5, np.ones(3))
    assert gq.steps == 2 and gq.e[0, 0] == pytest.approx(1.5)


# --- 3. the λ ≡ 0 sparse fast path ---------------------------------------------------------------
def test_sparse_lambda_zero_fast_path_matches_numpy() -> None:
    """λ ≡ 0 with sparse φ and φ̄ takes the O(k) kernel; it must equal the dense reference,
    with repeated and overlapping indices, and when dense steps and e edits come in between."""
    rng = np.random.default_rng(11)
    d, n, k = 3, 10, 4
    alpha, eta = rng.random(d) * 0.1 + 0.01, rng.random(d)
    fused = GQLambda(d, n, alpha, eta, 0.0, backend="numba")
    ref = GQLambda(d, n, alpha, eta, 0.0, backend="numpy")
    start = rng.normal(size=(d, n))
    fused.theta, ref.theta = start, start
    for t in range(80):
        if t % 17 == 5:
            kinds = ("dense1", "sparse1")  # a dense step makes e dense again
        elif t % 23 == 7:
            fused.e, ref.e = np.ones(n), np.ones(n)  # a user edit of e
            kinds = ("sparse2", "sparse1")
        else:
            kinds = (
                str(rng.choice(["sparse1", "sparse2"])),
                str(rng.choice(["sparse1", "sparse2"])),
            )
        phi, pbar = common.features(rng, kinds[0], d, n, k), common.features(rng, kinds[1], d, n, k)
        args = (phi, rng.random(d) * 2, rng.normal(size=d), rng.normal(size=d), rng.random(d), pbar)
        np.testing.assert_allclose(fused.update(*args), ref.update(*args), rtol=1e-11, atol=1e-12)
        for ord_ in (1, 2, np.inf):
            np.testing.assert_allclose(
                fused.last_theta_change_norm(ord_), ref.last_theta_change_norm(ord_), rtol=1e-11
            )
        for name in ("theta", "w", "e"):
            np.testing.assert_allclose(
                getattr(fused, name), getattr(ref, name), rtol=1e-11, atol=1e-12, err_msg=name
            )
    fused.reset()
    assert not fused.e.any()


def test_sparse_lambda_zero_fast_path_non_finite() -> None:
    gq = GQLambda(1, 4, alpha=1.0, eta=0.1, lam=0.0)
    big = SparseFeatures(np.array([1, 1]), np.array([1e200, 1e200]), 4)
    with pytest.raises(FloatingPointError, match=r"step 1.*demon 0"):
        gq.update(big, 1.0, 1e200, 0.0, 0.0, big)
