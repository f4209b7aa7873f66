"""What the transactional divergence check costs, at 1000 demons × 10000 dense features.

Three ways of doing the same GQ(λ) step (λ = 0.9, η = 0.1, dense φ shared by all demons) on
one learner's state, timed interleaved (round-robin, so that machine noise hits all three
alike) and compared by their medians:

* ``checked``: ``GQLambda.update``, the library's transactional step (the fused sweep, whose
  rows the bounds of the last write prove finite);
* ``unchecked``: the kernel as it was before the check (``_baseline_kernel``), called on the
  same arrays with the same arguments;
* ``handed_out``: ``GQLambda.update`` right after ``learner.theta`` was read, so that the
  bounds are re-derived from the state first (an extra read of θ, w, e).

Results go into ``benchmark.extra_info``: ``overhead`` is the median over rounds of checked /
unchecked − 1 (each round's two timings are adjacent, in alternating order).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from _baseline_kernel import gq_step_unchecked

from horde.learners.gq import GQLambda

N_DEMONS, N_FEATURES = 1_000, 10_000
ROUNDS = 30


def test_bench_transaction_cost(benchmark: Any) -> None:
    rng = np.random.default_rng(0)
    gq = GQLambda(N_DEMONS, N_FEATURES, 1e-4, 0.1, 0.9)
    phi = rng.random(N_FEATURES) / N_FEATURES
    phi_bar = rng.random(N_FEATURES) / N_FEATURES
    args = (phi, 1.0, 1.0, 0.0, 0.9, phi_bar)
    gq.update(*args)  # compile (or load the cache)
    # The baseline kernel's arguments, on the learner's own arrays (its layout predates the
    # guard block; its scratch has 4 rows).
    empty_idx, empty_val = np.zeros((1, 0), dtype=np.int64), np.zeros((1, 0))
    scratch = np.zeros((4, N_FEATURES))
    delta = np.empty(N_DEMONS)
    state, params, norms = gq._state, gq._params, gq._norms
    dense_phi, dense_pbar = phi.reshape(1, -1), phi_bar.reshape(1, -1)

    def unchecked() -> None:
        params[:4] = np.array([1.0, 1.0, 0.0, 0.9])[:, None]
        gq_step_unchecked(
            state,
            dense_phi,
            empty_idx,
            empty_val,
            dense_pbar,
            empty_idx,
            empty_val,
            0,
            scratch,
            params,
            norms,
            delta,
        )

    def checked() -> None:
        gq.update(*args)

    def handed_out() -> None:
        _ = gq.theta
        gq.update(*args)

    unchecked()
    handed_out()
    times: dict[str, list[float]] = {"checked": [], "unchecked": [], "handed_out": []}
    cases = {"checked": checked, "unchecked": unchecked, "handed_out": handed_out}
    for i in range(ROUNDS):
        order = list(cases) if i % 2 == 0 else list(reversed(cases))  # no order bias
        for name in order:
            start = time.perf_counter()
            cases[name]()
            times[name].append(time.perf_counter() - start)
    # The ratio of each round's adjacent timings cancels the machine's slow drifts.
    paired = np.array(times["checked"]) / np.array(times["unchecked"])
    benchmark.pedantic(checked, rounds=3, iterations=1)
    median = {k: float(np.median(v)) for k, v in times.items()}
    benchmark.extra_info.update(
        {
            "n_demons": N_DEMONS,
            "n_features": N_FEATURES,
            "rounds": ROUNDS,
            "checked_ms": median["checked"] * 1e3,
            "unchecked_ms": median["unchecked"] * 1e3,
            "handed_out_ms": median["handed_out"] * 1e3,
            "overhead": float(np.median(paired)) - 1.0,
            "handed_out_ratio": median["handed_out"] / median["unchecked"],
        }
    )
    assert np.isfinite(gq.get_state()["theta"]).all()
