"""Physical ground truths: the rollout, stopping counts, visit means, discounted returns."""

from __future__ import annotations

import numpy as np
import pytest

from horde.robot.truth import (
    Trajectory,
    discounted_returns,
    empirical_stopping_steps,
    hold,
    reachable_levels,
    roll_out,
    stopping_steps,
    visit_means,
)
from horde.robot.wheel import ROTATE, STOP, WheelBatch, make_params, rest_state, steady_state


def test_stopping_steps_agree_with_the_empirical_stopping_times() -> None:
    for surface, expected in (("wood", 7), ("suspended", 25)):
        start = steady_state(make_params(surface), 1)
        assert empirical_stopping_steps(surface, start, n_seeds=1).counts[0] == expected
        assert stopping_steps(WheelBatch(surface, 1), start)[0] == expected
    np.testing.assert_array_equal(stopping_steps(WheelBatch("wood", 3), rest_state(3)), [1, 1, 1])


def test_the_stopping_count_is_the_discounted_return_of_the_seed_question() -> None:
    start = steady_state(make_params("suspended"), 2)
    trajectory = Trajectory()
    roll_out(WheelBatch("suspended", 2), start, hold(STOP, 2), max_steps=40, observe=trajectory)
    ticks = trajectory.array("ticks")
    returns = discounted_returns(np.ones_like(ticks), ticks != 0)
    np.testing.assert_array_equal(returns, stopping_steps(WheelBatch("suspended", 2), start))
    assert discounted_returns([[1.0], [2.0], [4.0]], [[0.5], [0.5], [0.0]])[0] == 1 + 1 + 1
    with pytest.raises(ValueError, match="one shape"):
        discounted_returns(np.ones((2, 1)), np.ones((3, 1)))


def test_a_rollout_that_never_meets_its_terminal_condition_says_so() -> None:
    with pytest.raises(RuntimeError, match="max_steps=5"):
        roll_out(
            WheelBatch("wood", 1),
            rest_state(1),
            hold(ROTATE, 1),
            max_steps=5,
            terminal=lambda ticks: ticks < 0,
        )
    with pytest.raises(ValueError, match="max_steps"):
        roll_out(WheelBatch("wood", 1), rest_state(1), hold(ROTATE, 1), max_steps=0)


def test_visit_means_per_robot_and_state() -> None:
    means, counts = visit_means([1.0, 3.0, 5.0], [0, 0, 2], 3)
    np.testing.assert_array_equal(counts, [2, 0, 1])
    assert means[0] == 2.0 and np.isnan(means[1]) and means[2] == 5.0
    means2, counts2 = visit_means([1.0, 3.0, 5.0], [0, 0, 1], 2, state=[1, 0, 1], n_states=2)
    np.testing.assert_array_equal(counts2, [[1, 1], [0, 1]])
    assert means2[0, 1] == 1.0 and means2[1, 1] == 5.0 and np.isnan(means2[1, 0])


def test_reachable_levels_run_from_rest_to_full_speed() -> None:
    wood = reachable_levels("wood")
    assert wood[0] == 0 and wood[-1] == 7 and wood == sorted(set(wood))


def test_each_wheel_keeps_its_own_first_zero_reading() -> None:
    # one wheel at rest (its first reading is 0) beside one at full speed (7 steps on wood)
    full = steady_state(make_params("wood"), 1)
    start = type(full)(*(np.array([0.0, f[0]]) for f in full))
    np.testing.assert_array_equal(stopping_steps(WheelBatch("wood", 2), start), [1, 7])
