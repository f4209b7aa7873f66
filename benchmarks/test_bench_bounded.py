"""Speed of the bounded-trace learners (TreeBackupGQ, RetraceGQ) against GQLambda at nexting's
size: D = 2000 demons, n = 6000 features, 457 active binary (sparse φ_t and φ̄_{t+1}), λ = 0.9,
η = 0 (both then take GQLambda's own kernel, w skipped) and η = 0.1 (the bounded kernel of
:mod:`horde.learners._bounded_kernels` against GQLambda's with w).

Run with ``make bench``. pytest-benchmark times the new learner's ``update``; in the same test
GQLambda in the same configuration is timed the same way (median of the same rounds), and
``extra_info`` records both and ``speed_vs_gq`` = GQ(λ)'s seconds per step / the new
learner's (issue 19's target: ≥ 2/3).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest

from horde.learners import GQLambda, RetraceGQ, TreeBackupGQ
from horde.sparse import SparseFeatures

N_DEMONS, N_FEATURES, N_ACTIVE, LAM = 2_000, 6_000, 457, 0.9
ROUNDS = 8


def _median_seconds(step: Any, rounds: int) -> float:
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        step()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


@pytest.mark.parametrize("eta", [0.0, 0.1])
@pytest.mark.parametrize("cls", [TreeBackupGQ, RetraceGQ], ids=["tree_backup", "retrace"])
def test_bench_bounded(benchmark: Any, cls: type, eta: float) -> None:
    rng = np.random.default_rng(0)
    phi = SparseFeatures(rng.choice(N_FEATURES, N_ACTIVE, replace=False), None, N_FEATURES)
    phi_bar = SparseFeatures(rng.choice(N_FEATURES, N_ACTIVE, replace=False), None, N_FEATURES)
    # ρ = π = 1 and a small α keep the repeated transition from growing the weights without end
    args = (phi, 1.0, 1.0, 0.0, 0.9, phi_bar)
    ours = cls(N_DEMONS, N_FEATURES, 1e-4, eta, LAM)
    ours.update(*args, pi=1.0)  # compile (or load the cache) outside the timing
    benchmark.pedantic(
        lambda: ours.update(*args, pi=1.0), rounds=ROUNDS, iterations=1, warmup_rounds=1
    )
    if benchmark.stats is None:  # --benchmark-disable: nothing was timed
        return
    t_ours = float(benchmark.stats.stats.median)
    gq = GQLambda(N_DEMONS, N_FEATURES, 1e-4, eta, LAM)
    gq.update(*args)
    gq.update(*args)  # the warm-up round, as pedantic's
    t_gq = _median_seconds(lambda: gq.update(*args), ROUNDS)
    benchmark.extra_info.update(
        {
            "learner": cls.__name__,
            "n_demons": N_DEMONS,
            "n_features": N_FEATURES,
            "n_active": N_ACTIVE,
            "lam": LAM,
            "eta": eta,
            "us_per_step": t_ours * 1e6,
            "gq_us_per_step": t_gq * 1e6,
            "speed_vs_gq": t_gq / t_ours,
        }
    )
