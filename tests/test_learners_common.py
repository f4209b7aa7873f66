"""The checks every horde learner must pass, written once and run for each learner class
(GQLambda, TrueOnlineGQLambda, AutostepGQLambda):
the fused numba kernel equals the numpy reference, bad input raises an error naming the argument
and changes nothing, overflow raises with step and demon, reset, read-outs, and convergence
where off-policy TD diverges. What differs between learners (their state arrays, their extra
constructor arguments, tolerances) is data in ``LearnerSpec``, not a second copy of a check.

Also the helpers the per-learner files share (streams, features, the walk through a
hand-computed table, the forward view); tests/test_gq.py, tests/test_true_online.py and
tests/test_autostep.py keep the learner-specific tests.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from horde.learners.autostep import AutostepGQLambda
from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda
from horde.sparse import SparseFeatures

BACKENDS = ["numba", "numpy"]
KINDS = ["dense1", "dense2", "sparse1", "sparse2"]


# --- shared streams and the forward view ------------------------------------------------------
def random_stream(rng: np.random.Generator, n_steps: int, d: int, n: int) -> Iterator[tuple]:
    """``n_steps`` update arguments (φ, ρ, r, z, γ, φ̄) for d demons over n dense features."""
    for _ in range(n_steps):
        yield (
            rng.random((d, n)),
            rng.random(d) * 2.0,
            rng.normal(size=d),
            rng.normal(size=d),
            rng.random(d),
            rng.random((d, n)),
        )


def short_stream(seed: int, n_steps: int, n: int) -> list[tuple]:
    """One demon's update arguments (φ, ρ, r, z, γ, φ̄), scalars where one demon allows."""
    rng = np.random.default_rng(seed)
    return [
        (rng.random(n), rng.random() * 2, rng.normal(), rng.normal(), rng.random(), rng.random(n))
        for _ in range(n_steps)
    ]


def features(
    rng: np.random.Generator, kind: str, d: int, n: int, k: int, values: str = "normal"
) -> np.ndarray | SparseFeatures:
    """Features of one of the ``KINDS``: dense (n,) or (D, n), or sparse with k indices per
    demon (1-D: shared by all demons), drawn with the Generator method ``values``; sparse
    indices repeat at random (repeats are summed) and have unit values half the time."""
    draw = getattr(rng, values)
    if kind == "dense1":
        return draw(size=n)
    if kind == "dense2":
        return draw(size=(d, n))
    shape = (k,) if kind == "sparse1" else (d, k)
    weights = None if rng.random() < 0.5 else draw(size=shape)
    return SparseFeatures(rng.integers(0, n, shape), weights, n)


def run_one_demon(learner: Any, stream: Sequence[tuple]) -> tuple[list[np.ndarray], list[Any]]:
    """Update ``learner`` (one demon) with each step of ``stream``; return θ_0, θ_1, …, θ_T and
    the step size(s) each step took (Autostep's per-feature α_i, else the fixed α)."""
    thetas, step_sizes = [learner.theta[0].copy()], []
    for args in stream:
        learner.update(*args)
        thetas.append(learner.theta[0].copy())
        adapted = getattr(learner, "step_size", None)
        step_sizes.append(learner.alpha[0] if adapted is None else adapted[0].copy())
    return thetas, step_sizes


def forward_view_theta(
    stream: Sequence[tuple],
    thetas: Sequence[np.ndarray],
    alphas: Sequence[Any],
    lam: float,
    h: int,
) -> np.ndarray:
    """θ^h_h of true online GQ(λ)'s interim forward view (module docstring of
    horde.learners.true_online), from θ_0, bootstrapping with the online weights θ_k of each time
    (``thetas[k]``), step k taking the step size(s) ``alphas[k]``."""
    phi, rho, r, z, gamma, pbar = (np.asarray(a) for a in zip(*stream[:h], strict=True))
    returns = np.zeros(h)
    k = h - 1
    returns[k] = r[k] + (1 - gamma[k]) * z[k] + gamma[k] * thetas[k] @ pbar[k]
    for k in range(h - 2, -1, -1):
        c_next = gamma[k] * lam * rho[k + 1]  # c_{k+1} = γ_{k+1} λ ρ_{k+1}
        returns[k] = (
            r[k]
            + (1 - gamma[k]) * z[k]
            + gamma[k] * thetas[k] @ pbar[k]
            + c_next * (returns[k + 1] - thetas[k] @ phi[k + 1])
        )
    theta = thetas[0].copy()
    for k in range(h):
        theta = theta + alphas[k] * (returns[k] - theta @ phi[k]) * phi[k]
    return theta


