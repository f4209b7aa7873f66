"""Speed of GQLambda.update against a per-demon numpy loop and a memory-streaming bound.

Run with ``make bench``. For each (D demons, n features) and feature kind (dense, or sparse
binary with 32 active, 457 at nexting's size), pytest-benchmark times ``update``; in the
same run this module times

* a straightforward numpy implementation that loops over demons (the "loop" ratio; it uses
  dense features, as a straightforward implementation would), and
* the streaming reference: an in-place pass ``x *= -1`` over a (3, D·n) float64 block, the
  size and layout of θ, w and e. Each element is read once and written once, with no
  temporaries and no extra read-for-ownership (the line being written was just read), which is
  exactly the traffic a dense step cannot avoid: 48·D·n bytes. So the reference's time *is*
  the time of the fastest possible dense step, and its bandwidth is 48·D·n bytes / that time.
  It is timed as numpy (``np.multiply(x, -1.0, out=x)``) and as a one-pass numba loop; the
  bound is the faster of the two (best of several runs, while the update's time is a median),
  so "of bound" can exceed 1 only by measurement noise -- except for ``sparse_lam0``.

``sparse_lam0`` has every λ = 0, where the step is O(k) per demon rather than O(n); its
"fraction of the bound" exceeds 1 because that bound assumes a dense pass.

Where the state fits in a cache the bound is that cache's bandwidth, not DRAM's: each row
records the state's size, and the machine info (``caches``, from sysfs) the cache sizes.

Results go into ``benchmark.extra_info`` and a table printed at the end of the session.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numba as nb
import numpy as np
import pytest

from horde.learners.gq import GQLambda
from horde.sparse import SparseFeatures

# (D demons, n features, active indices of the sparse cases); the last is nexting's size
SIZES = [(1, 32, 32), (100, 1_000, 32), (1_000, 10_000, 32), (2_000, 6_000, 457)]


def _best_time(fn: Callable[[], object], repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return float(best)


def _loop_step(state: dict[str, Any], phi, rho, r, z, gamma, phi_bar) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The straightforward implementation: the equations in numpy, one demon at a time."""
    theta, w, e, gamma_t = state["theta"], state["w"], state["e"], state["gamma_t"]
    alpha, eta, lam = state["alpha"], state["eta"], state["lam"]
    delta = np.empty(theta.shape[0])
    norms = np.empty(theta.shape[0])
    for d in range(theta.shape[0]):
        delta[d] = r + (1 - gamma) * z + gamma * theta[d] @ phi_bar - theta[d] @ phi
        e[d] = phi + gamma_t[d] * lam[d] * rho * e[d]
        w_e, w_phi = w[d] @ e[d], w[d] @ phi
        d_theta = alpha[d] * (delta[d] * e[d] - gamma * (1 - lam[d]) * w_e * phi_bar)
        theta[d] += d_theta
        w[d] += alpha[d] * eta[d] * (delta[d] * e[d] - w_phi * phi)
        norms[d] = np.linalg.norm(d_theta)
        if not (np.isfinite(theta[d]).all() and np.isfinite(w[d]).all()):
            raise FloatingPointError(f"demon {d}")
        gamma_t[d] = gamma
    return delta


@nb.njit(cache=True)
def _one_pass_stream(x, s):  # type: ignore[no-untyped-def]
    for j in range(x.shape[0]):
        for i in range(x.shape[1]):
            x[j, i] *= s


def _stream_seconds(n_elements: int, repeats: int) -> tuple[float, float]:
    """Best seconds of an in-place numpy and a one-pass numba stream over a (3, n_elements) block.

    Multiplying by -1 reads and writes every element once and keeps the values (and so the
    timing: no denormals) the same from run to run.
    """
    x = np.random.default_rng(1).random((3, n_elements))
    np.multiply(x, -1.0, out=x)  # touch the pages outside the timing
    _one_pass_stream(x, -1.0)  # compile / load from cache
    t_numpy = _best_time(lambda: np.multiply(x, -1.0, out=x), repeats)
    t_one_pass = _best_time(lambda: _one_pass_stream(x, -1.0), repeats)
    return t_numpy, t_one_pass


