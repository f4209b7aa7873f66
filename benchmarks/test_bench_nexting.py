"""A nexting-size horde: 2000 demons × 6000 binary features (457 active), λ = 0.9, 4 timescales.

The setting of issue 12's speed target: on-policy (ρ = 1), η = 0 (so w stays 0), float64,
γ ∈ {0.8, 0.9, 0.95, 0.98} for a quarter of the demons each, one sparse φ_t shared by all and
φ̄_{t+1} = φ_{t+1}. Every configuration below takes the same steps of the same stream, timed
round-robin (so that machine noise hits them alike) and compared by medians:

* ``before``: the kernel as it was before this work (``_baseline_kernel``: one trace per
  demon, w streamed although it stays 0), on a state of its own;
* ``ungrouped``: ``GQLambda`` without trace groups (w skipped: η ≡ 0 and w ≡ 0);
* ``grouped``: ``GQLambda(trace_groups=γ's index)``, 4 shared traces;
* ``grouped_float32``: the same with ``dtype=np.float32``;
* ``lazy``: ``GQLambda(trace_groups=..., lazy=True)``, the O(k·D) lazy step
  (:mod:`horde.learners._gq_lazy`), whose periodic synchronisations (O(D·n), about every 21 steps
  here, when the γ = 0.8 group's trace scale (γλ)^t reaches 2^−10) fall inside the timed
  steps: its throughput is stated from the mean step time as well as the median;
* ``lam0`` and ``lam0_sparse_kernel``: every λ = 0 instead, through ``GQLambda`` (which picks
  the dense kernel here: 8·(457 + 457) ≥ 6000) and through the O(k) sparse kernel
  forced, to show the choice is the faster one at this size.

The memory-traffic bound of each: bytes it must move per step over the bandwidth of an
in-place stream ``x *= -1`` measured in the same run (16 bytes per element moved).
float32's accuracy: its predictions θᵀφ against float64's after the run, max relative error.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from _baseline_kernel import gq_step_unchecked
from test_bench_gq import _stream_seconds

from horde.learners.gq import GQLambda
from horde.sparse import SparseFeatures

N_DEMONS, N_FEATURES, N_ACTIVE = 2_000, 6_000, 457
GAMMAS = (0.8, 0.9, 0.95, 0.98)
LAM = 0.9
ROUNDS = 64  # enough steps for the lazy learner's synchronisations to be timed
ALPHA = 0.1 / N_ACTIVE


def test_bench_nexting(benchmark: Any) -> None:
    rng = np.random.default_rng(0)
    groups = np.repeat(np.arange(len(GAMMAS)), N_DEMONS // len(GAMMAS))
    gamma = np.asarray(GAMMAS)[groups]
    stream = [
        SparseFeatures(np.sort(rng.choice(N_FEATURES, N_ACTIVE, replace=False)), None, N_FEATURES)
        for _ in range(ROUNDS + 3)
    ]
    rewards = [rng.random(N_DEMONS) for _ in range(ROUNDS + 2)]

    learners = {
        "ungrouped": GQLambda(N_DEMONS, N_FEATURES, ALPHA, 0.0, LAM),
        "grouped": GQLambda(N_DEMONS, N_FEATURES, ALPHA, 0.0, LAM, trace_groups=groups),
        "grouped_float32": GQLambda(
            N_DEMONS, N_FEATURES, ALPHA, 0.0, LAM, trace_groups=groups, dtype=np.float32
        ),
        "lazy": GQLambda(N_DEMONS, N_FEATURES, ALPHA, 0.0, LAM, trace_groups=groups, lazy=True),
        "lam0": GQLambda(N_DEMONS, N_FEATURES, ALPHA, 0.0, 0.0),
        "lam0_sparse_kernel": GQLambda(N_DEMONS, N_FEATURES, ALPHA, 0.0, 0.0),
    }
    learners["lam0_sparse_kernel"]._sparse_lines_per_index = 0  # force the O(k) kernel
    # the kernel before this work, on its own (3, D, n) state
    before_state = np.zeros((3, N_DEMONS, N_FEATURES))
    before_params = np.zeros((8, N_DEMONS))
    before_params[5], before_params[7] = ALPHA, LAM
    before_scratch = np.zeros((4, N_FEATURES))
    before_norms, before_delta = np.zeros((3, N_DEMONS)), np.empty(N_DEMONS)
    empty_dense = np.zeros((1, 1))
    empty_val = np.zeros((1, 0))

    def step(name: str, t: int) -> None:
        phi, phi_bar = stream[t], stream[t + 1]
        if name == "before":
            before_params[0], before_params[1], before_params[3] = 1.0, rewards[t], gamma
            gq_step_unchecked(
                before_state,
                empty_dense,
                phi.indices.reshape(1, -1),
                empty_val,
                empty_dense,
                phi_bar.indices.reshape(1, -1),
                empty_val,
                1 | 4,
                before_scratch,
                before_params,
                before_norms,
                before_delta,
            )
        else:
            learners[name].update(phi, 1.0, rewards[t], 0.0, gamma, phi_bar)

    names = ["before", *learners]
    for name in names:
        step(name, 0)  # compile (or load the cache)
    times: dict[str, list[float]] = {name: [] for name in names}
    lazy_state = learners["lazy"]._lazy
    assert lazy_state is not None
    syncs_before = lazy_state.n_syncs
    for t in range(1, ROUNDS + 1):
        order = names if t % 2 else names[::-1]
        for name in order:
            start = time.perf_counter()
            step(name, t)
            times[name].append(time.perf_counter() - start)
    lazy_syncs = lazy_state.n_syncs - syncs_before  # inside the timed steps
    probe = stream[-1]  # every learner has taken the same ROUNDS + 1 steps
    p64 = learners["grouped"].predict(probe)
    p32 = learners["grouped_float32"].predict(probe)
    p_ungrouped = learners["ungrouped"].predict(probe)
    p_lazy = learners["lazy"].predict(probe)
    assert learners["lazy"]._lazy_live  # every timed step was a lazy one
    theta_grouped = learners["grouped"].theta
    lazy_theta_rel_diff = float(
        np.abs(learners["lazy"].theta - theta_grouped).max() / np.abs(theta_grouped).max()
    )
    benchmark.pedantic(step, args=("grouped", ROUNDS + 1), rounds=1, iterations=1)
    n_elements = N_DEMONS * N_FEATURES
    t_np, t_one_pass = _stream_seconds(n_elements // 3, 5)  # one (D·n) block read + written
    stream_gb_s = 16 * n_elements / min(t_np, t_one_pass) / 1e9
    # bytes each configuration must move per step (θ, w, e read and written once each)
    traffic = {
        "before": 48 * n_elements,
        "ungrouped": 32 * n_elements,
        "grouped": 16 * n_elements,
        "grouped_float32": 8 * n_elements,
        "lazy": 24 * N_ACTIVE * N_DEMONS,
        "lam0": 32 * n_elements,
        "lam0_sparse_kernel": 64 * 2 * (3 * N_ACTIVE) * N_DEMONS,
    }
    median = {name: float(np.median(v)) for name, v in times.items()}
    mean = {name: float(np.mean(v)) for name, v in times.items()}
    rows = {
        name: {
            "ms_per_step": median[name] * 1e3,
            "steps_per_s": 1.0 / median[name],
            "mean_steps_per_s": 1.0 / mean[name],
            "bytes_per_step": traffic[name],
            "bound_steps_per_s": stream_gb_s * 1e9 / traffic[name],
            "fraction_of_bound": (1.0 / median[name]) / (stream_gb_s * 1e9 / traffic[name]),
        }
        for name in names
    }
    benchmark.extra_info.update(
        {
            "n_demons": N_DEMONS,
            "n_features": N_FEATURES,
            "n_active": N_ACTIVE,
            "lam": LAM,
            "gammas": list(GAMMAS),
            "rounds": ROUNDS,
            "stream_GB_per_s": stream_gb_s,
            "rows": rows,
            "grouped_vs_ungrouped": median["ungrouped"] / median["grouped"],
            "grouped_vs_before": median["before"] / median["grouped"],
            "float32_vs_float64": median["grouped"] / median["grouped_float32"],
            # the lazy learner against the ungrouped one from mean step times (the lazy
            # learner's synchronisations included) and from medians
            "lazy_vs_ungrouped": mean["ungrouped"] / mean["lazy"],
            "lazy_vs_ungrouped_median": median["ungrouped"] / median["lazy"],
            "lazy_vs_grouped": mean["grouped"] / mean["lazy"],
            "lazy_mean_steps_per_s": 1.0 / mean["lazy"],
            "lazy_syncs": lazy_syncs,
            "lazy_steps_per_sync": ROUNDS / max(lazy_syncs, 1),
            "lazy_max_rel_diff": float(np.abs(p_lazy - p64).max() / np.abs(p64).max()),
            "lazy_theta_max_rel_diff": lazy_theta_rel_diff,
            "lam0_vs_sparse_kernel": median["lam0_sparse_kernel"] / median["lam0"],
            "float32_max_rel_error": float(np.abs(p32 - p64).max() / np.abs(p64).max()),
            "grouped_max_rel_diff": float(
                np.abs(p64 - p_ungrouped).max() / np.abs(p_ungrouped).max()
            ),
        }
    )
