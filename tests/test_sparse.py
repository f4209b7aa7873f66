"""Tests of horde.sparse.SparseFeatures."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from horde.sparse import SparseFeatures


def test_binary_to_dense_sums_repeats() -> None:
    sf = SparseFeatures(np.array([0, 3, 3]), None, 5)
    np.testing.assert_array_equal(sf.to_dense(), [1, 0, 0, 2, 0])
    assert sf.indices.dtype == np.int64 and sf.shape == (5,) and sf.ndim == 1


def test_weighted_per_demon_to_dense() -> None:
    sf = SparseFeatures(np.array([[0, 1], [2, 2]]), np.array([[0.5, 2.0], [1.0, 3.0]]), 3)
    np.testing.assert_array_equal(sf.to_dense(), [[0.5, 2.0, 0.0], [0.0, 0.0, 4.0]])
    assert sf.shape == (2, 3)


def test_frozen() -> None:
    sf = SparseFeatures(np.array([1]), None, 2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sf.n_features = 3  # type: ignore[misc]


def test_combine_is_the_policy_weighted_sum() -> None:
    """φ̄ = Σ_a π(a) φ(s, a), repeats kept in the indices and summed by to_dense."""
    phis = [SparseFeatures(np.array([0, 2]), None, 4), SparseFeatures(np.array([2, 3]), None, 4)]
    pi = np.array([0.25, 0.75])
    bar = SparseFeatures.combine(phis, pi)
    assert bar.indices.shape == (4,)  # concatenated, not merged
    np.testing.assert_allclose(
        bar.to_dense(), 0.25 * phis[0].to_dense() + 0.75 * phis[1].to_dense()
    )


def test_combine_per_demon_policies() -> None:
    phis = [
        SparseFeatures(np.array([[0], [1]]), None, 3),
        SparseFeatures(np.array([[2], [2]]), np.array([[2.0], [1.0]]), 3),
    ]
    pi = np.array([[1.0, 0.0], [0.5, 0.5]])  # one target policy per demon
    bar = SparseFeatures.combine(phis, pi)
    np.testing.assert_allclose(bar.to_dense(), [[1.0, 0.0, 0.0], [0.0, 0.5, 0.5]])


@settings(max_examples=50, deadline=None)
@given(
    n=st.integers(1, 20),
    k=st.integers(0, 10),
    n_actions=st.integers(1, 4),
    seed=st.integers(0, 2**32 - 1),
)
def test_combine_matches_dense_sum(n: int, k: int, n_actions: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    phis = [
        SparseFeatures(rng.integers(0, n, k), rng.normal(size=k) if a % 2 else None, n)
        for a in range(n_actions)
    ]
    pi = rng.dirichlet(np.ones(n_actions))
    expected = sum(p * f.to_dense() for p, f in zip(pi, phis, strict=True))
    np.testing.assert_allclose(SparseFeatures.combine(phis, pi).to_dense(), expected, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        (dict(indices=np.array([0, 5])), ValueError, r"indices must be in \[0, 5\); got 5"),
        (dict(indices=np.array([-1])), ValueError, "indices.*-1"),
        (dict(indices=np.array([0.0, 1.0])), TypeError, "integer dtype"),
        (dict(indices=np.zeros((1, 1, 1), int)), ValueError, "indices must have shape"),
        (dict(values=np.ones(3)), ValueError, r"values must have the shape of indices \(2,\)"),
        (dict(values=np.array([1.0, np.nan])), ValueError, "values must be finite"),
        (dict(values=np.array(["a", "b"])), TypeError, "values"),
        (dict(n_features=0), ValueError, "n_features"),
        (dict(n_features=2.5), TypeError, "n_features"),
    ],
)
def test_bad_arguments(kwargs: dict, exc: type, match: str) -> None:
    full = dict(indices=np.array([0, 1]), values=None, n_features=5) | kwargs
    with pytest.raises(exc, match=match):
        SparseFeatures(**full)


def test_bad_combine_arguments() -> None:
    a = SparseFeatures(np.array([0]), None, 3)
    with pytest.raises(ValueError, match="at least one"):
        SparseFeatures.combine([], np.ones(0))
    with pytest.raises(TypeError, match=r"features\[1\]"):
        SparseFeatures.combine([a, np.ones(3)], np.ones(2))  # type: ignore[list-item]
    with pytest.raises(ValueError, match=r"features\[1\].*n_features=4"):
        SparseFeatures.combine([a, SparseFeatures(np.array([0]), None, 4)], np.ones(2))
    with pytest.raises(ValueError, match=r"weights must have shape \(2,\)"):
        SparseFeatures.combine([a, a], np.ones(3))
    with pytest.raises(ValueError, match="weights must be finite"):
        SparseFeatures.combine([a, a], np.array([0.5, np.nan]))
