"""Shared traces (GQLambda(trace_groups=...)), the skipped w, and float32 state."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from horde.learners.gq import GQLambda
from horde.sparse import SparseFeatures


def _sparse(rng: np.random.Generator, n: int, k: int, values: bool) -> SparseFeatures:
    idx = rng.choice(n, k, replace=False)
    return SparseFeatures(idx, rng.random(k) + 0.5 if values else None, n)


def _phi(rng: np.random.Generator, kind: str, d: int, n: int):  # type: ignore[no-untyped-def]
    if kind == "dense":
        return rng.random(n)
    if kind == "dense_per_demon":
        return rng.random((d, n))
    if kind == "sparse_per_demon":
        return SparseFeatures(
            np.stack([rng.choice(n, 3, replace=False) for _ in range(d)]), None, n
        )
    return _sparse(rng, n, 3, kind == "sparse_values")


def _snapshot(gq: GQLambda) -> dict[str, bytes]:
    return {k: np.ascontiguousarray(v).tobytes() for k, v in gq.get_state().items()}


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    d=st.integers(1, 7),
    n=st.integers(1, 24),
    n_groups=st.integers(1, 4),
    eta_zero=st.booleans(),
    phi_kind=st.sampled_from(["dense", "sparse", "sparse_values"]),
    pbar_kind=st.sampled_from(["dense", "dense_per_demon", "sparse", "sparse_per_demon"]),
)
def test_grouped_equals_ungrouped(
    seed: int, d: int, n: int, n_groups: int, eta_zero: bool, phi_kind: str, pbar_kind: str
) -> None:
    """Random streams that keep the promise: grouped (fused and reference) = ungrouped."""
    rng = np.random.default_rng(seed)
    if "sparse" in phi_kind + pbar_kind and n < 3:
        n = 3
    labels = rng.integers(0, n_groups, size=d)
    lam_of = rng.random(n_groups)
    lam = lam_of[labels]
    alpha = rng.random(d) * 0.2 + 0.01
    eta = 0.0 if eta_zero else rng.random(d)
    plain = GQLambda(d, n, alpha, eta, lam)
    fused = GQLambda(d, n, alpha, eta, lam, trace_groups=labels)
    ref = GQLambda(d, n, alpha, eta, lam, trace_groups=labels, backend="numpy")
    for _ in range(12):
        rho = (rng.random(n_groups) * 2)[labels]
        gamma = rng.random(n_groups)[labels]
        phi, pbar = _phi(rng, phi_kind, d, n), _phi(rng, pbar_kind, d, n)
        args = (phi, rho, rng.normal(size=d), rng.normal(size=d), gamma, pbar)
        want = plain.update(*args)
        for gq in (fused, ref):
            np.testing.assert_allclose(gq.update(*args), want, rtol=1e-9, atol=1e-12)
    for gq in (fused, ref):
        for name in ("theta", "w", "e"):
            np.testing.assert_allclose(
                getattr(gq, name), getattr(plain, name), rtol=1e-9, atol=1e-12, err_msg=name
            )
        for ord_ in (1, 2, np.inf):
            np.testing.assert_allclose(
                gq.last_theta_change_norm(ord_),
                plain.last_theta_change_norm(ord_),
                rtol=1e-9,
                atol=1e-12,
            )


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_broken_promise_is_refused_naming_the_demons(backend: str) -> None:
    labels = np.array(["a", "b", "a", "b"])
    gq = GQLambda(4, 5, 0.1, 0.1, 0.5, trace_groups=labels, backend=backend)
    rng = np.random.default_rng(0)
    gq.update(rng.random(5), 1.0, 0.0, 0.0, 0.9, rng.random(5))
    before = _snapshot(gq)
    with pytest.raises(ValueError, match=r"demons 1 and 3 share trace group 'b'.*rho"):
        gq.update(rng.random(5), np.array([1.0, 1.0, 1.0, 0.5]), 0.0, 0.0, 0.9, rng.random(5))
    with pytest.raises(ValueError, match=r"demons 0 and 2 share trace group 'a'.*gamma"):
        gq.update(rng.random(5), 1.0, 0.0, 0.0, np.array([0.9, 0.9, 0.8, 0.9]), rng.random(5))
    with pytest.raises(ValueError, match="shared by all demons"):
        gq.update(rng.random((4, 5)), 1.0, 0.0, 0.0, 0.9, rng.random(5))
    assert _snapshot(gq) == before
    with pytest.raises(ValueError, match=r"demons 0 and 2 .* lam"):
        GQLambda(4, 5, 0.1, 0.1, [0.5, 0.5, 0.4, 0.5], trace_groups=labels)
    with pytest.raises(ValueError, match="shape"):
        GQLambda(4, 5, 0.1, 0.1, 0.5, trace_groups=labels[:3])
    with pytest.raises(ValueError, match="equal within each trace group"):
        gq.e = np.arange(4.0)[:, None] * np.ones(5)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_grouped_divergence_is_transactional(backend: str) -> None:
    labels = np.array([0, 0, 1, 1, 1])
    rng = np.random.default_rng(1)
    gq = GQLambda(5, 8, 0.1, 0.3, 0.7, trace_groups=labels, backend=backend)
    for _ in range(3):
        gq.update(rng.random(8), 1.0, rng.normal(size=5), 0.0, 0.9, rng.random(8))
    before = _snapshot(gq)
    r = np.zeros(5)
    r[[3, 1]] = 1e308
    with pytest.raises(FloatingPointError, match=r"demon 1 \(the first of 2\)"):
        gq.update(rng.random(8), 1.0, r, 0.0, 0.9, rng.random(8))
    assert _snapshot(gq) == before


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_grouped_reset_keeps_the_rest_and_the_trace(backend: str) -> None:
    labels = np.array([0, 0, 1, 1, 1])
    mk = lambda: GQLambda(  # noqa: E731
        5, 8, 0.1, 0.3, 0.7, trace_groups=labels, backend=backend, on_divergence="reset"
    )
    hit, calm = mk(), mk()
    rng = np.random.default_rng(2)
    stream = [(rng.random(8), rng.normal(size=5), rng.random(8)) for _ in range(8)]
    for t, (phi, r, pbar) in enumerate(stream):
        r_hit = r.copy()
        if t == 4:
            r_hit[3] = 1e308
        hit.update(phi, 1.0, r_hit, 0.0, 0.9, pbar)
        calm.update(phi, 1.0, r, 0.0, 0.9, pbar)
        if t == 4:
            assert hit.last_reset.tolist() == [False, False, False, True, False]
            assert not hit.theta[3].any() and not hit.w[3].any()
            assert hit.traces.tobytes() == calm.traces.tobytes()  # the trace is kept
    good = [0, 1, 2, 4]
    assert hit.theta[good].tobytes() == calm.theta[good].tobytes()
    assert hit.n_resets.tolist() == [0, 0, 0, 1, 0]
    # a trace that itself overflows (ρ = 1e300 for group 1) resets the whole group
    rho = np.array([1.0, 1.0, 1e300, 1e300, 1e300])
    hit.update(stream[0][0], rho, 0.0, 0.0, 0.9, stream[0][2])
    assert hit.last_reset.tolist() == [False, False, True, True, True]
    assert not hit.traces[1].any() and hit.traces[0].any()
    assert not hit.get_state()["gamma_t"][2:].any()


def test_skipping_w_is_bit_identical_to_streaming_it() -> None:
    """η ≡ 0 and w ≡ 0 skips w; a twin with one more demon of η > 0 streams w for all, and
    its first D demons (η = 0, so w stays 0) must match bit for bit."""
    rng = np.random.default_rng(3)
    d, n = 4, 33
    skip = GQLambda(d, n, 0.05, 0.0, 0.9)
    full = GQLambda(d + 1, n, 0.05, [0.0] * d + [0.5], 0.9)
    for _ in range(20):
        phi, pbar = rng.random(n), _sparse(rng, n, 4, True)
        r = rng.normal(size=d)
        a = skip.update(phi, 1.0, r, 0.0, 0.9, pbar)
        b = full.update(phi, 1.0, np.append(r, 0.0), 0.0, 0.9, pbar)
        assert a.tobytes() == b[:d].tobytes()
    assert skip.theta.tobytes() == full.theta[:d].tobytes()
    assert skip.e.tobytes() == full.e[:d].tobytes()
    assert not skip.w.any()
    skip.w = np.ones(n)  # w ≠ 0: it must be read again
    ref = GQLambda(d, n, 0.05, 0.0, 0.9, backend="numpy")
    ref.set_state(skip.get_state())
    phi, pbar = rng.random(n), rng.random(n)
    np.testing.assert_allclose(
        skip.update(phi, 1.0, 0.0, 0.0, 0.9, pbar),
        ref.update(phi, 1.0, 0.0, 0.0, 0.9, pbar),
        rtol=1e-12,
    )
    np.testing.assert_allclose(skip.theta, ref.theta, rtol=1e-12)


# float32 against float64 on a nexting-like stream: binary features, 4 timescales
FLOAT32_RTOL = 1e-4


@pytest.mark.parametrize("grouped", [False, True])
def test_float32_tracks_float64(grouped: bool) -> None:
    rng = np.random.default_rng(4)
    d, n, k = 8, 200, 12
    labels = np.repeat(np.arange(4), 2)
    gamma = np.array([0.8, 0.9, 0.95, 0.98])[labels]
    kw = {"trace_groups": labels} if grouped else {}
    f64 = GQLambda(d, n, 0.1 / k, 0.0, 0.9, **kw)  # type: ignore[arg-type]
    f32 = GQLambda(d, n, 0.1 / k, 0.0, 0.9, dtype=np.float32, **kw)  # type: ignore[arg-type]
    assert f32.theta.dtype == np.float32
    for _ in range(2000):
        phi, pbar = _sparse(rng, n, k, False), _sparse(rng, n, k, False)
        r = rng.random(d)
        f64.update(phi, 1.0, r, 0.0, gamma, pbar)
        f32.update(phi, 1.0, r, 0.0, gamma, pbar)
    probe = _sparse(rng, n, k, False)
    p64, p32 = f64.predict(probe), f32.predict(probe)
    assert np.abs(p64).min() > 1.0  # the predictions have grown to the returns' scale
    np.testing.assert_allclose(p32, p64, rtol=FLOAT32_RTOL)
    assert not np.allclose(p32, p64, rtol=1e-9)  # float32 really was used
