"""Control steps per second of the batched wheel simulator (``make bench``)."""

from __future__ import annotations

import numpy as np
import pytest

from horde.wheel import ROTATE, STOP, WheelBatch, desired_mode


@pytest.mark.parametrize("batch_size", [1, 256])
@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_bench_wheel_batch_step(benchmark, batch_size, noise):
    batch = WheelBatch("wood", batch_size, rng=0, encoder_noise=noise)
    # A square wave of 5-step ROTATE/STOP phases, so both regimes and stops are timed.
    actions = [np.full(batch_size, desired_mode(k, 5, 5), dtype=np.int64) for k in range(10)]
    batch.step(actions[0])
    counter = iter(range(10**9))

    def one_step():
        return batch.step(actions[next(counter) % 10])

    benchmark(one_step)
    assert ROTATE != STOP
