"""Control steps per second of the batched wheel simulator (``make bench``)."""

from __future__ import annotations

import numpy as np
import pytest

from horde.robot.wheel import ROTATE, STOP, WheelBatch, desired_mode


@pytest.mark.parametrize("batch_size", [1, 256])
@pytest.mark.parametrize("noise", [0.0, 0.05])
@pytest.mark.parametrize("half_period", [5, 50])
def test_bench_wheel_batch_step(benchmark, batch_size, noise, half_period):
    """One control step of B wheels under a square wave: 5 steps (a stress test where most
    steps hold a regime change) or the seed's 50."""
    batch = WheelBatch("wood", batch_size, rng=0, encoder_noise=noise)
    cycle = 2 * half_period
    actions = [
        np.full(batch_size, desired_mode(k, half_period, half_period), dtype=np.int64)
        for k in range(cycle)
    ]
    batch.step(actions[0])
    counter = iter(range(10**9))

    def one_step():
        return batch.step(actions[next(counter) % cycle])

    benchmark(one_step)
    assert ROTATE != STOP
