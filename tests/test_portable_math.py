"""exp and log with the same bits on every CPU (horde.portable_math, issue 18): close to the
C library's, the special values numpy gives, and the same bits under another CPU's dispatch."""

from __future__ import annotations

import math
import platform

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from horde.portable_math import exp, log
from tests.test_cpu_independence import FOREIGN_CPU, _digest_in_a_process


def _ulps(got: float, want: float) -> float:
    return abs(got - want) / math.ulp(want) if want else abs(got)


@given(st.floats(min_value=-708.0, max_value=709.0))
def test_exp_is_within_two_ulp_of_the_c_library(x: float) -> None:
    assert _ulps(float(exp(x)), math.exp(x)) <= 2.0


@given(st.floats(min_value=5e-324, max_value=1.7e308))
def test_log_is_within_two_ulp_of_the_c_library(x: float) -> None:
    assert _ulps(float(log(x)), math.log(x)) <= 2.0


def test_a_million_values_stay_within_two_ulp_of_numpy() -> None:
    rng = np.random.default_rng(0)
    for x, ours, theirs in (
        (rng.uniform(-700, 700, 10**6), exp, np.exp),
        (rng.uniform(-30, 0, 10**6), exp, np.exp),  # the softmax's range
        (np.exp(rng.uniform(-700, 700, 10**6)), log, np.log),
        (rng.uniform(0.5, 2.0, 10**6), log, np.log),  # around 1, where log is smallest
    ):
        want = theirs(x)
        assert np.max(np.abs(ours(x) - want) / np.spacing(np.abs(want))) <= 2.0


def test_the_special_values_are_numpys() -> None:
    x = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 710.0, -746.0, -1.0])
    with np.errstate(all="ignore"):
        np.testing.assert_array_equal(exp(x), np.exp(x))
        np.testing.assert_array_equal(log(x), np.log(x))
    assert exp(0.0) == 1.0 and log(1.0) == 0.0 and log(2.0) == math.log(2.0)
    assert exp(-745.0) == 5e-324  # the smallest subnormal, as the C library gives


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 switches")
def test_exp_and_log_give_the_same_bits_on_another_cpu() -> None:
    # np.exp and np.log take AVX-512 kernels on this machine and others without it
    code = (
        "import hashlib, numpy as np\n"
        "from horde.portable_math import exp, log\n"
        "x = np.random.default_rng(5).uniform(-700, 700, 200_000)\n"
        "out = exp(x).tobytes() + log(np.abs(x)).tobytes() + exp(-np.abs(x) / 50).tobytes()\n"
        "print(hashlib.sha256(out).hexdigest())\n"
    )
    assert _digest_in_a_process(code, {}) == _digest_in_a_process(code, FOREIGN_CPU)
