"""``python -m experiments.common.kernels``: run every numba kernel whose results reach a data
file (the five learners, dense and sparse, λ = 0 and λ > 0, with their θ-change norms; a horde
step; the wheel; the portable exp and log) and print their SHA-256 fingerprint. ``make
figures`` runs it first, to fill numba's on-disk cache; ``tests/test_cpu_independence.py``
runs it as if on another CPU."""

import hashlib
import json
from typing import Any

import numpy as np

import horde
from horde.learners.bounded import RetraceGQ, TreeBackupGQ
from horde.portable_math import exp as portable_exp
from horde.portable_math import log as portable_log


def fingerprint() -> dict[str, str]:
    """SHA-256 of the outputs of a few hundred steps of every kernel that reaches a data file."""
    rng = np.random.default_rng(12345)
    digests = _learner_digests(rng)
    digests["horde"] = _horde_digest(rng)
    wheels = horde.WheelBatch("wood", batch_size=4, rng=7)
    out = hashlib.sha256()
    for t in range(2000):
        ticks, levels, info = wheels.step(rng.integers(0, 2, 4))
        out.update(np.asarray(ticks).tobytes() + np.asarray(levels).tobytes())
        out.update(info["wheel_speed"].tobytes() + info["current"].tobytes())
        if t == 1000:
            wheels.set_surface("suspended")
    digests["wheel"] = out.hexdigest()
    digests["portable_math"] = _portable_math_digest(rng)
    return digests


def _portable_math_digest(rng: np.random.Generator) -> str:
    """The gradient bandit's softmax (exp) and the introspective rewards' log."""
    x = rng.uniform(-50.0, 50.0, 4096)
    out = hashlib.sha256(portable_exp(x).tobytes() + portable_log(np.abs(x)).tobytes())
    return out.hexdigest()


def _learner_digests(rng: np.random.Generator) -> dict[str, str]:
    """Each learner (the bounded-trace ones too), dense (64 features) and sparse (8 of 600
    active), at λ = 0 and 0.9."""
    n_demons = 3
    learners = {
        "gq": horde.GQLambda,
        "true_online": horde.TrueOnlineGQLambda,
        "autostep": horde.AutostepGQLambda,
        "tree_backup": TreeBackupGQ,
        "retrace": RetraceGQ,
    }
    digests = {}
    for name, cls in learners.items():
        for kind, n in (("dense", 64), ("sparse", 600)):
            for lam in (0.0, 0.9):
                learner: Any = cls(n_demons, n, alpha=0.01, eta=0.5, lam=lam)
                out = hashlib.sha256()
                for _ in range(300):
                    phi, phi_bar = _features(rng, kind, n), _features(rng, kind, n)
                    rho = rng.random(n_demons) * 1.5
                    r = rng.standard_normal(n_demons)
                    pi = {"pi": rng.random(n_demons)} if name == "tree_backup" else {}
                    delta = learner.update(phi, rho, r, 0.0, 0.9, phi_bar, **pi)
                    out.update(delta.tobytes())
                    for order in (1, 2, np.inf):
                        out.update(learner.last_theta_change_norm(order).tobytes())
                out.update(np.ascontiguousarray(learner.theta).tobytes())
                digests[f"{name}/{kind}/lam={lam}"] = out.hexdigest()
    return digests


def _features(rng: np.random.Generator, kind: str, n: int) -> Any:
    """Random features: n dense ones, or 8 of n active."""
    if kind == "dense":
        return rng.standard_normal(n) / 8.0
    active = rng.choice(n, 8, replace=False).astype(np.int64)
    return horde.SparseFeatures(active, rng.random(8), n)


def _horde_digest(rng: np.random.Generator) -> str:
    """A horde step: ρ, φ̄ (a policy-weighted product over the actions) and the curiosity."""
    questions = [
        horde.stopping_time_question(is_moving=lambda obs: obs[0] != 0),
        horde.discounted_return_question(
            lambda obs: float(obs[0]), 0.9, horde.ConstantPolicy([0.3, 0.7])
        ),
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
    return out.hexdigest()


if __name__ == "__main__":
    print(json.dumps(fingerprint(), indent=1))
