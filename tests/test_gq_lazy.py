"""GQLambda(lazy=True): the O(k·D) step (horde.learners._gq_lazy) equals the dense grouped step."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from horde.learners._gq_lazy import RENORM_LOW
from horde.learners.gq import GQLambda
from horde.sparse import SparseFeatures

RTOL = 1e-10


def _close(got: np.ndarray, want: np.ndarray, what: str) -> None:
    """Equal to rounding: relative 1e-10 of the largest entry (δ may cross 0)."""
    scale = max(float(np.abs(want).max(initial=0.0)), 1e-300)
    np.testing.assert_allclose(got, want, rtol=RTOL, atol=RTOL * scale, err_msg=what)


def _learners(
    d: int, n: int, alpha: np.ndarray | float, lam: np.ndarray, labels: np.ndarray, **kw: object
) -> tuple[GQLambda, GQLambda, GQLambda]:
    dense = GQLambda(d, n, alpha, 0.0, lam, trace_groups=labels, **kw)  # type: ignore[arg-type]
    ungrouped = GQLambda(d, n, alpha, 0.0, lam, **kw)  # type: ignore[arg-type]
    lazy = GQLambda(d, n, alpha, 0.0, lam, trace_groups=labels, lazy=True, **kw)  # type: ignore[arg-type]
    return dense, ungrouped, lazy


def _stream(
    rng: np.random.Generator,
    steps: int,
    n: int,
    labels: np.ndarray,
    gamma_low: float,
    zero_gamma: float,
) -> list[Any]:
    """(φ, ρ, r, z, γ) per step: random active sets, γ and ρ per group (equal inside one)."""
    n_groups = int(labels.max()) + 1
    out = []
    for _ in range(steps + 1):
        k = int(rng.integers(0, n + 1))
        phi = SparseFeatures(rng.choice(n, k, replace=False), None, n)
        gamma_g = rng.uniform(gamma_low, 1.0, n_groups)
        gamma_g[rng.random(n_groups) < zero_gamma] = 0.0
        rho_g = rng.uniform(0.0, 1.5, n_groups)
        rho: float | np.ndarray = rho_g[labels] if rng.random() < 0.8 else 1.0
        d = labels.shape[0]
        out.append((phi, rho, rng.normal(size=d), rng.normal(size=d), gamma_g[labels]))
    return out


def _run(
    learners: tuple[GQLambda, ...],
    stream: list,
    read_every: int = 0,
) -> None:
    """Step every learner through the stream, checking δ, the Δθ norms and (sometimes) θ."""
    reference = learners[0]
    for t in range(len(stream) - 1):
        phi, rho, r, z, gamma = stream[t]
        deltas = [lrn.update(phi, rho, r, z, gamma, stream[t + 1][0]) for lrn in learners]
        for other, delta in zip(learners[1:], deltas[1:], strict=True):
            _close(delta, deltas[0], f"delta at step {t}")
            for ord_ in (1, 2, np.inf):
                _close(
                    other.last_theta_change_norm(ord_),
                    reference.last_theta_change_norm(ord_),
                    f"norm {ord_} at step {t}",
                )
        if read_every and t % read_every == read_every - 1:
            for other in learners[1:]:
                _close(other.theta, reference.theta, f"theta at step {t}")


def _check_state(lazy: GQLambda, dense: GQLambda, probe: SparseFeatures) -> None:
    live = lazy._lazy_live
    _close(lazy.predict(probe), dense.predict(probe), "predict")
    assert lazy._lazy_live == live  # predicting with sparse φ needs no synchronisation
    weighted = SparseFeatures(
        probe.indices, np.linspace(0.5, 2.0, probe.indices.shape[0]), probe.n_features
    )
    _close(lazy.predict(weighted), dense.predict(weighted), "predict with values")
    _close(lazy.theta, dense.theta, "theta")
    _close(lazy.traces, dense.traces, "traces")
    _close(lazy.e, dense.e, "e")
    np.testing.assert_array_equal(lazy.get_state()["gamma_t"], dense.get_state()["gamma_t"])
    assert lazy.steps == dense.steps


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    d=st.integers(1, 9),
    n=st.integers(1, 30),
    n_groups=st.integers(1, 4),
    gamma_low=st.sampled_from([0.0, 0.5, 0.9]),
    zero_gamma=st.sampled_from([0.0, 0.1]),
    read_every=st.sampled_from([0, 7]),
    interval=st.sampled_from([5, 256]),
)
def test_lazy_equals_dense_on_random_streams(
    seed: int,
    d: int,
    n: int,
    n_groups: int,
    gamma_low: float,
    zero_gamma: float,
    read_every: int,
    interval: int,
) -> None:
    """δ, Δθ norms, θ, traces, predictions: lazy = dense grouped = ungrouped, to 1e-10."""
    rng = np.random.default_rng(seed)
    labels = rng.integers(0, n_groups, size=d)
    labels = np.unique(labels, return_inverse=True)[1].reshape(-1)
    lam = rng.uniform(0.3, 1.0, labels.max() + 1)[labels]
    alpha = rng.uniform(0.01, 0.3, d) / max(n, 1)
    dense, ungrouped, lazy = _learners(d, n, alpha, lam, labels)
    assert lazy._lazy is not None
    lazy._lazy.interval = interval
    stream = _stream(rng, 80, n, labels, gamma_low, zero_gamma)
    _run((dense, ungrouped, lazy), stream, read_every)
    _check_state(lazy, dense, stream[-1][0])


def test_lazy_across_renormalisations_and_resyncs() -> None:
    """A long stream whose trace scale C falls past 2^-10 many times, and the interval sync."""
    rng = np.random.default_rng(1)
    d, n = 12, 40
    labels = np.repeat(np.arange(3), 4)
    lam = np.full(d, 0.9)
    dense, _, lazy = _learners(d, n, np.full(d, 0.02), lam, labels)
    assert lazy._lazy is not None
    stream = _stream(rng, 600, n, labels, gamma_low=0.5, zero_gamma=0.0)
    syncs = 0
    for t in range(len(stream) - 1):
        phi, rho, r, z, gamma = stream[t]
        _close(
            lazy.update(phi, rho, r, z, gamma, stream[t + 1][0]),
            dense.update(phi, rho, r, z, gamma, stream[t + 1][0]),
            f"delta at step {t}",
        )
        # the scale leaves [2^-10, 2^10] only in a step that began with a renormalisation
        assert (lazy._lazy.scale >= RENORM_LOW).all() or lazy._lazy.since_sync == 1
        syncs += lazy._lazy.since_sync == 1
    assert lazy._lazy_live  # every step took the lazy path
    assert syncs > 20
    _check_state(lazy, dense, stream[-1][0])


def test_lazy_resyncs_at_the_interval() -> None:
    """γ = λ = ρ = 1 keeps C = 1: only the interval synchronises, and exactly then."""
    rng = np.random.default_rng(2)
    d, n = 4, 10
    labels = np.zeros(d, dtype=np.int64)
    dense, _, lazy = _learners(d, n, np.full(d, 0.01), np.ones(d), labels)
    assert lazy._lazy is not None
    lazy._lazy.interval = 9
    for t in range(40):
        phi = SparseFeatures(rng.choice(n, 3, replace=False), None, n)
        pbar = SparseFeatures(rng.choice(n, 3, replace=False), None, n)
        r = rng.normal(size=d)
        _close(
            lazy.update(phi, 1.0, r, 0.0, 1.0, pbar), dense.update(phi, 1.0, r, 0.0, 1.0, pbar), "δ"
        )
        # step 0 restarts the trace (γ_0 = 0), which synchronises; then every 9 steps
        assert lazy._lazy.since_sync == t % 9 + 1
    _check_state(lazy, dense, SparseFeatures(np.arange(n), None, n))


def test_nexting_like_stream() -> None:
    """The benchmark's setting at a small size: 4 timescales, λ = 0.9, ρ = 1, binary φ."""
    rng = np.random.default_rng(3)
    d, n, k = 40, 300, 25
    labels = np.repeat(np.arange(4), d // 4)
    gamma = np.array([0.8, 0.9, 0.95, 0.98])[labels]
    dense, ungrouped, lazy = _learners(d, n, 0.1 / k, np.full(d, 0.9), labels)
    phis = [SparseFeatures(np.sort(rng.choice(n, k, replace=False)), None, n) for _ in range(401)]
    for t in range(400):
        r = rng.random(d)
        got = lazy.update(phis[t], 1.0, r, 0.0, gamma, phis[t + 1])
        _close(got, dense.update(phis[t], 1.0, r, 0.0, gamma, phis[t + 1]), f"δ at {t}")
        _close(got, ungrouped.update(phis[t], 1.0, r, 0.0, gamma, phis[t + 1]), f"δ at {t}")
    _check_state(lazy, dense, phis[-1])
    _close(lazy.theta, ungrouped.theta, "theta against the ungrouped learner")


def test_edits_of_theta_and_checkpoints_survive() -> None:
    """θ read-outs synchronise; in-place edits and set_state are taken up by the next step."""
    rng = np.random.default_rng(4)
    d, n = 6, 20
    labels = np.array([0, 0, 1, 1, 2, 2])
    dense, _, lazy = _learners(d, n, np.full(d, 0.05), np.full(d, 0.8), labels)
    stream = _stream(rng, 60, n, labels, 0.6, 0.0)
    _run((dense, lazy), stream[:30])
    lazy.theta[1, 3] = 2.5
    dense.theta[1, 3] = 2.5
    _run((dense, lazy), stream[29:45])
    assert lazy._lazy_live and lazy.get_state()["lazy_live"]  # the lazy state, as it is
    again = GQLambda(**lazy.settings())  # type: ignore[arg-type]
    again.set_state(lazy.get_state())
    assert again.lazy and again._lazy_live
    dense2 = GQLambda(**dense.settings())  # type: ignore[arg-type]
    dense2.set_state(dense.get_state())
    _run((dense2, again, lazy), stream[44:])
    _check_state(again, dense2, stream[-1][0])


@pytest.mark.parametrize(
    "why",
    ["dense_phi", "values", "repeats", "w_nonzero"],
)
def test_fallback_outside_the_lazy_case(why: str) -> None:
    """Outside its exact case the lazy learner takes the dense grouped step (and equals it)."""
    rng = np.random.default_rng(5)
    d, n = 4, 12
    labels = np.array([0, 0, 1, 1])
    dense, _, lazy = _learners(d, n, np.full(d, 0.05), np.full(d, 0.7), labels)
    if why == "w_nonzero":
        dense.w = 0.01
        lazy.w = 0.01
    for t in range(10):
        idx = rng.choice(n, 4, replace=False)
        if why == "dense_phi":
            phi: SparseFeatures | np.ndarray = SparseFeatures(idx, None, n).to_dense()
        elif why == "values":
            phi = SparseFeatures(idx, rng.random(4) + 0.5, n)
        elif why == "repeats":
            phi = SparseFeatures(np.concatenate([idx, idx[:1]]), None, n)
        else:
            phi = SparseFeatures(idx, None, n)
        pbar = SparseFeatures(rng.choice(n, 4, replace=False), None, n)
        r = rng.normal(size=d)
        _close(
            lazy.update(phi, 1.0, r, 0.0, 0.9, pbar), dense.update(phi, 1.0, r, 0.0, 0.9, pbar), "δ"
        )
        assert not lazy._lazy_live, f"{why}: the lazy step was taken at step {t}"
    _check_state(lazy, dense, SparseFeatures(np.arange(n), None, n))


def test_lazy_option_needs_its_case() -> None:
    groups = np.array([0, 1])
    with pytest.raises(ValueError, match="trace_groups"):
        GQLambda(2, 3, 0.1, 0.0, 0.5, lazy=True)
    with pytest.raises(ValueError, match="eta = 0"):
        GQLambda(2, 3, 0.1, 0.1, 0.5, trace_groups=groups, lazy=True)
    with pytest.raises(ValueError, match="backend"):
        GQLambda(2, 3, 0.1, 0.0, 0.5, trace_groups=groups, lazy=True, backend="numpy")
    with pytest.raises(ValueError, match="float64"):
        GQLambda(2, 3, 0.1, 0.0, 0.5, trace_groups=groups, lazy=True, dtype=np.float32)
    with pytest.raises(TypeError, match="lazy must be a bool"):
        GQLambda(2, 3, 0.1, 0.0, 0.5, trace_groups=groups, lazy=1)  # type: ignore[arg-type]


def _diverging_stream(n: int, d: int) -> list:
    """Rewards that overflow θ from step 6; γ = 0 at step 4, so step 5 restarts the trace."""
    phi = SparseFeatures(np.arange(n), None, n)
    return [
        (phi, 1.0, np.full(d, 1e299 * (t > 5)), np.zeros(d), 0.0 if t == 4 else 1.0)
        for t in range(12)
    ]


def test_divergence_raises_and_changes_nothing() -> None:
    """The lazy learner raises where the dense one does, naming the same step and demon."""
    d, n = 3, 4
    labels = np.zeros(d, dtype=np.int64)
    dense, _, lazy = _learners(d, n, np.array([0.5, 0.9, 0.5]), np.full(d, 0.9), labels)
    stream = _diverging_stream(n, d)
    messages = []
    for learner in (dense, lazy):
        with pytest.raises(FloatingPointError) as err:
            for t in range(len(stream) - 1):
                phi, rho, r, z, gamma = stream[t]
                before = copy.deepcopy(learner.get_state())
                learner.update(phi, rho, r, z, gamma, stream[t + 1][0])
        messages.append(str(err.value))
        after = learner.get_state()
        for key, value in before.items():  # (a refused step may synchronise the lazy weights)
            if not key.startswith("lazy"):
                np.testing.assert_array_equal(after[key], value, err_msg=key)
    assert messages[0] == messages[1]
    assert "demon 0" in messages[1] or "demon 1" in messages[1]
    _check_state(lazy, dense, stream[0][0])


def test_divergence_reset_matches_dense() -> None:
    d, n = 3, 4
    labels = np.zeros(d, dtype=np.int64)
    alpha = np.array([0.5, 0.9, 0.5])
    dense, _, lazy = _learners(d, n, alpha, np.full(d, 0.9), labels, on_divergence="reset")
    stream = _diverging_stream(n, d)
    for t in range(len(stream) - 1):
        phi, rho, r, z, gamma = stream[t]
        a = dense.update(phi, rho, r, z, gamma, stream[t + 1][0])
        b = lazy.update(phi, rho, r, z, gamma, stream[t + 1][0])
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
        _close(np.nan_to_num(b), np.nan_to_num(a), f"δ at {t}")
        np.testing.assert_array_equal(lazy.last_reset, dense.last_reset)
    assert dense.n_resets.sum() > 0
    np.testing.assert_array_equal(lazy.n_resets, dense.n_resets)
    _check_state(lazy, dense, stream[0][0])


def test_a_refused_step_that_restarts_the_trace_changes_nothing() -> None:
    """γ_t = 0 restarts the trace; if that step raises, the old trace must still be there."""
    d, n = 2, 5
    dense, _, lazy = _learners(d, n, 0.1, np.full(d, 0.9), np.zeros(d, dtype=np.int64))
    phi = SparseFeatures(np.array([0, 2]), None, n)
    pbar = SparseFeatures(np.array([1, 2]), None, n)
    for learner in (dense, lazy):
        for gamma in (0.9, 0.9, 0.0):  # the last γ_{t+1} = 0 makes the next γ_t λ ρ = 0
            learner.update(phi, 1.0, 1.0, 0.0, gamma, pbar)
    for learner in (dense, lazy):
        before = learner.get_state()
        assert np.abs(before["traces"]).sum() > 0
        with pytest.raises(FloatingPointError, match="step 4"):
            learner.update(phi, 1.0, 1e301, 0.0, 0.9, pbar)
        for key, value in learner.get_state().items():
            if not key.startswith("lazy"):  # (the refused step synchronised the lazy weights)
                np.testing.assert_array_equal(value, before[key], err_msg=key)
    _check_state(lazy, dense, phi)
