"""Behaviours: exact probabilities, hand-computed learning steps, and bad input named."""

from __future__ import annotations

import numpy as np
import pytest

from horde.robot.behaviours import (
    Alternation,
    Behaviour,
    CuriosityQLearning,
    GradientBandit,
    TaskQLearning,
    UniformRandom,
    sample_actions,
)

STOP, ROTATE = 0, 1


def _all_behaviours() -> list[Behaviour]:
    return [
        TaskQLearning(),
        Alternation(1),
        Alternation(7),
        UniformRandom(),
        CuriosityQLearning(weight=1.0),
        CuriosityQLearning(weight=0.3, curiosity_scale=2.0),
        GradientBandit([TaskQLearning(), UniformRandom(), Alternation(2)], block_steps=3),
    ]


@pytest.mark.parametrize("behaviour", _all_behaviours(), ids=lambda b: b.name)
def test_probabilities_are_exact_distributions_with_stop_always_possible(
    behaviour: Behaviour,
) -> None:
    rng = np.random.default_rng(0)
    b = 5
    behaviour.reset(b, rng)
    state = rng.integers(0, 16, b)
    for t in range(40):
        p = behaviour.probabilities(state, t)
        assert p.shape == (b, 2)
        np.testing.assert_allclose(p.sum(axis=1), 1.0, rtol=0, atol=1e-12)
        assert np.all(p[:, STOP] >= behaviour.epsilon / 2 - 1e-15) and np.all(p[:, STOP] > 0)
        a = sample_actions(p, rng.random(b))
        nxt = rng.integers(0, 16, b)
        behaviour.observe(state, a, (a == ROTATE) * 1.0, rng.random(b), nxt, t)
        state = nxt


def test_alternation_follows_its_half_period_with_epsilon_mixed_in() -> None:
    alt = Alternation(3, epsilon=0.1)
    alt.reset(2, np.random.default_rng(0))
    s = np.zeros(2, np.int64)
    rotate, stop = [0.05, 0.95], [0.95, 0.05]
    expected = [rotate] * 3 + [stop] * 3 + [rotate]
    for t, row in enumerate(expected):
        np.testing.assert_allclose(alt.probabilities(s, t), [row, row])
    assert alt.name == "alternate_3"


def test_uniform_random_is_one_half() -> None:
    u = UniformRandom()
    u.reset(3, np.random.default_rng(0))
    np.testing.assert_array_equal(u.probabilities(np.zeros(3, np.int64), 0), 0.5)


def test_task_q_learning_step_by_hand() -> None:
    # Q(s,a) ← Q + α [R + γ max Q(s') − Q]; with α = 0.5, γ = 0 and R = 1: Q = 0.5.
    beh = TaskQLearning(n_states=4, step_size=0.5, discount=0.0, epsilon=0.1)
    beh.reset(2, np.random.default_rng(0))
    s = np.array([1, 2])
    np.testing.assert_allclose(beh.probabilities(s, 0), 0.5)  # ties broken uniformly
    beh.observe(s, np.array([ROTATE, STOP]), np.array([1.0, 0.0]), np.zeros(2), s, 0)
    assert beh.q[0, 1, ROTATE] == 0.5 and beh.q[1, 2, STOP] == 0.0
    p = beh.probabilities(s, 1)
    np.testing.assert_allclose(p[0], [0.05, 0.95])  # greedy ROTATE: 1 − ε + ε/2
    np.testing.assert_allclose(p[1], [0.5, 0.5])  # still tied
    beh.observe(s, np.array([ROTATE, STOP]), np.array([1.0, 0.0]), np.zeros(2), s, 1)
    assert beh.q[0, 1, ROTATE] == 0.75


def test_curiosity_q_learning_reward_is_the_weighted_blend() -> None:
    # R = (1 − w)·task + w·r_c/scale = 0.75·1 + 0.25·0.8/2 = 0.85; Q ← 0 + 0.1 (0.85 + 0.9·0).
    beh = CuriosityQLearning(weight=0.25, curiosity_scale=2.0, n_states=3, step_size=0.1)
    beh.reset(1, np.random.default_rng(0))
    s, s2 = np.array([0]), np.array([1])
    beh.observe(s, np.array([STOP]), np.array([1.0]), np.array([0.8]), s2, 0)
    assert beh.q[0, 0, STOP] == pytest.approx(0.085)
    # then a step into s, bootstrapping on max_a Q(s, a) = 0.085 with γ = 0.9
    beh.observe(s2, np.array([ROTATE]), np.array([0.0]), np.array([0.0]), s, 1)
    assert beh.q[0, 1, ROTATE] == pytest.approx(0.1 * 0.9 * 0.085)
    assert CuriosityQLearning(weight=1.0).name == "curiosity_q"
    assert CuriosityQLearning(weight=0.5).name == "blend_0.5"


