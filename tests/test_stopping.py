"""The batched time-to-stop demons: one GQ(λ) row per robot, and every bad input named."""

from __future__ import annotations

import numpy as np
import pytest

from horde.learners.gq import GQLambda
from horde.stopping import N_SEED_STATES, StoppingDemons, seed_state


def test_each_robot_learns_its_own_stop_from_its_own_stream() -> None:
    """Robot 0 stops in 2 steps from level 2, robot 1 in 1 step from level 1."""
    demons = StoppingDemons(2, alpha=0.5, eta=0.0, lam=0.0)
    for _ in range(300):
        s0 = seed_state([2, 1], [0, 0])
        s1 = seed_state([1, 0], [0, 0])
        demons.update(s0, np.array([0, 0]), np.array([1.0, 1.0]), np.array([50, 0]), s1)
        s2 = seed_state([0, 0], [0, 0])
        demons.update(s1, np.array([0, 0]), np.array([1.0, 1.0]), np.array([0, 0]), s2)
    values = demons.stop_values()
    assert values[0, seed_state(2, 0)] == pytest.approx(2.0, rel=1e-6)
    assert values[1, seed_state(1, 0)] == pytest.approx(1.0, rel=1e-6)


def test_updates_equal_the_learner_driven_by_hand() -> None:
    rng = np.random.default_rng(0)
    demons = StoppingDemons(3, alpha=0.1, eta=0.2, lam=0.8, backend="numpy")
    ref = GQLambda(3, 2 * N_SEED_STATES, 0.1, 0.2, 0.8, backend="numpy")
    for _ in range(50):
        s, s2 = rng.integers(0, 16, 3), rng.integers(0, 16, 3)
        a = rng.integers(0, 2, 3)
        b = np.where(a == 0, 0.7, 0.3)
        ticks = rng.integers(0, 3, 3)
        delta = demons.update(s, a, b, ticks, s2)
        phi = np.zeros((3, 32))
        phi[np.arange(3), a * 16 + s] = 1.0
        phi_bar = np.zeros((3, 32))
        phi_bar[np.arange(3), s2] = 1.0
        expected = ref.update(phi, (a == 0) / b, 1.0, 0.0, (ticks != 0).astype(float), phi_bar)
        np.testing.assert_allclose(delta, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(demons.learner.theta, ref.theta, rtol=1e-12, atol=1e-12)


def test_bad_inputs_are_named_and_change_nothing() -> None:
    demons = StoppingDemons(2, alpha=0.1, eta=0.0, lam=0.5)
    ok = {
        "state": np.array([3, 4]),
        "action": np.array([0, 1]),
        "behaviour_probability": np.array([0.5, 0.5]),
        "next_reading": np.array([10, 0]),
        "next_state": np.array([5, 0]),
    }
    cases = [
        ("state", np.array([3, 20]), r"state must be in \[0, 16\); got values \[3, 20\]"),
        ("action", np.array([0, 2]), r"action must be in \[0, 2\)"),
        ("next_state", np.array([-1, 0]), r"next_state must be in \[0, 16\)"),
        ("state", np.array([3.0, 4.0]), r"state must be an int array of shape \(2,\)"),
        ("next_reading", np.array([1, 2, 3]), r"next_reading must be an int array of shape"),
        ("behaviour_probability", np.array([0.0, 0.5]), r"behaviour_probability must have"),
    ]
    for name, bad, match in cases:
        with pytest.raises(ValueError, match=match):
            demons.update(**{**ok, name: bad})
        assert not demons.learner.theta.any() and demons.learner.steps == 0
    with pytest.raises(ValueError, match=r"level must be in 0\.\.7"):
        seed_state([8], [0])
    with pytest.raises(ValueError, match="mode must be 0 or 1"):
        seed_state([1], [2])


def test_predict_refuses_non_finite_features_on_every_backend() -> None:
    for backend in ("numba", "numpy"):
        learner = GQLambda(1, 3, 0.1, 0.0, 0.0, backend=backend)
        with pytest.raises(ValueError, match="phi must be finite"):
            learner.predict(np.array([1.0, np.nan, 0.0]))
