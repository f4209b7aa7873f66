"""The λ = 0 update on sparse features against the dense kernel, interleaved, at every size.

For each size of ``test_bench_gq.SIZES``, two learners with every λ = 0 (η = 0.1) take the
same steps: one is given sparse binary φ_t and φ̄_{t+1} (``GQLambda`` then takes its O(k)
sparse kernel, or the dense kernel where that is faster), the other the same features as
dense arrays (the dense kernel). They are timed round-robin, in alternating order, and
compared by the median over rounds of the ratio of a round's two timings (dense / sparse:
above 1 means the sparse path is faster).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest
from test_bench_gq import SIZES

from horde.learners.gq import GQLambda
from horde.sparse import SparseFeatures


@pytest.mark.parametrize(
    ("n_demons", "n_features", "n_active"), SIZES, ids=[f"{d}x{n}" for d, n, _ in SIZES]
)
def test_bench_lam0(benchmark: Any, n_demons: int, n_features: int, n_active: int) -> None:
    rng = np.random.default_rng(0)
    big = n_demons * n_features >= 1_000_000
    rounds = 30 if big else 300
    k = min(n_active, n_features)
    feats = [
        SparseFeatures(rng.choice(n_features, k, replace=False), None, n_features)
        for _ in range(rounds + 2)
    ]
    dense = [f.to_dense() for f in feats]
    sparse_gq = GQLambda(n_demons, n_features, 1e-4, 0.1, 0.0)
    dense_gq = GQLambda(n_demons, n_features, 1e-4, 0.1, 0.0)
    sparse_gq.update(feats[0], 1.0, 1.0, 0.0, 0.9, feats[1])  # compile / load the cache
    dense_gq.update(dense[0], 1.0, 1.0, 0.0, 0.9, dense[1])
    ratios, t_sparse, t_dense = [], [], []
    for t in range(1, rounds + 1):
        order = ("sparse", "dense") if t % 2 else ("dense", "sparse")
        took = {}
        for name in order:
            gq, f = (sparse_gq, feats) if name == "sparse" else (dense_gq, dense)
            start = time.perf_counter()
            gq.update(f[t], 1.0, 1.0, 0.0, 0.9, f[t + 1])
            took[name] = time.perf_counter() - start
        ratios.append(took["dense"] / took["sparse"])
        t_sparse.append(took["sparse"])
        t_dense.append(took["dense"])
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)
    benchmark.extra_info.update(
        {
            "n_demons": n_demons,
            "n_features": n_features,
            "n_active": k,
            # the kernel GQLambda picks for the sparse features (its rule, 8·(k_φ + k_φ̄) < n)
            "kernel": "O(k) sparse" if 8 * (k + k) < n_features else "dense",
            "rounds": rounds,
            "sparse_steps_per_s": 1.0 / float(np.median(t_sparse)),
            "dense_steps_per_s": 1.0 / float(np.median(t_dense)),
            "ratio": float(np.median(ratios)),
        }
    )
    np.testing.assert_allclose(sparse_gq.theta, dense_gq.theta, rtol=1e-9, atol=1e-15)
