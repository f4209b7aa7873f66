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

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: What "another CPU" means here (see the module docstring).
FOREIGN_CPU = {
    "NUMBA_CPU_NAME": "generic",
    "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4",
    "OPENBLAS_CORETYPE": "Prescott",
}


def _fingerprint_in_a_process(extra_env: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in FOREIGN_CPU}
    env.update(extra_env)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    code = "import json, experiments.common.kernels as k; print(json.dumps(k.fingerprint()))"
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


def _digest_in_a_process(code: str, extra_env: dict[str, str]) -> str:
    env = {k: v for k, v in os.environ.items() if k not in FOREIGN_CPU}
    env.update(extra_env)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip().splitlines()[-1]


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 switches")
def test_many_questions_discounted_truths_give_the_same_bits_on_another_cpu() -> None:
    # numpy's γ ** arange(K) and a BLAS product of the weights with the signal gave other
    # last digits on an AMD and an Intel machine (many questions' truths, issue 18)
    code = (
        "import hashlib, numpy as np\n"
        "from experiments.many_questions.truths import discounted_sum\n"
        "x = np.random.default_rng(3).normal(size=(300, 40))\n"
        "out = b''.join(discounted_sum(g, x).tobytes() for g in (0.0, 0.5, 0.9, 0.95, 0.99))\n"
        "print(hashlib.sha256(out).hexdigest())\n"
    )
    assert _digest_in_a_process(code, {}) == _digest_in_a_process(code, FOREIGN_CPU)


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 switches")
def test_the_behaviour_regimes_ceiling_gives_the_same_bits_on_another_cpu() -> None:
    # least squares goes through LAPACK and BLAS; the ceiling stores its NRMSEs rounded
    code = (
        "import hashlib, json\n"
        "from experiments.behaviour_regimes.ceiling import CeilingRunSettings, ceiling_one\n"
        "from experiments.many_questions.settings import ManyQuestionsSettings\n"
        "q = ManyQuestionsSettings(wood_steps=300, suspended_steps=300, window_steps=150,\n"
        "                          truth_every=29, epsilon=0.05)\n"
        "r = ceiling_one(CeilingRunSettings(q, 3, 5), seed=4)\n"
        "print(hashlib.sha256(json.dumps(r, sort_keys=True).encode()).hexdigest())\n"
    )
    assert _digest_in_a_process(code, {}) == _digest_in_a_process(code, FOREIGN_CPU)
