"""The ``learner=`` argument of Horde and StoppingDemons: GQ(λ) by default, bit for bit, and
any learner with GQLambda's contract when asked."""

from __future__ import annotations

import numpy as np
import pytest

from horde.features import OneHotStateAction
from horde.horde import Horde
from horde.learners.autostep import AutostepGQLambda
from horde.learners.gq import GQLambda
from horde.learners.true_online import TrueOnlineGQLambda
from horde.questions import ConstantPolicy, discounted_return_question, stopping_time_question
from horde.stopping import N_SEED_STATES, StoppingDemons

LEARNERS = [GQLambda, TrueOnlineGQLambda, AutostepGQLambda]


def _stopping_stream(seed: int, batch: int, n_steps: int):
    rng = np.random.default_rng(seed)
    for _ in range(n_steps):
        action = rng.integers(0, 2, batch)
        b = np.where(action == 0, 0.7, 0.3)
        yield (
            rng.integers(0, N_SEED_STATES, batch),
            action,
            b,
            rng.integers(0, 3, batch),
            rng.integers(0, N_SEED_STATES, batch),
        )


def test_stopping_demons_default_is_gq_lambda_bit_for_bit() -> None:
    default = StoppingDemons(4, 0.1, 0.0, 0.9)
    explicit = StoppingDemons(4, 0.1, 0.0, 0.9, learner=GQLambda)
    assert type(default.learner) is GQLambda
    for step in _stopping_stream(0, 4, 300):
        np.testing.assert_array_equal(default.update(*step), explicit.update(*step))
    np.testing.assert_array_equal(default.stop_values(), explicit.stop_values())


@pytest.mark.parametrize("learner", LEARNERS)
def test_stopping_demons_drive_the_learner_they_are_given(learner: type) -> None:
    """The demons' rows equal the learner driven by hand with the seed's one-hot features."""
    demons = StoppingDemons(3, 0.2, 0.5, 0.8, learner=learner)
    ref = learner(3, 32, 0.2, 0.5, 0.8, backend="numpy")
    assert type(demons.learner) is learner
    rows = np.arange(3)
    for state, action, b, reading, nxt in _stopping_stream(1, 3, 300):
        phi = np.zeros((3, 32))
        phi[rows, action * N_SEED_STATES + state] = 1.0
        phi_bar = np.zeros((3, 32))
        phi_bar[rows, nxt] = 1.0  # π = STOP = action 0
        got = demons.update(state, action, b, reading, nxt)
        want = ref.update(phi, (action == 0) / b, 1.0, 0.0, (reading != 0) * 1.0, phi_bar)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(demons.curiosity(), ref.last_theta_change_norm(2), rtol=1e-12)
    np.testing.assert_allclose(demons.stop_values(), ref.theta[:, :N_SEED_STATES], rtol=1e-12)


@pytest.mark.parametrize("learner", LEARNERS)
def test_horde_takes_a_learner(learner: type) -> None:
    questions = [
        stopping_time_question(lambda obs: obs[0] != 0),
        discounted_return_question(lambda obs: float(obs[0]), 0.9, ConstantPolicy([0.5, 0.5])),
    ]
    features = OneHotStateAction((4,), 2)
    horde = Horde(features, questions, alpha=0.1, eta=0.5, lam=0.7, learner=learner)
    ref = learner(2, 8, alpha=0.1, eta=0.5, lam=0.7, backend="numpy")
    assert type(horde.learner) is learner
    rng = np.random.default_rng(2)
    obs = (0,)
    for _ in range(200):
        a = int(rng.random() < 0.5)
        nxt = (int(rng.integers(0, 4)),)
        step = horde.step(obs, a, 0.5, nxt)
        phi = np.zeros(8)
        phi[a * 4 + obs[0]] = 1.0
        phi_bar = np.zeros((2, 8))
        phi_bar[0, nxt[0]] = 1.0  # STOP
        phi_bar[1, [nxt[0], 4 + nxt[0]]] = 0.5  # uniform
        rho = np.array([(a == 0) / 0.5, 1.0])
        want = ref.update(phi, rho, step.cumulant, step.outcome, step.gamma, phi_bar)
        np.testing.assert_allclose(step.delta, want, rtol=1e-12, atol=1e-12)
        obs = nxt
    np.testing.assert_allclose(horde.theta, ref.theta, rtol=1e-12, atol=1e-12)


def test_default_horde_learner_is_gq_lambda() -> None:
    horde = Horde(OneHotStateAction((4,), 2), [stopping_time_question(lambda o: o[0] != 0)], 0.1)
    assert type(horde.learner) is GQLambda


def test_bad_learner_is_rejected_by_name() -> None:
    with pytest.raises(TypeError, match="learner"):
        StoppingDemons(2, 0.1, 0.0, 0.9, learner="true online")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="learner"):
        Horde(
            OneHotStateAction((4,), 2),
            [stopping_time_question(lambda o: o[0] != 0)],
            0.1,
            learner=3,  # type: ignore[arg-type]
        )