def assert_online_weights_equal_the_forward_view(
    stream: Sequence[tuple], thetas: Sequence[np.ndarray], alphas: Sequence[Any], lam: float
) -> None:
    """θ_h = θ^h_h at every h (van Hasselt et al. 2014, van Seijen et al. 2016)."""
    for h in range(1, len(stream) + 1):
        np.testing.assert_allclose(
            thetas[h],
            forward_view_theta(stream, thetas, alphas, lam, h),
            rtol=1e-10,
            atol=1e-12,
            err_msg=f"h = {h}",
        )


# --- hand-computed steps ---------------------------------------------------------------------
FEATURE_FORMS = ["dense", "sparse", "sparse with zeros"]


def as_features(x: Sequence[float], form: str) -> np.ndarray | SparseFeatures:
    """A dense feature vector as ``form``: itself, SparseFeatures of its non-zero entries, or
    SparseFeatures listing every entry (zeros too)."""
    dense_x = np.array(x, dtype=float)
    n = dense_x.size
    if form == "dense":
        return dense_x
    indices = np.flatnonzero(dense_x) if form == "sparse" else np.arange(n)
    return SparseFeatures(indices, dense_x[indices], n)


def check_hand_computed_steps(
    learner: Any,
    inputs: Mapping[str, Sequence[Any]],
    expected: Mapping[str, Sequence[Any]],
    form: str,
    rtol: float,
    atol: float,
) -> None:
    """Feed one demon's ``learner`` the update arguments ``inputs`` (each a column with one
    entry per step: phi, rho, r, z, gamma, phi_bar; features in ``form``) and check after each
    step δ (``expected["delta"]``) and demon 0's state arrays (every other key of
    ``expected``, by attribute name) against the hand-computed values; also the step count,
    ‖θ_{t+1} − θ_t‖ in the 1, 2 and ∞ norms, and ``theta_change`` where the learner has it."""
    n_steps = len(inputs["phi"])
    for step in range(n_steps):
        args = {name: column[step] for name, column in inputs.items()}
        args["phi"] = as_features(args["phi"], form)
        args["phi_bar"] = as_features(args["phi_bar"], form)
        before = learner.theta[0].copy()
        delta = learner.update(**args)
        tol = dict(rtol=rtol, atol=atol)
        np.testing.assert_allclose(delta, [expected["delta"][step]], **tol, err_msg=f"δ {step}")
        for name, column in expected.items():
            if name != "delta":
                got = getattr(learner, name)[0]
                np.testing.assert_allclose(got, column[step], **tol, err_msg=f"{name} {step}")
        d_theta = learner.theta[0] - before
        if hasattr(learner, "theta_change"):  # the dutch traces' learners keep θ_{t+1} − θ_t
            np.testing.assert_allclose(learner.theta_change[0], d_theta, **tol)
        for ord_ in (1, 2, np.inf):
            np.testing.assert_allclose(
                learner.last_theta_change_norm(ord_), [np.linalg.norm(d_theta, ord_)], rtol=1e-13
            )
        assert learner.steps == step + 1


# --- what differs between the learners ----------------------------------------------------------
def _no_extra_arguments(rng: np.random.Generator, d: int) -> dict:
    return {}


def _autostep_fused_arguments(rng: np.random.Generator, d: int) -> dict:
    cap = np.array([0.02, np.inf, 0.05])  # binds for some demons (d = 3)
    rho_cap = np.array([1.0, np.inf, 0.5])  # ρ ∈ [0, 2) here: binds for some demons
    return dict(mu=rng.random(d) * 0.2, tau=100.0, alpha_max=cap, rho_max=rho_cap)


_GQ_HYPER = dict(eta=st.floats(0.0, 2.0), lam=st.floats(0.0, 1.0))


