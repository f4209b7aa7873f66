"""Tests of horde.sparse.SparseFeatures."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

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
