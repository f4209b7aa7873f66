"""GQLambda's transactional update: a diverging step changes nothing, or resets only its demons."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from horde.learners.gq import DIVERGENCE_LIMIT, GQLambda
from horde.sparse import SparseFeatures

D, N = 5, 64
BAD = (2, 4)  # the demons made to diverge; the error must name the first, 2

# feature kinds: how φ_t and φ̄_{t+1} are passed, and which kernel that selects
KINDS = {
    "dense": 0.9,  # shared (n,) arrays, the fused dense kernel
    "dense_per_demon": 0.9,  # (D, n) arrays
    "sparse": 0.9,  # SparseFeatures scattered into the dense kernel
    "sparse_lam0": 0.0,  # λ ≡ 0 and few active indices: the O(k) sparse kernel
    "sparse_lam0_many": 0.0,  # λ ≡ 0 with many active indices: the dense kernel
}
CASES = [("numba", kind) for kind in KINDS] + [("numpy", "dense"), ("numpy", "sparse")]


def _features(rng: np.random.Generator, kind: str, scale: float = 1.0):  # type: ignore[no-untyped-def]
    if kind.startswith("dense"):
        shape = (D, N) if kind == "dense_per_demon" else (N,)
        return rng.random(shape) * scale
    k = 20 if kind == "sparse_lam0_many" else 3
    return SparseFeatures(rng.choice(N, k, replace=False), rng.random(k) * scale + 0.5, N)


def _learner(backend: str, kind: str, **kw: object) -> GQLambda:
    alpha = np.array([0.05, 0.1, 0.2, 0.05, 0.1])
    return GQLambda(D, N, alpha, 0.5, KINDS[kind], backend=backend, **kw)  # type: ignore[arg-type]


def _warm(gq: GQLambda, rng: np.random.Generator, kind: str, steps: int = 6) -> None:
    for _ in range(steps):
        gq.update(
            _features(rng, kind),
            rng.random(D) + 0.5,
            rng.normal(size=D),
            0.0,
            0.9,
            _features(rng, kind),
        )


def _snapshot(gq: GQLambda) -> dict[str, bytes]:
    state = gq.get_state()
    return {k: np.ascontiguousarray(v).tobytes() for k, v in state.items()}


def _diverging_r() -> np.ndarray:
    r = np.zeros(D)
    r[list(BAD)] = 1e308  # δ ≈ 1e308, and α δ e overflows
    return r


@pytest.mark.parametrize(("backend", "kind"), CASES)
@pytest.mark.parametrize("handed_out", [False, True])
def test_diverging_update_changes_nothing_and_names_the_first_demon(
    backend: str, kind: str, handed_out: bool
) -> None:
    rng = np.random.default_rng(3)
    gq = _learner(backend, kind)
    _warm(gq, rng, kind)
    if handed_out:
        _ = gq.theta  # the next update must re-derive its bounds from the state
    before = _snapshot(gq)
    with pytest.raises(FloatingPointError, match=r"step 7\b.*demon 2 \(the first of 2\)"):
        gq.update(_features(rng, kind), 1.0, _diverging_r(), 0.0, 0.9, _features(rng, kind))
    assert _snapshot(gq) == before
    assert gq.steps == 6
    assert not gq.last_reset.any()


@pytest.mark.parametrize(("backend", "kind"), CASES)
def test_a_non_finite_w_alone_is_caught(backend: str, kind: str) -> None:
    """η = 1e308 on demon 1: its w overflows while its θ (w_t = 0) and δ stay finite."""
    eta = np.full(D, 0.5)
    eta[1] = 1e308
    gq = GQLambda(D, N, 0.1, eta, KINDS[kind], backend=backend)
    rng = np.random.default_rng(4)
    phi, phi_bar = _features(rng, kind), _features(rng, kind)
    before = _snapshot(gq)
    with pytest.raises(FloatingPointError, match=r"demon 1 \(the first of 1\)"):
        gq.update(phi, 1.0, 1.0, 0.0, 0.9, phi_bar)
    assert _snapshot(gq) == before
    # the same step without demon 1's η is fine, and leaves θ finite: only w was the problem
    ok = GQLambda(D, N, 0.1, 0.5, KINDS[kind], backend=backend)
    ok.update(phi, 1.0, 1.0, 0.0, 0.9, phi_bar)
    assert np.isfinite(ok.get_state()["theta"]).all()


@pytest.mark.parametrize(("backend", "kind"), CASES)
def test_reset_resets_only_the_diverging_demons(backend: str, kind: str) -> None:
    """ "reset": demons 2 and 4 restart from zero; the others equal a run where nobody diverged."""
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    hit = _learner(backend, kind, on_divergence="reset")
    calm = _learner(backend, kind, on_divergence="reset")
    _warm(hit, rng_a, kind)
    _warm(calm, rng_b, kind)
    phi, phi_bar = _features(rng_a, kind), _features(rng_a, kind)
    _features(rng_b, kind), _features(rng_b, kind)  # keep the two streams in step
    delta = hit.update(phi, 1.0, _diverging_r(), 0.0, 0.9, phi_bar)
    calm.update(phi, 1.0, 0.0, 0.0, 0.9, phi_bar)
    assert hit.last_reset.tolist() == [False, False, True, False, True]
    assert hit.n_resets.tolist() == [0, 0, 1, 0, 1]
    assert np.isnan(delta[list(BAD)]).all() and np.isfinite(delta[[0, 1, 3]]).all()
    s = hit.get_state()
    for name in ("theta", "w", "e"):
        assert not s[name][list(BAD)].any(), name
    assert not s["gamma_t"][list(BAD)].any()
    assert not s["norms"][:, list(BAD)].any()
    for _ in range(5):
        args = (_features(rng_a, kind), 1.0, rng_a.normal(size=D), 0.0, 0.9)
        pbar = _features(rng_a, kind)
        hit.update(*args, pbar)
        calm.update(*args, pbar)
    assert not hit.last_reset.any() and hit.n_resets.tolist() == [0, 0, 1, 0, 1]
    a, b = hit.get_state(), calm.get_state()
    good = [0, 1, 3]
    for name in ("theta", "w", "e"):
        assert a[name][good].tobytes() == b[name][good].tobytes(), name
        assert np.isfinite(a[name]).all()


@pytest.mark.parametrize("kind", ["dense", "sparse_lam0"])
def test_rows_near_the_limit_are_computed_exactly_not_refused(kind: str) -> None:
    """θ ≈ 1e298 fails the cheap bound but its step is finite: it must step as the reference."""
    fused = GQLambda(D, N, 1e-3, 0.5, KINDS[kind])
    ref = GQLambda(D, N, 1e-3, 0.5, KINDS[kind], backend="numpy")
    start = np.zeros((D, N))
    start[1, :] = 1e298 / N
    fused.theta, ref.theta = start, start
    rng = np.random.default_rng(6)
    for _ in range(3):
        phi, pbar = _features(rng, kind), _features(rng, kind)
        np.testing.assert_allclose(
            fused.update(phi, 1.0, 1.0, 0.0, 0.9, pbar),
            ref.update(phi, 1.0, 1.0, 0.0, 0.9, pbar),
            rtol=1e-12,
        )
    np.testing.assert_allclose(fused.get_state()["theta"], ref.get_state()["theta"], rtol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    log_scale=st.floats(0, 160),
    kind=st.sampled_from(["dense", "dense_per_demon", "sparse"]),
    reset=st.booleans(),
)
def test_fused_and_reference_agree_on_divergence(
    seed: int, log_scale: float, kind: str, reset: bool
) -> None:
    """On random streams whose magnitude may overflow, the fused kernel and the numpy
    reference refuse the same steps, name the same demon and keep the same state."""
    rng = np.random.default_rng(seed)
    mode = "reset" if reset else "raise"
    fused = GQLambda(D, N, rng.random(D), rng.random(D), rng.random(D), on_divergence=mode)
    ref = GQLambda(D, N, fused.alpha, fused.eta, fused.lam, backend="numpy", on_divergence=mode)
    for _ in range(6):
        scale = 10.0 ** rng.uniform(0, log_scale)
        phi, pbar = _features(rng, kind, scale), _features(rng, kind, scale)
        args = (phi, rng.random(D) * 2, rng.normal(size=D) * scale, 0.0, rng.random(D), pbar)
        outcomes = []
        for gq in (fused, ref):
            try:
                outcomes.append(gq.update(*args))
            except FloatingPointError as err:
                outcomes.append(str(err))
        if isinstance(outcomes[0], str) or isinstance(outcomes[1], str):
            assert outcomes[0] == outcomes[1]
        else:
            np.testing.assert_allclose(outcomes[0], outcomes[1], rtol=1e-9, atol=1e-300)
            assert fused.last_reset.tolist() == ref.last_reset.tolist()
        a, b = fused.get_state(), ref.get_state()
        for name in ("theta", "w", "e"):
            assert np.isfinite(a[name]).all()
            np.testing.assert_allclose(a[name], b[name], rtol=1e-9, atol=1e-300, err_msg=name)


def test_state_round_trip_continues_bit_for_bit() -> None:
    rng = np.random.default_rng(7)
    gq = _learner("numba", "dense", on_divergence="reset")
    _warm(gq, rng, "dense")
    copy = GQLambda(**gq.settings())  # type: ignore[arg-type]
    copy.set_state(gq.get_state())
    assert copy.settings()["on_divergence"] == "reset"
    for _ in range(4):
        args = (_features(rng, "dense"), 1.0, rng.normal(size=D), 0.0, 0.9, _features(rng, "dense"))
        assert gq.update(*args).tobytes() == copy.update(*args).tobytes()
    assert _snapshot(gq) == _snapshot(copy)
    with pytest.raises(ValueError, match="keys"):
        copy.set_state({"theta": np.zeros((D, N))})
    bad = gq.get_state()
    bad["w"] = np.zeros((D, N + 1))
    with pytest.raises(ValueError, match="w"):
        copy.set_state(bad)


def test_divergence_settings_and_read_only_results() -> None:
    with pytest.raises(ValueError, match="on_divergence"):
        GQLambda(1, 2, 0.1, 0.1, 0.0, on_divergence="ignore")
    with pytest.raises(ValueError, match="dtype"):
        GQLambda(1, 2, 0.1, 0.1, 0.0, dtype=np.int64)
    gq = GQLambda(2, 2, 0.1, 0.1, 0.0, on_divergence="reset")
    with pytest.raises(ValueError, match="read-only"):
        gq.last_reset[0] = True
    with pytest.raises(ValueError, match="read-only"):
        gq.n_resets[0] = 3
    with pytest.raises(ValueError, match="theta"):
        gq.theta = np.full(2, 10 * DIVERGENCE_LIMIT["float64"])


@pytest.mark.parametrize(("backend", "kind"), CASES)
def test_a_refused_update_is_as_if_never_called(backend: str, kind: str) -> None:
    """After the refused call, the learner goes on exactly like a twin that never saw it."""
    rng_a, rng_b = np.random.default_rng(8), np.random.default_rng(8)
    hit, twin = _learner(backend, kind), _learner(backend, kind)
    _warm(hit, rng_a, kind)
    _warm(twin, rng_b, kind)
    with pytest.raises(FloatingPointError):
        hit.update(_features(rng_a, kind), 1.0, _diverging_r(), 0.0, 0.9, _features(rng_a, kind))
    for _ in range(4):
        args = (_features(rng_a, kind), 1.0, rng_a.normal(size=D), 0.0, 0.9)
        pbar = _features(rng_a, kind)
        assert hit.update(*args, pbar).tobytes() == twin.update(*args, pbar).tobytes()
    assert _snapshot(hit) == _snapshot(twin)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_in_place_edits_are_seen_by_the_check(backend: str) -> None:
    """θ edited in place through the array the learner handed out, to 1e298: the next step's
    δ overflows, and the check must know θ is no longer what the last update left."""
    rng = np.random.default_rng(9)
    gq = _learner(backend, "dense")
    _warm(gq, rng, "dense")
    gq.theta[2, :] = 1e298
    before = _snapshot(gq)
    with pytest.raises(FloatingPointError, match=r"demon 2 \(the first of 1\)"):
        gq.update(np.full(N, 1e5), 1.0, 0.0, 0.0, 0.9, np.zeros(N))
    assert _snapshot(gq) == before


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_the_gradient_correction_alone_can_diverge(backend: str) -> None:
    """θ = 0 and δ = 0, but the correction α γ (1 − λ) (wᵀe) φ̄ overflows through a huge w."""
    gq = GQLambda(D, N, 1.0, 0.0, 0.0, backend=backend)
    w = np.zeros((D, N))
    w[0, 0] = 5e299
    gq.w = w
    phi = np.zeros(N)
    phi[0] = 1.0
    before = _snapshot(gq)
    with pytest.raises(FloatingPointError, match=r"demon 0 \(the first of 1\)"):
        gq.update(phi, 1.0, 0.0, 0.0, 1.0, np.full(N, 1e9))
    assert _snapshot(gq) == before