def test_pure_curiosity_ignores_the_task_reward() -> None:
    beh = CuriosityQLearning(weight=1.0, n_states=2, step_size=1.0, discount=0.0)
    beh.reset(1, np.random.default_rng(0))
    s = np.array([0])
    beh.observe(s, np.array([ROTATE]), np.array([1.0]), np.array([0.0]), s, 0)
    assert beh.q[0, 0, ROTATE] == 0.0


def test_gradient_bandit_update_by_hand() -> None:
    # two arms, H = 0 ⇒ π = (½, ½). Block 1 sets R̄ = R₁ (no move); block 2 moves H by
    # α (R₂ − R̄)(1{k = chosen} − π_k).
    arms = [Alternation(1), UniformRandom()]
    bandit = GradientBandit(arms, block_steps=2, step_size=0.4, reward_scale=0.5)
    bandit.reset(1, np.random.default_rng(3))
    s = np.zeros(1, np.int64)
    chosen = int(bandit.chosen[0])
    p = bandit.probabilities(s, 0)
    np.testing.assert_array_equal(p, arms[chosen].probabilities(s, 0))
    a = np.array([STOP])
    for t, rc in enumerate([0.1, 0.3]):  # block reward (0.1 + 0.3) / (2 · 0.5) = 0.4
        bandit.observe(s, a, np.zeros(1), np.array([rc]), s, t)
    np.testing.assert_array_equal(bandit.preferences, 0.0)
    chosen = int(bandit.chosen[0])
    for t, rc in enumerate([0.5, 0.5], start=2):  # R₂ = 1.0, advantage 0.6
        bandit.observe(s, a, np.zeros(1), np.array([rc]), s, t)
    expected = np.full(2, -0.4 * 0.6 * 0.5)
    expected[chosen] = 0.4 * 0.6 * 0.5
    np.testing.assert_allclose(bandit.preferences[0], expected)
    np.testing.assert_allclose(bandit.arm_probabilities().sum(), 1.0)


def test_gradient_bandit_learns_to_prefer_the_more_rewarding_arm() -> None:
    arms = [Alternation(1), Alternation(50)]
    bandit = GradientBandit(arms, block_steps=1, step_size=0.2)
    bandit.reset(200, np.random.default_rng(1))
    s = np.zeros(200, np.int64)
    for t in range(300):
        reward = (bandit.chosen == 1).astype(float)  # arm 1 pays 1, arm 0 pays 0
        bandit.observe(s, np.zeros(200, np.int64), np.zeros(200), reward, s, t)
    assert bandit.arm_probabilities()[:, 1].mean() > 0.9


def test_sample_actions_matches_the_probabilities() -> None:
    rng = np.random.default_rng(0)
    n = 200_000
    p = np.tile([0.3, 0.7], (n, 1))
    a = sample_actions(p, rng.random(n))
    assert abs(a.mean() - 0.7) < 4 * np.sqrt(0.21 / n)
    np.testing.assert_array_equal(sample_actions(np.array([[1.0, 0.0]]), np.array([0.999])), [0])
    np.testing.assert_array_equal(sample_actions(np.array([[0.0, 1.0]]), np.array([0.0])), [1])


def test_same_generator_gives_the_same_bandit_choices() -> None:
    def choices() -> list[int]:
        bandit = GradientBandit([Alternation(1), UniformRandom()], block_steps=1)
        bandit.reset(8, np.random.default_rng(42))
        s = np.zeros(8, np.int64)
        out = []
        for t in range(20):
            bandit.observe(s, s, np.zeros(8), np.ones(8) * t, s, t)
            out += bandit.chosen.tolist()
        return out

    assert choices() == choices()


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="epsilon must be in"):
        Alternation(2, epsilon=1.5)
    with pytest.raises(ValueError, match="half_period must be a positive int; got 0"):
        Alternation(0)
    with pytest.raises(TypeError, match="half_period must be a positive int; got float"):
        Alternation(2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="weight must be in"):
        CuriosityQLearning(weight=-0.1)
    with pytest.raises(ValueError, match="curiosity_scale must be > 0"):
        CuriosityQLearning(curiosity_scale=0.0)
    with pytest.raises(TypeError, match="step_size must be a real number; got str"):
        TaskQLearning(step_size="big")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="arms must all be Behaviours"):
        GradientBandit([Alternation(1), "random"])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="at least two"):
        GradientBandit([Alternation(1)])
    with pytest.raises(ValueError, match="block_steps must be a positive int"):
        GradientBandit([Alternation(1), UniformRandom()], block_steps=0)
    with pytest.raises(ValueError, match="batch_size must be a positive int"):
        UniformRandom().reset(0, np.random.default_rng(0))
    q = TaskQLearning()
    q.reset(2, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"state must be in \[0, 16\); got 0\.\.16"):
        q.probabilities(np.array([0, 16]), 0)
    with pytest.raises(ValueError, match=r"state must be an int array of shape \(2,\)"):
        q.probabilities(np.array([0.0, 1.0]), 0)