@dataclass(frozen=True)
class LearnerSpec:
    """How one learner class takes the common checks."""

    cls: type
    """The learner class, built as ``cls(n_demons, n_features, alpha, eta, lam, ...)``."""
    state: tuple[str, ...]
    """Its (D, n) state arrays: compared across backends, checked for shape and reset."""
    trace_has_alpha: bool
    """The first trace is e_0 = α φ_0 (true online's dutch trace), else e_0 = φ_0 (GQ(λ))."""
    fused_tol: Mapping[str, float]
    """rtol and atol of the fused = numpy grid test (Autostep's meta-step loosens them)."""
    overflow: tuple[Mapping[str, Any], tuple]
    """Constructor keywords and a second update whose weights overflow at demon 1."""
    fused_values: str = "normal"
    """The Generator method drawing feature values in the fused = numpy tests ("random":
    uniform on [0, 1), the non-negative features Autostep's tests were written with)."""
    fused_extra: Callable[[np.random.Generator, int], dict] = _no_extra_arguments
    """Extra constructor keywords of the fused = numpy grid test, drawn after α, η, λ."""
    property_hyper: Mapping[str, st.SearchStrategy] = field(default_factory=lambda: _GQ_HYPER)
    """Hypothesis strategies of the property test's constructor keywords besides α."""
    bad_constructor_args: tuple[tuple[dict, type, str], ...] = ()
    """Constructor cases of its own arguments, on top of ``BAD_CONSTRUCTOR_ARGS``."""
    reset_extra: Mapping[str, Any] = field(default_factory=dict)
    """Extra constructor keywords of the reset test."""
    converge_extra: Mapping[str, Any] = field(default_factory=dict)
    """Extra constructor keywords where the "w, 2w" example must converge."""
    diverge_extra: Mapping[str, Any] = field(default_factory=dict)
    """Extra constructor keywords that make the learner off-policy TD(0) there."""

    @property
    def name(self) -> str:
        return self.cls.__name__


_OVERFLOW_PHI = np.array([[1.0, 0.0], [1e200, 1e200]])
_TRUE_ONLINE_STATE = ("theta", "w", "e", "e_bar", "e_w", "theta_change")
GQ = LearnerSpec(
    cls=GQLambda,
    state=("theta", "w", "e"),
    trace_has_alpha=False,
    fused_tol=dict(rtol=1e-10, atol=1e-12),
    overflow=(  # δ e ≈ 1e400 overflows
        dict(alpha=[0.1, 1.0], eta=0.1, lam=0.0),
        (_OVERFLOW_PHI, 1.0, 1e200, 0.0, 0.0, _OVERFLOW_PHI),
    ),
)
TRUE_ONLINE = LearnerSpec(
    cls=TrueOnlineGQLambda,
    state=_TRUE_ONLINE_STATE,
    trace_has_alpha=True,
    fused_tol=dict(rtol=1e-10, atol=1e-12),
    overflow=GQ.overflow,
)
_BIG = np.array([0.0, 1e308])
AUTOSTEP = LearnerSpec(
    cls=AutostepGQLambda,
    state=(*_TRUE_ONLINE_STATE, "step_size", "h", "v"),
    trace_has_alpha=True,
    fused_tol=dict(rtol=1e-9, atol=1e-11),
    # huge features alone do not overflow here (M divides the step down), but δ can
    overflow=(
        dict(alpha=[0.1, 0.1], eta=0.1, lam=0.0, mu=0.0),
        (np.ones(2), 1.0, _BIG, _BIG, 0.0, np.ones(2)),
    ),
    fused_values="random",
    fused_extra=_autostep_fused_arguments,
    property_hyper=dict(
        eta=st.just(0.5),
        # a subnormal λ (seen: 2.2e-311) amplifies rounding through the step-size meta-update
        # past 1e-9 relative; λ's meaningful range has no subnormals
        lam=st.floats(0.0, 1.0, allow_subnormal=False),
        mu=st.floats(0.0, 0.5),
        tau=st.just(20.0),
    ),
    bad_constructor_args=(
        (dict(mu=-0.1), ValueError, "mu"),
        (dict(mu=np.nan), ValueError, "mu"),
        (dict(tau=0.0), ValueError, "tau"),
        (dict(tau="long"), TypeError, "tau"),
        (dict(alpha_max=0.0), ValueError, "alpha_max"),
        (dict(alpha_max=np.nan), ValueError, "alpha_max"),
        (dict(alpha_max=-np.inf), ValueError, "alpha_max"),
        (dict(alpha_max="none"), TypeError, "alpha_max"),
        (dict(rho_max=0.0), ValueError, "rho_max"),
        (dict(rho_max=np.nan), ValueError, "rho_max"),
        (dict(rho_max="none"), TypeError, "rho_max"),
    ),
    reset_extra=dict(mu=0.5),
    converge_extra=dict(mu=0.01),
    diverge_extra=dict(mu=0.0),
)
LEARNERS = [GQ, TRUE_ONLINE, AUTOSTEP]
each_learner = pytest.mark.parametrize("spec", LEARNERS, ids=lambda spec: spec.name)
each_backend = pytest.mark.parametrize("backend", BACKENDS)


