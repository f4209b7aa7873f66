"""Outputs that do not depend on the CPU: the same computation, bit for bit, on another CPU.

A rebuild must reproduce every committed number byte for byte on any machine, not only on
ours (issue 18). What made it differ was summation order: numba kernels compiled with
``fastmath`` (``reassoc``) sum in an order set by the CPU's vector width, and numpy's and
OpenBLAS's kernels are chosen per CPU at run time. This test runs one fingerprint of every
kernel whose results reach a data file (the three learners, dense and sparse, λ = 0 and λ > 0,
their θ-change norms behind the curiosity reward, a horde step, the wheel's physics) twice in
fresh processes: on this CPU, and as if on another one, with numba compiling for a generic
x86-64 (SSE2, no FMA, no AVX), numpy's run-time SIMD dispatch switched off and OpenBLAS on its
oldest kernels. The two fingerprints must be equal to the last bit.

(``NUMBA_CPU_NAME=generic`` changes the compiled code only where the code lets the compiler
choose; an ARM machine differs in the same way, so this is the check we can run on one x86.)
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent

#: What "another CPU" means here (see the module docstring).
FOREIGN_CPU = {
    "NUMBA_CPU_NAME": "generic",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4",
    "OPENBLAS_CORETYPE": "Prescott",
}


def fingerprint() -> dict[str, str]:
    """SHA-256 of the outputs of a few hundred steps of every kernel that reaches a data file."""
    import horde

    rng = np.random.default_rng(12345)
    digests: dict[str, str] = {}
    n_dense, n_sparse, k, n_demons = 64, 600, 8, 3
    learners = {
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
                learner = make(n, lam)
                out = hashlib.sha256()
                for _ in range(300):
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


def _fingerprint_in_a_process(extra_env: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in FOREIGN_CPU}
    env.update(extra_env)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    code = "import json, tests.test_cpu_independence as t; print(json.dumps(t.fingerprint()))"
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return dict(json.loads(done.stdout.strip().splitlines()[-1]))


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 switches")
def test_every_kernel_gives_the_same_bits_on_another_cpu() -> None:
    here = _fingerprint_in_a_process({})
    there = _fingerprint_in_a_process(FOREIGN_CPU)
    differ = sorted(name for name in here if here[name] != there.get(name))
    assert not differ, f"these outputs depend on the CPU: {differ}"
