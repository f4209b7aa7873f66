"""Tests of horde.gq.GQLambda: hand-computed steps, limiting cases, convergence, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from horde.gq import GQLambda
from horde.sparse import SparseFeatures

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
HAND_STEPS = [
    # phi, rho, r, z, gamma, phi_bar, delta, e, theta, w
    (
        [1, 0, 1],
        2.0,
        1.0,
        2.0,
        0.5,
        [0, 1, 1],
        2.0,
        [1, 0, 1],
        [1, 0, 1],
        [0.5, 0, 0.5],
    ),
    (
        [0, 1, 1],
        0.5,
        1.0,
        1.0,
        0.8,
        [1, 1, 0],
        1.0,
        [1 / 8, 1, 9 / 8],
        [15 / 16, 3 / 8, 25 / 16],
        [17 / 32, 1 / 8, 21 / 32],
    ),
    (
        [1, 1, 0],
        1.5,
        -1.0,
        0.0,
        1.0,
        [0.5, 0, 0.5],
        -17 / 16,
        [43 / 40, 8 / 5, 27 / 40],
        [1099 / 5120, -19 / 40, 5387 / 5120],
        [209 / 2560, -297 / 640, 1221 / 2560],
    ),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("sparse", [False, True])
def test_hand_computed_three_steps(backend: str, sparse: bool) -> None:
    gq = GQLambda(1, 3, alpha=0.5, eta=0.5, lam=0.5, backend=backend)
    for step, (phi, rho, r, z, gamma, pbar, delta, e, theta, w) in enumerate(HAND_STEPS):
        x, xb = np.array(phi, float), np.array(pbar, float)
        if sparse:
            x = SparseFeatures(np.flatnonzero(x), x[x != 0], 3)
            xb = SparseFeatures(np.flatnonzero(xb), xb[xb != 0], 3)
        theta_before = gq.theta.copy()
        got = gq.update(x, rho, r, z, gamma, xb)
        np.testing.assert_allclose(got, [delta], rtol=1e-14, atol=1e-14, err_msg=f"δ {step}")
        np.testing.assert_allclose(gq.e[0], e, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(gq.theta[0], theta, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(gq.w[0], w, rtol=1e-14, atol=1e-14)
        d_theta = gq.theta[0] - theta_before[0]
        for ord_ in (1, 2, np.inf):
            np.testing.assert_allclose(
                gq.last_theta_change_norm(ord_), [np.linalg.norm(d_theta, ord_)], rtol=1e-13
            )
        assert gq.steps == step + 1
    np.testing.assert_allclose(gq.predict(np.array([1.0, 1.0, 1.0])), [sum(theta)])


# --- 2. limiting cases --------------------------------------------------------------------------
def _random_stream(rng: np.random.Generator, n_steps: int, d: int, n: int):
    for _ in range(n_steps):
        yield (
            rng.random((d, n)),
            rng.random(d) * 2.0,
            rng.normal(size=d),
            rng.normal(size=d),
            rng.random(d),
            rng.random((d, n)),
        )


@pytest.mark.parametrize("backend", BACKENDS)
def test_eta_zero_is_off_policy_td_lambda(backend: str) -> None:
    """η = 0, w = 0: θ += α δ e with e = φ + γλρ e (per-decision importance sampling)."""
    rng = np.random.default_rng(0)
    d, n, alpha, lam = 3, 6, 0.05, 0.7
    gq = GQLambda(d, n, alpha, 0.0, lam, backend=backend)
    theta, e, gamma_t = np.zeros((d, n)), np.zeros((d, n)), np.zeros(d)
    for phi, rho, r, z, gamma, pbar in _random_stream(rng, 40, d, n):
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
    for phi, _, r, z, gamma, pbar in _random_stream(rng, 40, 1, n):
        g = gamma[0]
        gq.update(phi[0], 1.0, r, z, gamma, pbar[0])
        dt = r[0] + (1 - g) * z[0] + g * theta @ pbar[0] - theta @ phi[0]
        theta, w = (
            theta + alpha * (dt * phi[0] - g * pbar[0] * (phi[0] @ w)),
            w + alpha * eta * (dt - phi[0] @ w) * phi[0],
        )
        np.testing.assert_allclose(gq.theta[0], theta, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(gq.w[0], w, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_horde_equals_single_demons(backend: str) -> None:
    rng = np.random.default_rng(2)
    d, n = 4, 7
    alpha, eta, lam = rng.random(d) * 0.1 + 0.01, rng.random(d), rng.random(d)
    horde = GQLambda(d, n, alpha, eta, lam, backend=backend)
    singles = [GQLambda(1, n, alpha[k], eta[k], lam[k], backend=backend) for k in range(d)]
    for phi, rho, r, z, gamma, pbar in _random_stream(rng, 30, d, n):
        delta = horde.update(phi, rho, r, z, gamma, pbar)
        for k, one in enumerate(singles):
            dk = one.update(phi[k], rho[k], r[k], z[k], gamma[k], pbar[k])
            assert delta[k] == pytest.approx(dk[0], rel=1e-13, abs=1e-13)
    for k, one in enumerate(singles):
        np.testing.assert_allclose(horde.theta[k], one.theta[0], rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(horde.w[k], one.w[0], rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(horde.e[k], one.e[0], rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(
            horde.last_theta_change_norm(1)[k], one.last_theta_change_norm(1)[0], rtol=1e-12
        )


# --- 3. convergence to answers computed another way --------------------------------------------
def test_off_policy_tabular_converges_to_q_pi() -> None:
    """5 states × 2 actions, b uniform ≠ π: θ → Q^π = (I − γ P_π)⁻¹ R."""
    rng = np.random.default_rng(1)
    n_s, n_a, gamma = 5, 2, 0.9
    p = rng.dirichlet(np.ones(n_s), size=(n_s, n_a))
    reward = rng.random((n_s, n_a))
    pi = rng.dirichlet(np.ones(n_a), size=n_s)
    b = np.full((n_s, n_a), 0.5)
    n = n_s * n_a
    p_pi = np.einsum("sat,tb->satb", p, pi).reshape(n, n)
    q_pi = np.linalg.solve(np.eye(n) - gamma * p_pi, reward.reshape(n))
    phi_sa = np.eye(n)
    phi_bar = np.zeros((n_s, n))
    for s in range(n_s):
        phi_bar[s, s * n_a : (s + 1) * n_a] = pi[s]
    cum_p = np.cumsum(p, axis=2)
    gq = GQLambda(1, n, alpha=0.05, eta=2.0, lam=0.9)
    n_steps = 40_000
    u = np.random.default_rng(2).random((n_steps, 2))
    s, total = 0, np.zeros(n)
    for t in range(n_steps):
        a = int(u[t, 0] < b[s, 1])
        s_next = min(int(np.searchsorted(cum_p[s, a], u[t, 1])), n_s - 1)
        gq.update(
            phi_sa[s * n_a + a], pi[s, a] / b[s, a], reward[s, a], 0.0, gamma, phi_bar[s_next]
        )
        if t >= n_steps // 2:
            total += gq.theta[0]  # Polyak average of the second half damps the α-noise
        s = s_next
    estimate = total / (n_steps - n_steps // 2)
    assert np.abs(estimate - q_pi).max() < 0.03 * np.abs(q_pi).max()


def _w_two_w(eta: float, n_steps: int) -> tuple[float, float]:
    """The "w, 2w" example: φ(s1) = 1, φ(s2) = 2, both go to s2; s1 sampled 90% of the time."""
    gamma = 0.9
    feat = np.array([1.0, 2.0])
    mu = np.array([0.9, 0.1])  # off-policy: π would spend its time in s2
    nxt = np.array([1, 1])
    rew = np.array([1.0, 1.0])
    a_mat = np.array([[sum(mu[s] * feat[s] * (feat[s] - gamma * feat[nxt[s]]) for s in (0, 1))]])
    b_vec = np.array([sum(mu[s] * rew[s] * feat[s] for s in (0, 1))])
    theta_star = float(np.linalg.solve(a_mat, b_vec)[0])  # A θ = b, the TD/TDC fixed point
    gq = GQLambda(1, 1, alpha=0.01, eta=eta, lam=0.0)
    states = np.random.default_rng(0).choice(2, size=n_steps, p=mu)
    total, count = 0.0, 0
    for t, s in enumerate(states):
        gq.update(feat[s : s + 1], 1.0, rew[s], 0.0, gamma, feat[nxt[s] : nxt[s] + 1])
        if abs(gq.theta[0, 0]) > 1e6:
            return float(gq.theta[0, 0]), theta_star
        if t >= n_steps // 2:
            total, count = total + gq.theta[0, 0], count + 1
    return total / count, theta_star


def test_off_policy_td_diverges_where_gq_converges() -> None:
    theta_td, theta_star = _w_two_w(eta=0.0, n_steps=20_000)
    assert abs(theta_td) > 1e6  # TD(0) blows up: A < 0 here
    theta_gq, theta_star = _w_two_w(eta=4.0, n_steps=20_000)
    assert theta_gq == pytest.approx(theta_star, rel=0.02)


# --- 4. the fused kernel equals the numpy reference --------------------------------------------
def _features(rng: np.random.Generator, kind: str, d: int, n: int, k: int):
    if kind == "dense1":
        return rng.normal(size=n)
    if kind == "dense2":
        return rng.normal(size=(d, n))
    shape = (k,) if kind == "sparse1" else (d, k)
    values = None if rng.random() < 0.5 else rng.normal(size=shape)
    return SparseFeatures(rng.integers(0, n, shape), values, n)  # repeats happen and are summed


KINDS = ["dense1", "dense2", "sparse1", "sparse2"]


@pytest.mark.parametrize("phi_kind", KINDS)
@pytest.mark.parametrize("pbar_kind", KINDS)
def test_numba_matches_numpy(phi_kind: str, pbar_kind: str) -> None:
    rng = np.random.default_rng(hash((phi_kind, pbar_kind)) % 2**32)
    d, n, k = 3, 9, 4
    alpha, eta, lam = rng.random(d) * 0.05 + 0.01, rng.random(d), rng.random(d)
    fused = GQLambda(d, n, alpha, eta, lam, backend="numba")
    ref = GQLambda(d, n, alpha, eta, lam, backend="numpy")
    for _ in range(60):
        phi, pbar = _features(rng, phi_kind, d, n, k), _features(rng, pbar_kind, d, n, k)
        rho = float(rng.random() * 2) if rng.random() < 0.5 else rng.random(d) * 2
        args = (phi, rho, rng.normal(size=d), 0.5, rng.random(d), pbar)
        np.testing.assert_allclose(fused.update(*args), ref.update(*args), rtol=1e-10, atol=1e-12)
        for ord_ in (1, 2, np.inf):
            np.testing.assert_allclose(
                fused.last_theta_change_norm(ord_), ref.last_theta_change_norm(ord_), rtol=1e-10
            )
        np.testing.assert_allclose(fused.predict(phi), ref.predict(phi), rtol=1e-10, atol=1e-12)
    for name in ("theta", "w", "e"):
        np.testing.assert_allclose(getattr(fused, name), getattr(ref, name), rtol=1e-10, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    d=st.integers(1, 4),
    n=st.integers(1, 12),
    lam=st.floats(0.0, 1.0),
    eta=st.floats(0.0, 2.0),
)
def test_numba_matches_numpy_property(seed: int, d: int, n: int, lam: float, eta: float) -> None:
    rng = np.random.default_rng(seed)
    fused = GQLambda(d, n, 0.05, eta, lam, backend="numba")
    ref = GQLambda(d, n, 0.05, eta, lam, backend="numpy")
    start = rng.normal(size=(d, n))
    fused.theta, ref.theta = start, start
    for _ in range(5):
        kind_a, kind_b = rng.choice(KINDS, size=2)
        phi, pbar = _features(rng, kind_a, d, n, 3), _features(rng, kind_b, d, n, 3)
        args = (phi, rng.random(d), rng.normal(size=d), rng.normal(size=d), rng.random(d), pbar)
        np.testing.assert_allclose(fused.update(*args), ref.update(*args), rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(fused.theta, ref.theta, rtol=1e-9, atol=1e-10)


# --- state, reset, read-outs -------------------------------------------------------------------
def test_state_attributes_and_reset() -> None:
    gq = GQLambda(2, 3, alpha=[0.1, 0.2], eta=0.0, lam=1.0)
    assert gq.n_demons == 2 and gq.n_features == 3 and gq.steps == 0
    np.testing.assert_array_equal(gq.alpha, [0.1, 0.2])
    np.testing.assert_array_equal(gq.eta, [0.0, 0.0])
    np.testing.assert_array_equal(gq.lam, [1.0, 1.0])
    for name in ("theta", "w", "e"):
        arr = getattr(gq, name)
        assert arr.shape == (2, 3) and arr.dtype == np.float64 and arr.flags.c_contiguous
    np.testing.assert_array_equal(gq.last_theta_change_norm(), [0.0, 0.0])
    gq.theta = np.ones(3)  # broadcasts over demons
    gq.theta[1, 2] = 5.0  # in-place edits reach the learner
    np.testing.assert_allclose(gq.predict(np.array([0.0, 0.0, 1.0])), [1.0, 5.0])
    gq.update(np.ones(3), 1.0, 1.0, 0.0, 0.5, np.ones(3))
    gq.update(np.ones(3), 1.0, 1.0, 0.0, 0.5, np.ones(3))
    assert gq.steps == 2 and gq.e[0, 0] == pytest.approx(1.5)  # γ_t λ ρ = 0.5
    gq.reset()
    assert gq.steps == 0 and not (gq.theta.any() or gq.w.any() or gq.e.any())
    np.testing.assert_array_equal(gq.last_theta_change_norm(np.inf), [0.0, 0.0])
    gq.update(np.ones(3), 1.0, 1.0, 0.0, 0.5, np.ones(3))
    assert gq.e[0, 0] == 1.0  # the stored γ_t was reset too: e_0 = φ_0


def test_predict_sparse_matches_dense() -> None:
    rng = np.random.default_rng(5)
    gq = GQLambda(3, 8, 0.1, 0.1, 0.5)
    gq.theta = rng.normal(size=(3, 8))
    for shape in ((4,), (3, 4)):
        sp = SparseFeatures(rng.integers(0, 8, shape), rng.normal(size=shape), 8)
        np.testing.assert_allclose(gq.predict(sp), gq.predict(sp.to_dense()), rtol=1e-13)


# --- bad input ------------------------------------------------------------------------------
def _ok_args(d: int = 3, n: int = 4) -> dict:
    return dict(phi=np.ones(n), rho=1.0, r=0.0, z=0.0, gamma=0.5, phi_bar=np.ones(n))


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        (dict(n_demons=0), ValueError, "n_demons"),
        (dict(n_demons=2.0), TypeError, "n_demons"),
        (dict(n_demons=True), TypeError, "n_demons"),
        (dict(n_features=-1), ValueError, "n_features"),
        (dict(alpha=0.0), ValueError, "alpha"),
        (dict(alpha=np.array([0.1, -0.1, 0.1])), ValueError, "alpha.*demon 1"),
        (dict(alpha=np.nan), ValueError, "alpha"),
        (dict(alpha=np.ones(2)), ValueError, r"alpha.*\(3,\).*\(2,\)"),
        (dict(alpha="big"), TypeError, "alpha"),
        (dict(eta=-0.1), ValueError, "eta"),
        (dict(eta=np.inf), ValueError, "eta"),
        (dict(lam=1.5), ValueError, "lam"),
        (dict(lam=-0.5), ValueError, "lam"),
        (dict(backend="cuda"), ValueError, "backend"),
    ],
)
def test_bad_constructor_arguments(kwargs: dict, exc: type, match: str) -> None:
    full = dict(n_demons=3, n_features=4, alpha=0.1, eta=0.1, lam=0.5) | kwargs
    with pytest.raises(exc, match=match):
        GQLambda(**full)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    ("bad", "exc", "match"),
    [
        (dict(phi=np.ones(5)), ValueError, r"phi must have shape \(4,\) or \(3, 4\); got.*\(5,\)"),
        (dict(phi=np.ones((2, 4))), ValueError, r"phi.*\(2, 4\)"),
        (dict(phi=[1.0, 1.0, 1.0, 1.0]), TypeError, "phi"),
        (dict(phi=np.array(["a"] * 4)), TypeError, "phi"),
        (dict(phi=np.array([1.0, np.nan, 0, 0])), ValueError, "phi must be finite"),
        (dict(phi=np.where(np.arange(12).reshape(3, 4) == 9, np.inf, 1.0)), ValueError, "phi.*2"),
        (dict(phi_bar=np.ones(3)), ValueError, "phi_bar"),
        (dict(phi_bar=np.array([np.inf, 0, 0, 0])), ValueError, "phi_bar must be finite"),
        (dict(phi_bar=SparseFeatures(np.array([1]), None, 5)), ValueError, "phi_bar.*n_features"),
        (dict(phi=SparseFeatures(np.zeros((2, 1), int), None, 4)), ValueError, r"phi.*\(2, 1\)"),
        (dict(gamma=1.5), ValueError, r"gamma must be in \[0, 1\]; got 1.5"),
        (dict(gamma=-0.1), ValueError, "gamma"),
        (dict(gamma=np.nan), ValueError, "gamma"),
        (dict(gamma=np.array([0.5, 0.5, 1.5])), ValueError, "gamma.*1.5 at demon 2"),
        (dict(gamma=np.ones(4)), ValueError, r"gamma.*\(3,\).*\(4,\)"),
        (dict(gamma="0.5"), TypeError, "gamma"),
        (dict(rho=-1.0), ValueError, "rho"),
        (dict(rho=np.inf), ValueError, "rho"),
        (dict(rho=np.array([1.0, np.nan, 1.0])), ValueError, "rho.*demon 1"),
        (dict(rho=None), TypeError, "rho"),
        (dict(r=np.nan), ValueError, "r must be finite"),
        (dict(r=np.array([0.0, 0.0, -np.inf])), ValueError, "r must be finite.*demon 2"),
        (dict(z=np.inf), ValueError, "z must be finite"),
        (dict(z=[0.0, 0.0, 0.0]), TypeError, "z"),
    ],
)
def test_bad_update_arguments(backend: str, bad: dict, exc: type, match: str) -> None:
    gq = GQLambda(3, 4, 0.1, 0.1, 0.5, backend=backend)
    gq.theta = 1.0
    with pytest.raises(exc, match=match):
        gq.update(**(_ok_args() | bad))
    assert gq.steps == 0 and not gq.w.any() and (gq.theta == 1.0).all()  # nothing changed


def test_bad_read_out_and_state_arguments() -> None:
    gq = GQLambda(2, 3, 0.1, 0.1, 0.5)
    with pytest.raises(ValueError, match="ord"):
        gq.last_theta_change_norm(3)
    with pytest.raises(ValueError, match=r"theta must broadcast to shape \(2, 3\)"):
        gq.theta = np.ones(4)
    with pytest.raises(ValueError, match="w must be finite"):
        gq.w = np.full((2, 3), np.nan)
    with pytest.raises(ValueError, match="phi"):
        gq.predict(np.ones(2))
    with pytest.raises(TypeError, match="phi"):
        gq.predict("x")  # type: ignore[arg-type]


@pytest.mark.parametrize("backend", BACKENDS)
def test_non_finite_weights_raise_with_step_and_demon(backend: str) -> None:
    gq = GQLambda(2, 2, alpha=[0.1, 1.0], eta=0.1, lam=0.0, backend=backend)
    phi = np.array([[1.0, 0.0], [1e200, 1e200]])
    gq.update(np.zeros(2), 1.0, 0.0, 0.0, 0.5, np.zeros(2))
    with pytest.raises(FloatingPointError, match=r"step 2.*demon 1"):
        gq.update(phi, 1.0, 1e200, 0.0, 0.0, phi)  # δ e ≈ 1e400 overflows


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
        phi, pbar = _features(rng, kinds[0], d, n, k), _features(rng, kinds[1], d, n, k)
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


def test_hyper_parameters_are_read_only() -> None:
    gq = GQLambda(2, 3, 0.1, 0.1, 0.0)
    with pytest.raises(ValueError, match="read-only"):
        gq.lam[0] = 0.5  # would silently bypass the λ ≡ 0 fast-path choice
    with pytest.raises(AttributeError):
        gq.alpha = np.ones(2)  # type: ignore[misc]