# --- the fused kernel equals the numpy reference ------------------------------------------------
def _assert_same_state(spec: LearnerSpec, fused: Any, ref: Any, **tol: float) -> None:
    for name in spec.state:
        np.testing.assert_allclose(getattr(fused, name), getattr(ref, name), **tol, err_msg=name)


@each_learner
@pytest.mark.parametrize("phi_kind", KINDS)
@pytest.mark.parametrize("pbar_kind", KINDS)
def test_numba_matches_numpy(spec: LearnerSpec, phi_kind: str, pbar_kind: str) -> None:
    rng = np.random.default_rng(KINDS.index(phi_kind) * 4 + KINDS.index(pbar_kind))
    d, n, k = 3, 9, 4
    alpha, eta, lam = rng.random(d) * 0.05 + 0.01, rng.random(d), rng.random(d)
    extra = spec.fused_extra(rng, d)
    fused = spec.cls(d, n, alpha, eta, lam, backend="numba", **extra)
    ref = spec.cls(d, n, alpha, eta, lam, backend="numpy", **extra)
    tol = spec.fused_tol
    for _ in range(60):
        phi = features(rng, phi_kind, d, n, k, spec.fused_values)
        pbar = features(rng, pbar_kind, d, n, k, spec.fused_values)
        rho = float(rng.random() * 2) if rng.random() < 0.5 else rng.random(d) * 2
        args = (phi, rho, rng.normal(size=d), 0.5, rng.random(d), pbar)
        np.testing.assert_allclose(fused.update(*args), ref.update(*args), **tol)
        for ord_ in (1, 2, np.inf):
            np.testing.assert_allclose(
                fused.last_theta_change_norm(ord_),
                ref.last_theta_change_norm(ord_),
                rtol=tol["rtol"],
            )
        np.testing.assert_allclose(fused.predict(phi), ref.predict(phi), **tol)
    _assert_same_state(spec, fused, ref, **tol)


@each_learner
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), d=st.integers(1, 4), n=st.integers(1, 12), data=st.data())
def test_numba_matches_numpy_property(
    spec: LearnerSpec, seed: int, d: int, n: int, data: st.DataObject
) -> None:
    hyper = data.draw(st.fixed_dictionaries(dict(spec.property_hyper)), label="hyper")
    rng = np.random.default_rng(seed)
    fused = spec.cls(d, n, 0.05, backend="numba", **hyper)
    ref = spec.cls(d, n, 0.05, backend="numpy", **hyper)
    start = rng.normal(size=(d, n))
    fused.theta, ref.theta = start, start
    for _ in range(6):
        kind_a, kind_b = rng.choice(KINDS, size=2)
        phi = features(rng, kind_a, d, n, 3, spec.fused_values)
        pbar = features(rng, kind_b, d, n, 3, spec.fused_values)
        args = (phi, rng.random(d), rng.normal(size=d), rng.normal(size=d), rng.random(d), pbar)
        np.testing.assert_allclose(fused.update(*args), ref.update(*args), rtol=1e-9, atol=1e-10)
    _assert_same_state(spec, fused, ref, rtol=1e-9, atol=1e-10)


@each_learner
@each_backend
def test_horde_equals_single_demons(spec: LearnerSpec, backend: str) -> None:
    """D demons in one learner are D independent learners (per-demon α, η, λ)."""
    rng = np.random.default_rng(2)
    d, n = 4, 7
    alpha, eta, lam = rng.random(d) * 0.1 + 0.01, rng.random(d), rng.random(d)
    horde = spec.cls(d, n, alpha, eta, lam, backend=backend)
    singles = [spec.cls(1, n, alpha[k], eta[k], lam[k], backend=backend) for k in range(d)]
    for phi, rho, r, z, gamma, pbar in random_stream(rng, 30, d, n):
        delta = horde.update(phi, rho, r, z, gamma, pbar)
        for k, one in enumerate(singles):
            dk = one.update(phi[k], rho[k], r[k], z[k], gamma[k], pbar[k])
            assert delta[k] == pytest.approx(dk[0], rel=1e-13, abs=1e-13)
    for k, one in enumerate(singles):
        for name in spec.state:
            np.testing.assert_allclose(
                getattr(horde, name)[k], getattr(one, name)[0], rtol=1e-13, atol=1e-13
            )
        np.testing.assert_allclose(
            horde.last_theta_change_norm(1)[k], one.last_theta_change_norm(1)[0], rtol=1e-12
        )


