"""The seed's encoding: state index, labels, ρ for π = STOP, and refusal of non-integers."""

from __future__ import annotations

import numpy as np
import pytest

from horde.robot.encoding import (
    FIG1_STATE,
    N_LEVELS,
    N_SEED_STATES,
    seed_features,
    seed_state,
    state_action_index,
    state_label,
    state_level,
    state_mode,
    stop_block,
    stop_rho,
)


def test_the_state_index_and_its_inverse() -> None:
    assert N_LEVELS == 8 and N_SEED_STATES == 16 and FIG1_STATE == 14
    s = seed_state(np.arange(8), 1)
    np.testing.assert_array_equal(s, 2 * np.arange(8) + 1)
    np.testing.assert_array_equal(state_level(s), np.arange(8))
    assert np.all(state_mode(s) == 1)
    assert state_label(FIG1_STATE) == "q_level7_mode0"
    assert int(state_action_index(3, 1)) == 19
    theta = np.arange(64.0).reshape(2, 32)
    np.testing.assert_array_equal(stop_block(theta), theta[:, :16])


def test_a_non_integer_or_out_of_range_level_is_refused() -> None:
    with pytest.raises(ValueError, match="level must hold whole numbers"):
        seed_state(1.99, 1)
    with pytest.raises(ValueError, match="level must hold whole numbers"):
        seed_features().state_index((1.99, 1))
    with pytest.raises(ValueError, match=r"level must be in 0\.\.7"):
        seed_state(8, 0)
    with pytest.raises(ValueError, match="mode must be 0 or 1"):
        seed_state(1, 2)
    assert seed_features().state_index((2.0, 1)) == 5


def test_rho_for_the_stop_policy() -> None:
    np.testing.assert_array_equal(stop_rho([0, 1, 0], [0.5, 0.5, 0.25]), [2.0, 0.0, 4.0])
