"""The stopping curve's behaviour: exact probabilities, bursts only from a zero reading, every
coast finished (experiments/stopping_curve/behaviour.py)."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.common.stream import Phase, record_stream
from experiments.stopping_curve.behaviour import RandomBursts
from horde.robot.encoding import ROTATE, STOP, seed_state


def _runs(actions: np.ndarray, value: int) -> list[tuple[int, int]]:
    """(start, length) of every maximal run of ``value`` in a 1-D action sequence."""
    runs, start = [], None
    for t, a in enumerate([*actions.tolist(), -1]):
        if a == value and start is None:
            start = t
        elif a != value and start is not None:
            runs.append((start, t - start))
            start = None
    return runs


def test_probabilities_are_the_plan_mixed_with_epsilon() -> None:
    behaviour = RandomBursts(max_burst_steps=3, epsilon=0.2)
    behaviour.reset(4, np.random.default_rng(0))
    # ROTATE half (any level), STOP half moving, STOP half at level 0 (a burst starts)
    state = seed_state(np.array([0, 5, 3, 0]), np.array([ROTATE, ROTATE, STOP, STOP]))
    p = behaviour.probabilities(state, 0)
    assert np.allclose(p.sum(axis=1), 1.0)
    assert p[:, ROTATE].tolist() == pytest.approx([0.9, 0.9, 0.1, 0.9])
    assert 1 <= behaviour.remaining[3] <= 3 and behaviour.remaining[2] == 0


def test_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="max_burst_steps"):
        RandomBursts(max_burst_steps=0, epsilon=0.01)
    with pytest.raises(ValueError, match="state"):
        b = RandomBursts(2, 0.01)
        b.reset(3, np.random.default_rng(0))
        b.probabilities(np.zeros(2, np.int64), 0)


@pytest.mark.parametrize("surface", ["wood", "suspended"])
def test_in_a_stream_bursts_start_at_zero_readings_and_every_coast_is_finished(
    surface: str,
) -> None:
    record = record_stream(
        RandomBursts(max_burst_steps=4, epsilon=0.0), [Phase(surface, 1500)], batch_size=3, seed=2
    )
    lengths: set[int] = set()
    for r in range(3):
        action, level, mode = record.action[:, r], record.level[:, r], record.mode[:, r]
        for start, length in _runs(action, ROTATE):
            if mode[start] == STOP:  # a burst: only from a zero reading, 1..4 steps
                assert level[start] == 0, (r, start)
                if mode[start : start + length].max() == STOP:  # wholly in the STOP half
                    assert 1 <= length <= 4
                    lengths.add(length)
            elif start > 0 and action[start - 1] == STOP:  # the ROTATE half after a coast
                assert level[start] == 0, (r, start)  # … only once the coast is over
        for start, length in _runs(action, STOP):  # every coast ends at a zero reading
            if start + length < len(action):
                assert level[start + length] == 0, (r, start, length)
    assert lengths == {1, 2, 3, 4}  # every burst length occurs
    # some coasts are under way when the ROTATE half begins, and go on (checked above)
    turned = (record.mode[1:] == ROTATE) & (record.mode[:-1] == STOP)
    assert (turned & (record.action[1:] == STOP)).any()