# --- state, reset, read-outs --------------------------------------------------------------------
@each_learner
def test_state_attributes_and_reset(spec: LearnerSpec) -> None:
    def build() -> Any:
        return spec.cls(2, 3, alpha=[0.1, 0.2], eta=0.0, lam=1.0, **spec.reset_extra)

    learner, fresh = build(), build()
    assert learner.n_demons == 2 and learner.n_features == 3 and learner.steps == 0
    np.testing.assert_array_equal(learner.alpha, [0.1, 0.2])
    np.testing.assert_array_equal(learner.eta, [0.0, 0.0])
    np.testing.assert_array_equal(learner.lam, [1.0, 1.0])
    for name in spec.state:
        arr = getattr(learner, name)
        assert arr.shape == (2, 3) and arr.dtype == np.float64 and arr.flags.c_contiguous, name
    np.testing.assert_array_equal(learner.last_theta_change_norm(), [0.0, 0.0])
    learner.theta = np.ones(3)  # broadcasts over demons
    learner.theta[1, 2] = 5.0  # in-place edits reach the learner
    np.testing.assert_allclose(learner.predict(np.array([0.0, 0.0, 1.0])), [1.0, 5.0])
    step = (np.ones(3), 1.0, 1.0, 0.0, 0.5, np.ones(3))
    learner.update(*step)
    learner.update(*step)
    assert learner.steps == 2 and learner.theta.any() and learner.last_theta_change_norm().all()
    learner.reset()
    assert learner.steps == 0
    # as built, the stored γ_t too (it is seen only through a trace, which reset zeroes)
    for key, value in fresh.get_state().items():
        np.testing.assert_array_equal(learner.get_state()[key], value, err_msg=key)
    assert not (learner.theta.any() or learner.w.any() or learner.e.any())
    np.testing.assert_array_equal(learner.last_theta_change_norm(np.inf), [0.0, 0.0])
    learner.update(*step)
    fresh.update(*step)
    # the stored γ_t was reset too: e_0 = φ_0 (GQ(λ)) or α φ_0 (the dutch traces)
    first_trace = (learner.alpha[:, None] if spec.trace_has_alpha else 1.0) * np.ones((2, 3))
    np.testing.assert_allclose(learner.e, first_trace, rtol=1e-15)
    for name in spec.state:
        np.testing.assert_array_equal(getattr(learner, name), getattr(fresh, name), err_msg=name)


@pytest.mark.parametrize("spec", [TRUE_ONLINE, AUTOSTEP], ids=lambda spec: spec.name)
def test_assigning_theta_restarts_the_correction(spec: LearnerSpec) -> None:
    """θ_t − θ_{t−1} (``theta_change``, read-only) enters the dutch traces' correction; a new θ
    starts it afresh, as at t = 0."""
    learner = spec.cls(2, 3, alpha=[0.1, 0.2], eta=0.0, lam=1.0)
    learner.update(np.ones(3), 1.0, 1.0, 0.0, 0.5, np.ones(3))
    learner.update(np.ones(3), 1.0, 1.0, 0.0, 0.5, np.ones(3))
    assert learner.theta.any() and learner.theta_change.any()
    learner.theta = 2.0
    assert not learner.theta_change.any()
    with pytest.raises(ValueError, match="read-only"):
        learner.theta_change[0, 0] = 1.0


@each_learner
def test_predict_sparse_matches_dense(spec: LearnerSpec) -> None:
    rng = np.random.default_rng(5)
    learner = spec.cls(3, 8, 0.1, 0.1, 0.5)
    learner.theta = rng.normal(size=(3, 8))
    for shape in ((4,), (3, 4)):
        sp = SparseFeatures(rng.integers(0, 8, shape), rng.normal(size=shape), 8)
        np.testing.assert_allclose(learner.predict(sp), learner.predict(sp.to_dense()), rtol=1e-13)


