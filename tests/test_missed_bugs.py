"""Tests for nine bugs the suite could not see (issue 13, item 6), through the public API.

Each was planted in a clone and passed every test of the time. Each test below names the bug it
catches; each was checked by planting the bug by hand and watching the test fail.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from horde.features import FeatureFunction
from horde.horde import Horde
from horde.learners.gq import GQLambda
from horde.logs import RobotLog, empirical_stopping_times, estimate_behaviour_probabilities
from horde.questions import ConstantPolicy, Policy, Question, constant, stopping_time_question
from horde.sparse import SparseFeatures
from horde.stopping import StoppingDemons
from horde.wheel import STOP, WheelBatch, WheelState, encoder_ticks, make_params

N_STATES, N_ACTIONS, K_ACTIVE = 5, 2, 3
N_FEATURES = 16


class StateDependentPolicy(Policy):
    """π(STOP|s) grows with the state, so π(·|s_t) ≠ π(·|s_{t+1}) on almost every step."""

    n_actions = N_ACTIONS

    def __init__(self, slope: float) -> None:
        self.slope = slope

    def probabilities(self, observation: Any) -> np.ndarray:
        p_stop = 0.1 + self.slope * observation[0] / N_STATES
        return np.array([p_stop, 1.0 - p_stop])


class Overlapping(FeatureFunction):
    """Sparse binary features with k = 3 active per action, overlapping between actions and
    states (not one-hot), so that φ̄'s weights must follow the indices' action blocks."""

    n_features = N_FEATURES
    n_actions = N_ACTIONS

    def __init__(self, sparse: bool) -> None:
        self.is_sparse = sparse

    def active_indices(self, observation: Any) -> np.ndarray:
        s = int(observation[0])
        return np.array([[s, s + 1, 10 + s % 3], [s + 2, 7 + s, 13 + s % 3]], dtype=np.int64)

    def dense(self, observation: Any) -> np.ndarray:
        out = np.zeros((N_ACTIONS, N_FEATURES))
        np.add.at(out, (np.arange(N_ACTIONS)[:, None], self.active_indices(observation)), 1.0)
        return out


def _questions(policies: list[Policy]) -> list[Question]:
    return [
        Question(
            lambda o, a, n, i=i: float(n[0] == i % N_STATES),
            constant(0.5 * i),
            constant(0.9 - 0.1 * i),
            policy,
            name=f"q{i}",
        )
        for i, policy in enumerate(policies)
    ]


def _stream(n: int, seed: int = 0) -> list[tuple[tuple[int], int, float, tuple[int]]]:
    rng = np.random.default_rng(seed)
    states = rng.integers(0, N_STATES, n + 1)
    out = []
    for t in range(n):
        p_rotate = 0.3 + 0.1 * states[t]
        a = int(rng.random() < p_rotate)
        out.append(((int(states[t]),), a, p_rotate if a else 1 - p_rotate, (int(states[t + 1]),)))
    return out


POLICY_SETS = {
    "state-dependent": lambda: [StateDependentPolicy(0.6), StateDependentPolicy(0.2)],
    "one constant": lambda: [ConstantPolicy([0.7, 0.3])] * 2,
    "two constant": lambda: [ConstantPolicy([0.7, 0.3]), ConstantPolicy([0.2, 0.8])],
    "mixed": lambda: [StateDependentPolicy(0.6), ConstantPolicy([0.2, 0.8])],
}


@pytest.mark.parametrize("sparse", [True, False], ids=["sparse", "dense"])
@pytest.mark.parametrize("policies", list(POLICY_SETS))
def test_rho_and_phi_bar_use_the_right_state_and_action_blocks(sparse: bool, policies: str) -> None:
    """Catches: ρ from π(a|s_{t+1}) instead of π(a|s_t); the dense φ̄ from π(·|s_t) instead of
    π(·|s_{t+1}); the sparse φ̄'s weights tiled instead of repeated over each action's k indices.

    The horde must equal a learner driven by hand with
    ρ_t = π(a_t|s_t)/b, φ̄_{t+1} = Σ_a π(a|s_{t+1}) φ(s_{t+1}, a), computed densely.
    """
    pols = POLICY_SETS[policies]()
    questions = _questions(pols)
    features = Overlapping(sparse)
    horde = Horde(features, questions, alpha=0.05, eta=0.2, lam=0.6)
    ref = GQLambda(len(questions), N_FEATURES, alpha=0.05, eta=0.2, lam=0.6, backend="numpy")
    dense = Overlapping(False)
    for obs, a, b, nxt in _stream(150):
        out = horde.step(obs, a, b, nxt)
        rho = np.array([p.probabilities(obs)[a] / b for p in pols])
        phi_bar = np.stack([p.probabilities(nxt) @ dense.dense(nxt) for p in pols])
        r = np.array([q.cumulant(obs, a, nxt) for q in questions])
        z = np.array([q.outcome(obs, a, nxt) for q in questions])
        g = np.array([q.continuation(obs, a, nxt) for q in questions])
        delta = ref.update(dense.dense(obs)[a], rho, r, z, g, phi_bar)
        np.testing.assert_allclose(out.rho, rho, rtol=1e-15)
        np.testing.assert_allclose(out.delta, delta, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(horde.theta, ref.theta, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(horde.learner.w, ref.w, rtol=1e-10, atol=1e-12)


LEARNER_PATHS = [("numba", "dense"), ("numpy", "dense"), ("numba", "sparse"), ("numpy", "sparse")]


def _phi(kind: str) -> Any:
    if kind == "sparse":  # with λ = 0 the numba backend takes its O(k) sparse step
        return SparseFeatures(np.array([0]), np.array([10.0]), 4)
    return np.array([10.0, 0.0, 0.0, 0.0])


def _phi_bar(kind: str) -> Any:
    return SparseFeatures(np.array([1]), np.array([0.0]), 4) if kind == "sparse" else np.zeros(4)


@pytest.mark.parametrize(("backend", "kind"), LEARNER_PATHS)
def test_a_non_finite_w_alone_is_caught(backend: str, kind: str) -> None:
    """Catches: the finiteness check ignoring w (checking only θ and δ).

    With η = 1e308 the first step's w overflows while θ (which uses the old w = 0) and δ stay
    finite, so only a check of w can see it.
    """
    learner = GQLambda(1, 4, alpha=1.0, eta=1e308, lam=0.0, backend=backend)
    with pytest.raises(FloatingPointError, match="demon 0"):
        learner.update(_phi(kind), 1.0, 100.0, 0.0, 0.5, _phi_bar(kind))


@pytest.mark.parametrize(("backend", "kind"), LEARNER_PATHS)
def test_the_first_non_finite_demon_is_named(backend: str, kind: str) -> None:
    """Catches: naming the last non-finite demon instead of the first."""
    learner = GQLambda(4, 4, alpha=1.0, eta=[0.0, 1e308, 0.0, 1e308], lam=0.0, backend=backend)
    with pytest.raises(FloatingPointError, match=r"demon 1 \(the first"):
        learner.update(_phi(kind), 1.0, 100.0, 0.0, 0.5, _phi_bar(kind))


def test_the_encoder_floors_when_the_wheel_turns_backwards() -> None:
    """Catches: the encoder truncating toward 0 instead of flooring.

    ticks = ⌊residual + counts⌋ keeps the residual in [0, 1) whichever way the wheel turns;
    truncation makes it negative when the wheel turns backwards.
    """
    params = make_params("wood")
    ticks, residual = encoder_ticks(params, np.array([-0.01, 0.01]), np.array([0.2, 0.2]))
    counts = 0.01 * params.counts_per_rev / (2 * np.pi)  # 3.06 counts
    assert ticks.tolist() == [int(np.floor(0.2 - counts)), int(np.floor(0.2 + counts))]
    assert ticks.tolist() == [-3, 3]
    np.testing.assert_allclose(residual, [0.2 - counts + 3, 0.2 + counts - 3])

    batch = WheelBatch("wood", 3)
    start = np.array([0.3, 0.7, 0.05])
    batch.reset(WheelState(np.array([-30.0, -5.0, -12.0]), np.zeros(3), start.copy()))
    total = np.zeros(3, dtype=np.int64)
    for _ in range(10):
        ticks, _, _ = batch.step(np.full(3, STOP))
        residual = batch.state.encoder_residual
        assert np.all((residual >= 0.0) & (residual < 1.0)), residual
        assert np.all(ticks <= 0)
        total += ticks
    assert np.all(total < 0)


def test_the_stopping_demon_continues_on_a_negative_reading() -> None:
    """Catches: the stopping question's γ = 1{reading > 0} instead of 1{reading ≠ 0}.

    With θ ≡ 1, δ = 1 + γ θᵀφ̄ − θᵀφ = γ: 1 when the wheel still moves, backwards or forwards.
    """
    demons = StoppingDemons(3, alpha=0.1, eta=0.0, lam=0.0)
    demons.learner.theta = 1.0
    state = np.array([14, 14, 14])
    delta = demons.update(state, np.zeros(3, np.int64), np.ones(3), np.array([-7, 0, 7]), state)
    assert delta.tolist() == [1.0, 0.0, 1.0]

    question = stopping_time_question(lambda obs: obs != 0)
    assert question.continuation(5, 0, -7) == 1.0
    assert question.continuation(5, 0, 0) == 0.0


def _log(velocity: list[float], action: list[int], mode: list[int]) -> RobotLog:
    n = len(velocity)
    return RobotLog(
        time_s=np.arange(n) * 0.1,
        velocity=np.array(velocity, dtype=float),
        action=np.array(action),
        behaviour_probability=np.full(n, np.nan),
        desired_mode=np.array(mode),
        surface=None,
    )


def test_censored_stop_visits_count_only_stop_rows() -> None:
    """Catches: ``censored_n`` counting ROTATE rows (whose k is NaN too) as censored STOP runs.

    Level 7 in mode 0 is state 14. Rows 0–1 are ROTATE there; rows 2–3 STOP but the run is cut
    by ROTATE at row 4 (censored); rows 6–7 STOP to a zero reading at row 8 (not censored).
    """
    fast = 9000.0
    log = _log(
        velocity=[fast, fast, fast, fast, fast, fast, fast, fast, 0.0, 0.0],
        action=[1, 1, 0, 0, 1, 1, 0, 0, 0, 1],
        mode=[0] * 10,
    )
    s14 = empirical_stopping_times(log)[14]
    assert s14.censored_n == 2
    assert s14.every_visit_n == 2
    assert s14.every_visit_mean == pytest.approx(1.5)  # k = 2 from row 6, 1 from row 7


def test_the_previous_action_context_separates_states() -> None:
    """Catches: a wrong context index for b̂(a|s, a_prev) (e.g. 2s + a_prev, which makes
    state s with no previous action collide with state s + 1 after STOP).

    Hand counts with prior 1: b̂ = (n(c, a) + 1) / (n(c) + 2) for the context c = (s, a_prev).
    """
    states = np.array([0, 0, 1, 1, 0, 1, 1, 0])
    actions = np.array([1, 0, 0, 1, 1, 0, 0, 1])
    b_hat = estimate_behaviour_probabilities(
        states, actions, n_states=2, given_previous_action=True
    )
    contexts = [(int(s), None if t == 0 else int(actions[t - 1])) for t, s in enumerate(states)]
    expected = []
    for c, a in zip(contexts, actions, strict=True):
        n_c = sum(1 for other in contexts if other == c)
        n_ca = sum(1 for other, b in zip(contexts, actions, strict=True) if other == c and b == a)
        expected.append((n_ca + 1) / (n_c + 2))
    np.testing.assert_allclose(b_hat, expected, rtol=1e-15)
    # and without the previous action, the plain per-state counts
    plain = estimate_behaviour_probabilities(states, actions, n_states=2)
    expected_plain = [
        ((actions[states == s] == a).sum() + 1) / ((states == s).sum() + 2)
        for s, a in zip(states, actions, strict=True)
    ]
    np.testing.assert_allclose(plain, expected_plain, rtol=1e-15)
