"""Tests of TrueOnlineGQLambda's own behaviour: hand-computed steps, limiting
cases (GQ(0), true online Sarsa(λ)) and the forward-view equivalence. The checks every learner
shares (fused = numpy, bad input, reset, convergence) are in tests/test_learners_common.py."""

from __future__ import annotations

import numpy as np
import pytest

from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda
from tests import test_learners_common as common

BACKENDS = ["numba", "numpy"]


# --- 1. hand-computed values -------------------------------------------------------------------
# α = η = λ = ½, n = 2, one demon; β = αη = ¼.
# step 1 (γ_0 = 0, so c_0 = 0): φ = [1,0], r = 1, γ_1 = ½, φ̄ = [0,1]; δ = 1.
#   e = α φ = [½,0]; ē = [1,0]; e^w = β φ = [¼,0]; θ_1 = δ e = [½,0]; w_1 = δ e^w = [¼,0].
# step 2: φ = [1,1], ρ = 2, r = 0, z = 2, γ_2 = ½, φ̄ = [1,0]; c = γ_1 λ ρ = ½.
#   δ = 0 + ½·2 + ½·½ − ½ = ¾.
#   e = ½[½,0] + ½(1 − ½·½)[1,1] = [5/8, 3/8];  ē = [1,1] + ½[1,0] = [3/2, 1];
#   e^w = ½[¼,0] + ¼(1 − ½·¼)[1,1] = [11/32, 7/32];  (θ_1 − θ_0)ᵀφ = ½;  w_1ᵀē = 3/8;
#   θ_2 = θ_1 + ¾ e + ½ (e − ½φ) − ½·½·½·(3/8) φ̄ = [63/64, 7/32];
#   w_2 = w_1 + ¾ e^w − ¼·¼·φ = [57/128, 13/128].
INPUTS = dict(  # one entry per step
    phi=[[1, 0], [1, 1]],
    rho=[1.0, 2.0],
    r=[1.0, 0.0],
    z=[0.0, 2.0],
    gamma=[0.5, 0.5],
    phi_bar=[[0, 1], [1, 0]],
)
EXPECTED = dict(
    delta=[1.0, 0.75],
    e=[[0.5, 0], [5 / 8, 3 / 8]],
    e_bar=[[1, 0], [1.5, 1]],
    e_w=[[0.25, 0], [11 / 32, 7 / 32]],
    theta=[[0.5, 0], [63 / 64, 7 / 32]],
    w=[[0.25, 0], [57 / 128, 13 / 128]],
)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("form", common.FEATURE_FORMS)
def test_hand_computed_two_steps(backend: str, form: str) -> None:
    to = TrueOnlineGQLambda(1, 2, alpha=0.5, eta=0.5, lam=0.5, backend=backend)
    common.check_hand_computed_steps(to, INPUTS, EXPECTED, form, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(to.predict(np.array([1.0, 1.0])), [63 / 64 + 7 / 32])


# --- 2. limiting cases --------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
def test_lambda_zero_is_gq_zero(backend: str) -> None:
    """λ = 0: e_t = αφ_t, ē_t = φ_t, e^w_t = αηφ_t, and every step is GQ(0) (linear TDC)."""
    rng = np.random.default_rng(1)
    d, n = 3, 5
    alpha, eta = rng.random(d) * 0.1 + 0.01, rng.random(d) * 2
    to = TrueOnlineGQLambda(d, n, alpha, eta, 0.0, backend=backend)
    gq = GQLambda(d, n, alpha, eta, 0.0, backend="numpy")
    for args in common.random_stream(rng, 40, d, n):
        np.testing.assert_allclose(to.update(*args), gq.update(*args), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(to.theta, gq.theta, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(to.w, gq.w, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(to.e_bar, gq.e, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_on_policy_eta_zero_is_true_online_sarsa_lambda(backend: str) -> None:
    """ρ ≡ 1, η = 0, φ̄_{t+1} = φ_{t+1}: true online Sarsa(λ) (van Seijen et al. 2016, Alg. 2),
    written here in that paper's form, with Q_old and the trace's α outside."""
    rng = np.random.default_rng(3)
    n, alpha, lam, gamma, n_steps = 6, 0.2, 0.8, 0.9, 60
    phis = rng.random((n_steps + 1, n))
    rewards = rng.normal(size=n_steps)
    to = TrueOnlineGQLambda(1, n, alpha, 0.0, lam, backend=backend)
    theta, e, q_old = np.zeros(n), np.zeros(n), 0.0
    for t in range(n_steps):
        x, x_next = phis[t], phis[t + 1]
        to.update(x, 1.0, rewards[t], 0.0, gamma, x_next)
        g_lam = gamma * lam if t > 0 else 0.0  # the learner's γ_0 = 0: no trace before t = 0
        q, q_next = theta @ x, theta @ x_next
        delta = rewards[t] + gamma * q_next - q
        e = g_lam * e + x - alpha * g_lam * (e @ x) * x
        theta = theta + alpha * (delta + q - q_old) * e - alpha * (q - q_old) * x
        q_old = q_next
        np.testing.assert_allclose(to.theta[0], theta, rtol=1e-11, atol=1e-12)
    assert not to.w.any()


# --- 3. the forward view ------------------------------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    ("alpha", "lam", "eta"), [(0.3, 0.8, 0.0), (0.05, 0.5, 0.0), (0.4, 1.0, 2.0)]
)
def test_online_weights_equal_the_forward_view_at_every_step(
    backend: str, alpha: float, lam: float, eta: float
) -> None:
    """van Hasselt et al. (2014) / van Seijen et al. (2016): θ_h = θ^h_h for every h, at any α.
    (λ = 1 with η > 0: the gradient correction has the factor 1 − λ = 0.)"""
    n, n_steps = 4, 15
    stream = common.short_stream(0, n_steps, n)
    to = TrueOnlineGQLambda(1, n, alpha, eta, lam, backend=backend)
    thetas, alphas = common.run_one_demon(to, stream)
    common.assert_online_weights_equal_the_forward_view(stream, thetas, alphas, lam)


def test_accumulating_traces_miss_the_forward_view() -> None:
    """The property above is not automatic: GQ(λ) with the same α departs from it."""
    n, n_steps, alpha, lam = 4, 15, 0.3, 0.8
    stream = common.short_stream(0, n_steps, n)
    gq = GQLambda(1, n, alpha, 0.0, lam, backend="numpy")
    thetas, alphas = common.run_one_demon(gq, stream)
    gap = np.abs(thetas[-1] - common.forward_view_theta(stream, thetas, alphas, lam, n_steps)).max()
    assert gap > 1e-3


@pytest.mark.parametrize("backend", BACKENDS)
def test_secondary_weights_equal_their_forward_view(backend: str) -> None:
    """w_h is the LMS forward view (step αη) of the interim target Σ_{j<h} Π c · δ_j on φ_k."""
    n, n_steps, alpha, eta, lam = 3, 12, 0.2, 1.5, 0.7
    stream = common.short_stream(4, n_steps, n)
    to = TrueOnlineGQLambda(1, n, alpha, eta, lam, backend=backend)
    deltas, ws = [], [to.w[0].copy()]
    for args in stream:
        deltas.append(float(to.update(*args)[0]))
        ws.append(to.w[0].copy())
    phi = np.array([s[0] for s in stream])
    rho = np.array([s[1] for s in stream])
    gamma = np.array([s[4] for s in stream])
    beta = alpha * eta
    for h in range(1, n_steps + 1):
        targets = np.zeros(h)
        targets[h - 1] = deltas[h - 1]
        for k in range(h - 2, -1, -1):
            targets[k] = deltas[k] + gamma[k] * lam * rho[k + 1] * targets[k + 1]
        w = ws[0].copy()
        for k in range(h):
            w = w + beta * (targets[k] - w @ phi[k]) * phi[k]
        np.testing.assert_allclose(ws[h], w, rtol=1e-10, atol=1e-12)