@each_learner
def test_hyper_parameters_are_read_only(spec: LearnerSpec) -> None:
    learner = spec.cls(2, 3, 0.1, 0.1, 0.0)
    with pytest.raises(ValueError, match="read-only"):
        learner.lam[0] = 0.5  # would silently bypass GQ(λ)'s λ ≡ 0 fast-path choice
    with pytest.raises(AttributeError):
        learner.alpha = np.ones(2)


# --- bad input ------------------------------------------------------------------------------
BAD_CONSTRUCTOR_ARGS = [
    (dict(n_demons=0), ValueError, "n_demons"),
    (dict(n_demons=2.0), TypeError, "n_demons"),
    (dict(n_demons=True), TypeError, "n_demons"),
    (dict(n_features=-1), ValueError, "n_features"),
    (dict(n_features=True), TypeError, "n_features"),
    (dict(n_demons=2**60), ValueError, r"n_demons × n_features = .* is too large"),
    (dict(n_features=2**40), ValueError, r"n_demons × n_features = .*this machine's memory"),
    (dict(alpha=0.0), ValueError, "alpha"),
    (dict(alpha=np.array([0.1, -0.1, 0.1])), ValueError, "alpha.*demon 1"),
    (dict(alpha=np.nan), ValueError, "alpha"),
    (dict(alpha=np.ones(2)), ValueError, r"alpha.*\(3,\).*\(2,\)"),
    (dict(alpha="big"), TypeError, "alpha"),
    (dict(eta=-0.1), ValueError, "eta"),
    (dict(eta=np.inf), ValueError, "eta"),
    (dict(lam=1.5), ValueError, "lam"),
    (dict(lam=2.0), ValueError, "lam"),
    (dict(lam=-0.5), ValueError, "lam"),
    (dict(backend="cuda"), ValueError, "backend"),
    (dict(backend="gpu"), ValueError, "backend"),
]


@pytest.mark.parametrize(
    ("spec", "kwargs", "exc", "match"),
    [
        pytest.param(spec, kwargs, exc, match, id=f"{spec.name}-{next(iter(kwargs))}-{i}")
        for spec in LEARNERS
        for i, (kwargs, exc, match) in enumerate(
            [*BAD_CONSTRUCTOR_ARGS, *spec.bad_constructor_args]
        )
    ],
)
def test_bad_constructor_arguments(spec: LearnerSpec, kwargs: dict, exc: type, match: str) -> None:
    full = dict(n_demons=3, n_features=4, alpha=0.1, eta=0.1, lam=0.5) | kwargs
    with pytest.raises(exc, match=match):
        spec.cls(**full)


BAD_UPDATE_ARGS = [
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
]


@each_learner
@each_backend
@pytest.mark.parametrize(("bad", "exc", "match"), BAD_UPDATE_ARGS)
def test_bad_update_arguments(
    spec: LearnerSpec, backend: str, bad: dict, exc: type, match: str
) -> None:
    learner = spec.cls(3, 4, 0.1, 0.1, 0.5, backend=backend)
    learner.theta = 1.0
    ok = dict(phi=np.ones(4), rho=1.0, r=0.0, z=0.0, gamma=0.5, phi_bar=np.ones(4))
    with pytest.raises(exc, match=match):
        learner.update(**(ok | bad))
    assert learner.steps == 0 and not learner.w.any() and (learner.theta == 1.0).all()


@each_learner
def test_bad_read_out_and_state_arguments(spec: LearnerSpec) -> None:
    learner = spec.cls(2, 3, 0.1, 0.1, 0.5)
    with pytest.raises(ValueError, match="ord"):
        learner.last_theta_change_norm(3)
    with pytest.raises(ValueError, match=r"theta must broadcast to shape \(2, 3\)"):
        learner.theta = np.ones(4)
    with pytest.raises(ValueError, match="w must be finite"):
        learner.w = np.full((2, 3), np.nan)
    with pytest.raises(ValueError, match="phi"):
        learner.predict(np.ones(2))
    with pytest.raises(TypeError, match="phi"):
        learner.predict("x")


