"""Compile every numba kernel once, before the experiments run side by side.

``python -m experiments.common.kernels`` runs a few hundred steps of every kernel whose results
reach a data file (the three learners, dense and sparse, λ = 0 and λ > 0, with their θ-change
norms; a horde step; the wheel) and prints their SHA-256 fingerprint. ``make figures`` runs it
first, so that numba's on-disk cache holds every kernel before eight experiment processes
start (each would otherwise compile them all again); ``tests/test_cpu_independence.py`` runs
the same fingerprint as if on another CPU and requires the same bits.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np

__all__ = ["fingerprint"]


def fingerprint() -> dict[str, str]:
    """SHA-256 of the outputs of a few hundred steps of every kernel that reaches a data file."""
    import horde

    rng = np.random.default_rng(12345)
    digests: dict[str, str] = {}
    n_dense, n_sparse, k, n_demons = 64, 600, 8, 3
    learners: dict[str, Any] = {
        "gq": lambda n, lam: horde.GQLambda(n_demons, n, alpha=0.01, eta=0.5, lam=lam),
        "true_online": lambda n, lam: horde.TrueOnlineGQLambda(
            n_demons, n, alpha=0.01, eta=0.5, lam=lam
        ),
        "autostep": lambda n, lam: horde.AutostepGQLambda(
            n_demons, n, alpha=0.01, eta=0.5, lam=lam
        ),
    }
    for name, make in learners.items():
        for kind in ("dense", "sparse"):
            for lam in (0.0, 0.9):
                n = n_dense if kind == "dense" else n_sparse
                learner: Any = make(n, lam)
                out = hashlib.sha256()
                for _ in range(300):
                    phi: Any
                    phi_bar: Any
                    if kind == "dense":
                        phi = rng.standard_normal(n) / 8.0
                        phi_bar = rng.standard_normal(n) / 8.0
                    else:
                        phi = horde.SparseFeatures(
                            rng.choice(n, k, replace=False).astype(np.int64), rng.random(k), n
                        )
                        phi_bar = horde.SparseFeatures(
                            rng.choice(n, k, replace=False).astype(np.int64), rng.random(k), n
                        )
                    rho = rng.random(n_demons) * 1.5
                    r = rng.standard_normal(n_demons)
                    delta = learner.update(phi, rho, r, 0.0, 0.9, phi_bar)
                    out.update(delta.tobytes())
                    for order in (1, 2, np.inf):
                        out.update(learner.last_theta_change_norm(order).tobytes())
                out.update(np.ascontiguousarray(learner.theta).tobytes())
                digests[f"{name}/{kind}/lam={lam}"] = out.hexdigest()

    # a horde step: ρ, φ̄ (a policy-weighted product over the actions) and the curiosity reward
    def speed(obs: tuple[int, int]) -> float:
        return float(obs[0])

    questions = [
        horde.stopping_time_question(is_moving=lambda obs: obs[0] != 0),
        horde.discounted_return_question(speed, 0.9, horde.ConstantPolicy([0.3, 0.7])),
    ]
    demons = horde.Horde(horde.seed_features(), questions, alpha=0.1, eta=0.1, lam=0.9)
    out, obs = hashlib.sha256(), (0, 1)
    for t in range(2000):
        action = int(rng.random() < 0.5)
        level = min(obs[0] + 1, 7) if action else max(obs[0] - 1, 0)
        next_obs = (level, (t // 50) % 2)
        step = demons.step(obs, action, 0.5, next_obs)
        out.update(np.float64(step.curiosity).tobytes() + np.asarray(step.delta).tobytes())
        obs = next_obs
    digests["horde"] = out.hexdigest()

    wheels = horde.WheelBatch("wood", batch_size=4, rng=7)
    out = hashlib.sha256()
    for t in range(2000):
        ticks, levels, info = wheels.step(rng.integers(0, 2, 4))
        out.update(np.asarray(ticks).tobytes() + np.asarray(levels).tobytes())
        out.update(info["wheel_speed"].tobytes() + info["current"].tobytes())
        if t == 1000:
            wheels.set_surface("suspended")
    digests["wheel"] = out.hexdigest()
    return digests


if __name__ == "__main__":
    print(json.dumps(fingerprint(), indent=1))