@pytest.mark.parametrize("features", ["dense", "sparse", "sparse_lam0"])
@pytest.mark.parametrize(
    ("n_demons", "n_features", "n_active"), SIZES, ids=[f"{d}x{n}" for d, n, _ in SIZES]
)
def test_update(
    benchmark: Any,
    gq_rows: list[dict[str, Any]],
    n_demons: int,
    n_features: int,
    n_active: int,
    features: str,
) -> None:
    big = n_demons * n_features >= 1_000_000
    rng = np.random.default_rng(0)
    # ρ = 1 and a small α keep the repeated transition from growing the weights without end.
    alpha, eta, lam = 1e-4, 0.1, 0.9
    if features == "sparse_lam0":
        lam = 0.0  # every λ = 0: GQLambda takes its O(k) sparse path
    gq = GQLambda(n_demons, n_features, alpha, eta, lam)
    if features == "dense":
        phi = rng.random(n_features) / n_features
        phi_bar = rng.random(n_features) / n_features
        phi_dense, phi_bar_dense = phi, phi_bar
    else:
        k = min(n_active, n_features)
        phi = SparseFeatures(rng.choice(n_features, k, replace=False), None, n_features)
        phi_bar = SparseFeatures(rng.choice(n_features, k, replace=False), None, n_features)
        phi_dense, phi_bar_dense = phi.to_dense(), phi_bar.to_dense()
    args = (phi, 1.0, 1.0, 0.0, 0.9, phi_bar)
    gq.update(*args)  # compile (or load the cache) outside the timing
    if big:
        benchmark.pedantic(gq.update, args=args, rounds=8, iterations=1, warmup_rounds=1)
    else:
        benchmark(gq.update, *args)
    if benchmark.stats is None:  # --benchmark-disable: nothing was timed
        return
    t_step = float(benchmark.stats.stats.median)

    state = {
        "theta": np.zeros((n_demons, n_features)),
        "w": np.zeros((n_demons, n_features)),
        "e": np.zeros((n_demons, n_features)),
        "gamma_t": np.zeros(n_demons),
        "alpha": np.full(n_demons, alpha),
        "eta": np.full(n_demons, eta),
        "lam": np.full(n_demons, lam),
    }
    loop_args = (1.0, 1.0, 0.0, 0.9)

    def loop_once() -> None:
        _loop_step(state, phi_dense, *loop_args, phi_bar_dense)

    loop_once()
    t_loop = _best_time(loop_once, 3 if big else 200)

    n_elements = n_demons * n_features
    stream_bytes = 48 * n_elements  # read and write θ, w and e once
    t_np_stream, t_1p_stream = _stream_seconds(n_elements, 10 if big else 200)
    t_bound = min(t_np_stream, t_1p_stream)  # seconds of the fastest possible dense step
    row = {
        "n_demons": n_demons,
        "n_features": n_features,
        "features": features,
        "n_active": n_active if features != "dense" else n_features,
        "us_per_step": t_step * 1e6,
        "steps_per_s": 1.0 / t_step,
        "updates_per_s": n_elements / t_step,
        "loop_us_per_step": t_loop * 1e6,
        "speedup_vs_loop": t_loop / t_step,
        "state_bytes": 24 * n_elements,
        "stream_numpy_GB_per_s": stream_bytes / t_np_stream / 1e9,
        "stream_one_pass_GB_per_s": stream_bytes / t_1p_stream / 1e9,
        "stream_GB_per_s": stream_bytes / t_bound / 1e9,
        "bound_steps_per_s": 1.0 / t_bound,
        "fraction_of_bound": t_bound / t_step,
    }
    benchmark.extra_info.update(row)
    gq_rows.append(row)