@each_learner
@each_backend
def test_non_finite_weights_raise_with_step_and_demon(spec: LearnerSpec, backend: str) -> None:
    kwargs, overflowing_step = spec.overflow
    learner = spec.cls(2, 2, **kwargs, backend=backend)
    learner.update(np.zeros(2), 1.0, 0.0, 0.0, 0.5, np.zeros(2))
    with pytest.raises(FloatingPointError, match=r"step 2.*demon 1"):
        learner.update(*overflowing_step)


# --- convergence to answers computed another way --------------------------------------------
def _w_two_w(spec: LearnerSpec, eta: float, extra: Mapping[str, Any], n_steps: int):
    """The "w, 2w" example: φ(s1) = 1, φ(s2) = 2, both go to s2 with reward 1; s1 sampled 90%
    of the time (off-policy: π would spend its time in s2), each sample its own transition (so
    λ = 0: a trace would carry across unrelated samples). Returns the learner's Polyak average
    of θ over the second half (or θ once |θ| > 1e6) and the TD/TDC fixed point A θ = b."""
    gamma = 0.9
    feat = np.array([1.0, 2.0])
    mu = np.array([0.9, 0.1])
    a_mat = sum(mu[s] * feat[s] * (feat[s] - gamma * feat[1]) for s in (0, 1))
    theta_star = float(sum(mu[s] * feat[s] for s in (0, 1)) / a_mat)
    learner = spec.cls(1, 1, alpha=0.01, eta=eta, lam=0.0, **extra)
    states = np.random.default_rng(0).choice(2, size=n_steps, p=mu)
    total, count = 0.0, 0
    for t, s in enumerate(states):
        learner.update(feat[s : s + 1], 1.0, 1.0, 0.0, gamma, feat[1:2])
        if abs(learner.theta[0, 0]) > 1e6:
            return float(learner.theta[0, 0]), theta_star
        if t >= n_steps // 2:
            total, count = total + learner.theta[0, 0], count + 1
    return total / count, theta_star


@each_learner
def test_off_policy_td_diverges_where_the_learner_converges(spec: LearnerSpec) -> None:
    theta_td, theta_star = _w_two_w(spec, 0.0, spec.diverge_extra, n_steps=20_000)
    assert abs(theta_td) > 1e6  # η = 0 is off-policy TD(0), which blows up: A < 0 here
    theta_learned, theta_star = _w_two_w(spec, 4.0, spec.converge_extra, n_steps=20_000)
    assert theta_learned == pytest.approx(theta_star, rel=0.02)


@each_learner
def test_off_policy_tabular_converges_to_q_pi(spec: LearnerSpec) -> None:
    """5 states × 2 actions, b uniform ≠ π, λ = 0.9: θ → Q^π = (I − γ P_π)⁻¹ R."""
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
    learner = spec.cls(1, n, alpha=0.05, eta=2.0, lam=0.9)
    n_steps = 40_000
    u = np.random.default_rng(2).random((n_steps, 2))
    s, total = 0, np.zeros(n)
    for t in range(n_steps):
        a = int(u[t, 0] < b[s, 1])
        s_next = min(int(np.searchsorted(cum_p[s, a], u[t, 1])), n_s - 1)
        learner.update(
            phi_sa[s * n_a + a], pi[s, a] / b[s, a], reward[s, a], 0.0, gamma, phi_bar[s_next]
        )
        if t >= n_steps // 2:
            total += learner.theta[0]  # Polyak average of the second half damps the α-noise
        s = s_next
    estimate = total / (n_steps - n_steps // 2)
    assert np.abs(estimate - q_pi).max() < 0.03 * np.abs(q_pi).max()


def test_sizes_past_numpys_largest_array_are_named_where_memory_is_unknown(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import horde.learners.base as base

    monkeypatch.setattr(base, "machine_memory_bytes", lambda: None)
    base.check_sizes(10**6, 10**4)  # 75 GiB: more than this machine, less than numpy's
    with pytest.raises(ValueError, match=r"n_demons × n_features = .*numpy's largest array"):
        base.check_sizes(2**40, 2**30)


def test_the_size_check_allows_one_array_exactly_as_large_as_memory(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import horde.learners.base as base

    monkeypatch.setattr(base, "machine_memory_bytes", lambda: 8 * 100)  # 100 float64s
    base.check_sizes(10, 10)
    with pytest.raises(ValueError, match=r"10 × 11 is too large.*than this machine's memory"):
        base.check_sizes(10, 11)
