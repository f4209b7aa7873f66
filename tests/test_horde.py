"""The horde step: ρ, φ̄ per target policy, one vectorised learner, and the curiosity reward."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from horde.features import FeatureFunction, OneHotStateAction
from horde.horde import Horde
from horde.learners.gq import GQLambda
from horde.questions import (
    ConstantPolicy,
    DeterministicPolicy,
    Policy,
    Question,
    constant,
    discounted_return_question,
    stopping_time_question,
)
from horde.robot.encoding import seed_features

N_STATES, N_ACTIONS = 4, 2


class DenseOneHot(FeatureFunction):
    """The same features as OneHotStateAction((4,), 2), given densely."""

    n_features = N_STATES * N_ACTIONS
    n_actions = N_ACTIONS
    is_sparse = False

    def dense(self, observation: Any) -> np.ndarray:
        out = np.zeros((N_ACTIONS, self.n_features))
        for a in range(N_ACTIONS):
            out[a, a * N_STATES + int(observation[0])] = 1.0
        return out


def _questions() -> list[Question]:
    stop = DeterministicPolicy(0, N_ACTIONS, name="STOP")
    uniform = ConstantPolicy([0.5, 0.5])
    return [
        stopping_time_question(lambda obs: obs[0] != 0),
        discounted_return_question(lambda obs: float(obs[0]), 0.9, uniform, name="level"),
        Question(constant(0.5), constant(2.0), constant(0.8), stop, name="mixed"),
    ]


def _stream(seed: int, n: int) -> list[tuple[tuple[int], int, float, tuple[int]]]:
    rng = np.random.default_rng(seed)
    states = rng.integers(0, N_STATES, n + 1)
    out = []
    for t in range(n):
        p_rotate = 0.3 if states[t] % 2 else 0.8
        a = int(rng.random() < p_rotate)
        b = p_rotate if a == 1 else 1 - p_rotate
        out.append(((int(states[t]),), a, b, (int(states[t + 1]),)))
    return out


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_horde_step_equals_the_learner_driven_by_hand(backend: str) -> None:
    questions = _questions()
    horde = Horde(
        OneHotStateAction((N_STATES,), N_ACTIONS),
        questions,
        alpha=0.1,
        eta=0.5,
        lam=0.7,
        backend=backend,
    )
    ref = GQLambda(3, N_STATES * N_ACTIONS, alpha=0.1, eta=0.5, lam=0.7, backend="numpy")
    dense = DenseOneHot()
    for obs, a, b, nxt in _stream(0, 200):
        theta_before = ref.theta.copy()
        out = horde.step(obs, a, b, nxt)
        pis = [q.policy.probabilities(obs) for q in questions]
        pis_next = [q.policy.probabilities(nxt) for q in questions]
        rho = np.array([p[a] / b for p in pis])
        r = np.array([q.cumulant(obs, a, nxt) for q in questions])
        z = np.array([q.outcome(obs, a, nxt) for q in questions])
        g = np.array([q.continuation(obs, a, nxt) for q in questions])
        phi_bar = np.stack([p @ dense.dense(nxt) for p in pis_next])
        delta = ref.update(dense.dense(obs)[a], rho, r, z, g, phi_bar)
        np.testing.assert_allclose(out.delta, delta, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out.rho, rho)
        change = np.linalg.norm(ref.theta - theta_before, axis=1).sum()
        assert out.curiosity == pytest.approx(change, rel=1e-9, abs=1e-15)
    np.testing.assert_allclose(horde.theta, ref.theta, rtol=1e-10, atol=1e-12)


def test_sparse_and_dense_features_give_the_same_horde() -> None:
    sparse = Horde(OneHotStateAction((N_STATES,), N_ACTIONS), _questions(), 0.1, 0.5, 0.7)
    dense = Horde(DenseOneHot(), _questions(), 0.1, 0.5, 0.7)
    for obs, a, b, nxt in _stream(1, 100):
        s, d = sparse.step(obs, a, b, nxt), dense.step(obs, a, b, nxt)
        np.testing.assert_allclose(s.delta, d.delta, rtol=1e-12, atol=1e-12)
        assert s.curiosity == pytest.approx(d.curiosity, rel=1e-9, abs=1e-15)
    np.testing.assert_allclose(sparse.predict((2,), 0), dense.predict((2,), 0), rtol=1e-10)


@pytest.mark.parametrize("norm", [1, 2, np.inf])
def test_curiosity_reward_uses_the_chosen_norm(norm: float) -> None:
    horde = Horde(DenseOneHot(), _questions(), alpha=0.2, eta=0.1, lam=0.5, norm=norm)
    for obs, a, b, nxt in _stream(2, 20):
        before = horde.theta.copy()
        out = horde.step(obs, a, b, nxt)
        expected = np.linalg.norm(horde.theta - before, ord=norm, axis=1).sum()
        assert out.curiosity == pytest.approx(expected, rel=1e-9, abs=1e-15)


def test_stopping_time_demon_learns_the_number_of_steps_to_stop() -> None:
    """A wheel that drops one level per STOP step from level 3 stops in 3 steps."""
    features = OneHotStateAction((N_STATES,), N_ACTIONS)
    horde = Horde(features, [stopping_time_question(lambda obs: obs[0] != 0)], 0.5, 0.0, 0.0)
    for _ in range(200):
        for level in (3, 2, 1):
            horde.step((level,), 0, 1.0, (level - 1,))
    for level, steps in ((3, 3.0), (2, 2.0), (1, 1.0)):
        assert horde.predict((level,), 0)[0] == pytest.approx(steps, rel=1e-6)


def test_seed_features_index_the_16_bit_state_crossed_with_the_action() -> None:
    phi = seed_features()
    assert (phi.n_states, phi.n_features) == (16, 32)
    assert phi.active_indices((7, 1)).tolist() == [[15], [31]]
    assert phi.active_indices((0, 0)).tolist() == [[0], [16]]
    assert phi.active_indices((3, 0)).tolist() == [[6], [22]]
    with pytest.raises(ValueError, match="state component 0 must be in \\[0, 8\\)"):
        phi.active_indices((8, 0))


class BadPolicy(Policy):
    n_actions = N_ACTIONS

    def probabilities(self, observation: Any) -> np.ndarray:
        return np.array([0.5, 0.6])


def test_bad_horde_input_is_named() -> None:
    features = OneHotStateAction((N_STATES,), N_ACTIONS)
    horde = Horde(features, _questions(), 0.1, 0.0, 0.0)
    with pytest.raises(ValueError, match="behaviour_probability must be in \\(0, 1\\]"):
        horde.step((1,), 0, 0.0, (2,))
    with pytest.raises(ValueError, match="behaviour_probability"):
        horde.step((1,), 0, float("nan"), (2,))
    with pytest.raises(ValueError, match="action must be an int in \\[0, 2\\)"):
        horde.step((1,), 3, 0.5, (2,))
    bad_gamma = Question(
        constant(1.0), constant(0.0), constant(1.5), DeterministicPolicy(0, 2), name="bad"
    )
    with pytest.raises(ValueError, match=r"question 0 \('bad'\) gave gamma 1.5"):
        Horde(features, [bad_gamma], 0.1).step((1,), 0, 0.5, (2,))
    bad_policy = Question(constant(1.0), constant(0.0), constant(0.5), BadPolicy())
    with pytest.raises(ValueError, match="must sum to 1"):
        Horde(features, [bad_policy], 0.1).step((1,), 0, 0.5, (2,))
    with pytest.raises(ValueError, match="must sum to 1"):
        ConstantPolicy([0.2, 0.2])
    with pytest.raises(ValueError, match="non-negative"):
        ConstantPolicy([1.5, -0.5])
    with pytest.raises(ValueError, match="norm must be"):
        Horde(features, _questions(), 0.1, norm=3)
    with pytest.raises(ValueError, match="at least one Question"):
        Horde(features, [], 0.1)
    with pytest.raises(TypeError, match=r"questions\[0\] must be a horde\.Question"):
        Horde(features, ["q"], 0.1)  # type: ignore[list-item]
    with pytest.raises(ValueError, match="policy over 3 actions"):
        Horde(
            features,
            [Question(constant(1), constant(0), constant(0), ConstantPolicy([1, 0, 0]))],
            0.1,
        )
    with pytest.raises(TypeError, match="features must be"):
        Horde("phi", _questions(), 0.1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="alpha"):
        Horde(features, _questions(), alpha=0.0)
    with pytest.raises(ValueError, match="gamma must be in \\[0, 1\\]"):
        discounted_return_question(float, 1.2, ConstantPolicy([1.0, 0.0]))
    with pytest.raises(ValueError, match="sizes must be"):
        OneHotStateAction((0, 2), 2)
    with pytest.raises(TypeError, match="cumulant must be a callable"):
        Question(1.0, constant(0), constant(0), ConstantPolicy([1.0, 0.0]))  # type: ignore[arg-type]


def test_equal_target_policies_share_one_phi_bar() -> None:
    features = OneHotStateAction((N_STATES,), N_ACTIONS)
    stop_demons = [stopping_time_question(lambda obs: obs[0] != 0) for _ in range(5)]
    other = discounted_return_question(float, 0.5, ConstantPolicy([0.5, 0.5]))
    horde = Horde(features, [*stop_demons, other], 0.1)
    assert len(horde._policies) == 2  # five separate STOP policy objects, one group
    assert horde._group_of_demon.tolist() == [0, 0, 0, 0, 0, 1]


def test_a_behaviour_probability_outside_0_1_says_which_side() -> None:
    horde = Horde(OneHotStateAction((N_STATES,), N_ACTIONS), _questions(), 0.1)
    with pytest.raises(ValueError, match=r"got 1\.5 \(a probability cannot exceed 1\)"):
        horde.step((1,), 0, 1.5, (2,))
    with pytest.raises(ValueError, match=r"got -0\.2 \(a behaviour that gives the action taken"):
        horde.step((1,), 0, -0.2, (2,))
    with pytest.raises(ValueError, match=r"got nan \(not a number\)"):
        horde.step((1,), 0, float("nan"), (2,))
    with pytest.raises(TypeError, match="behaviour_probability must be a real number"):
        horde.step((1,), 0, "0.5", (2,))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="action must be an int"):
        horde.step((1,), 0.0, 0.5, (2,))  # type: ignore[arg-type]
    assert horde.learner.steps == 0  # nothing learnt from a refused step
    horde.step((1,), np.int64(1), np.float32(0.5), (2,))  # numpy scalars are fine
    assert horde.learner.steps == 1


def test_a_non_integer_state_component_is_an_error_not_truncated() -> None:
    phi = seed_features()
    with pytest.raises(ValueError, match=r"must (be an integer|hold whole numbers).*got 1\.99"):
        phi.state_index((1.99, 1))
    assert phi.state_index((2.0, 1)) == phi.state_index((np.int64(2), True)) == 5
    with pytest.raises(TypeError, match=r"mode must hold integers; got dtype <U1"):
        phi.state_index((1, "a"))
    with pytest.raises(TypeError, match=r"must be a \(velocity_level, desired_mode\) pair"):
        phi.state_index((1, 0, 0))


@pytest.mark.parametrize(
    ("value", "exc", "match"),
    [
        (np.array([0.5, np.nan]), ValueError, "must be finite"),
        (np.array([1.5, -0.5]), ValueError, "non-negative"),
        (np.array([0.5, 0.6]), ValueError, "must sum to 1"),
        (np.array([1.0]), ValueError, r"shape \(2,\)"),
        ([0.5, 0.5], None, ""),
        (np.array([1, 0]), None, ""),
    ],
)
def test_a_state_dependent_policy_is_checked_every_step(value: Any, exc: Any, match: str) -> None:
    class Given(Policy):
        n_actions = N_ACTIONS

        def probabilities(self, observation: Any) -> Any:
            return value if observation[0] == 3 else np.array([0.5, 0.5])

    q = Question(constant(1.0), constant(0.0), constant(0.5), Given(), name="given")
    horde = Horde(OneHotStateAction((N_STATES,), N_ACTIONS), [q], 0.1)
    horde.step((1,), 0, 0.5, (2,))
    if exc is None:
        horde.step((1,), 0, 0.5, (3,))
        return
    with pytest.raises(exc, match=f"next target policy 0.*{match}"):
        horde.step((1,), 0, 0.5, (3,))


@pytest.mark.parametrize(
    ("signal", "value", "exc", "match"),
    [
        ("cumulant", float("nan"), ValueError, r"question 0 \('bad'\) gave cumulant nan"),
        ("cumulant", float("inf"), ValueError, "gave cumulant inf; it must be finite"),
        ("outcome", "x", TypeError, "gave outcome of type str; it must be a real number"),
        ("continuation", -0.1, ValueError, r"gave gamma -0.1; it must be in \[0, 1\]"),
        ("continuation", np.float32(0.5), None, ""),
        ("cumulant", True, None, ""),
        ("cumulant", np.array(2.0), None, ""),
    ],
)
def test_question_values_are_checked_every_step(
    signal: str, value: Any, exc: Any, match: str
) -> None:
    funcs: dict[str, Any] = {s: constant(0.5) for s in ("cumulant", "outcome", "continuation")}
    funcs[signal] = lambda o, a, n: value if n[0] == 3 else 0.5
    q = Question(policy=ConstantPolicy([0.5, 0.5]), name="bad", **funcs)
    horde = Horde(OneHotStateAction((N_STATES,), N_ACTIONS), [q], 0.1)
    horde.step((1,), 0, 0.5, (2,))
    if exc is None:
        out = horde.step((1,), 0, 0.5, (3,))
        assert getattr(out, "gamma" if signal == "continuation" else signal)[0] == float(value)
        return
    with pytest.raises(exc, match=match):
        horde.step((1,), 0, 0.5, (3,))
    assert horde.learner.steps == 1


class BadFeatures(FeatureFunction):
    n_features = 8
    n_actions = N_ACTIONS

    def __init__(self, sparse: bool, output: Any) -> None:
        self.is_sparse = sparse
        self.output = output

    def active_indices(self, observation: Any) -> Any:
        return self.output

    def dense(self, observation: Any) -> Any:
        return self.output


@pytest.mark.parametrize(
    ("sparse", "output", "match"),
    [
        (True, np.array([[0], [8]]), r"must be in \[0, 8\); got 0\.\.8"),
        (True, np.array([[0], [-1]]), r"must be in \[0, 8\)"),
        (True, np.array([0, 1]), r"int array of shape \(2, k\); got int64 array of shape \(2,\)"),
        (True, np.array([[0.0], [1.0]]), "int array"),
        (True, [[0], [1]], "got list"),
        (False, np.zeros((2, 7)), r"shape \(2, 8\); got float64 array of shape \(2, 7\)"),
        (False, np.zeros((2, 8), complex), "real numbers"),
        (False, np.full((2, 8), np.nan), "phi must be finite"),
    ],
)
def test_a_feature_function_giving_bad_features_is_named(
    sparse: bool, output: Any, match: str
) -> None:
    q = Question(constant(1.0), constant(0.0), constant(0.5), ConstantPolicy([0.5, 0.5]))
    horde = Horde(BadFeatures(sparse, output), [q], 0.1)
    with pytest.raises(ValueError, match=match):
        horde.step((1,), 0, 0.5, (2,))


@pytest.mark.parametrize("sparse", [True, False])
def test_predict_reads_the_weights_of_the_action_asked_for(sparse: bool) -> None:
    features = OneHotStateAction((N_STATES,), N_ACTIONS) if sparse else DenseOneHot()
    horde = Horde(features, _questions(), 0.1)
    horde.learner.theta = np.arange(3 * N_STATES * N_ACTIONS, dtype=float).reshape(3, -1)
    for action in range(N_ACTIONS):
        expected = horde.theta[:, action * N_STATES + 2]
        np.testing.assert_array_equal(horde.predict((2,), action), expected)


class VariableK(FeatureFunction):
    """Sparse binary features whose number of active indices k changes with the state."""

    n_features = 10
    n_actions = N_ACTIONS
    is_sparse = True

    def active_indices(self, observation: Any) -> np.ndarray:
        s = int(observation[0])
        k = 1 + s % 3
        return np.array([[(s + j) % 5 for j in range(k)], [5 + (s + 2 * j) % 5 for j in range(k)]])

    def dense(self, observation: Any) -> np.ndarray:
        out = np.zeros((N_ACTIONS, self.n_features))
        np.put_along_axis(out, self.active_indices(observation), 1.0, axis=1)
        return out


@pytest.mark.parametrize("policies", [1, 2])
def test_a_feature_function_whose_k_changes_gives_the_dense_result(policies: int) -> None:
    pis = [ConstantPolicy([0.8, 0.2]), ConstantPolicy([0.3, 0.7])][:policies]
    questions = [
        discounted_return_question(lambda o: o[0], 0.5, p, name=f"q{i}") for i, p in enumerate(pis)
    ]
    sparse = Horde(VariableK(), questions, 0.1, 0.2, 0.5)

    class Dense(VariableK):
        is_sparse = False

    dense = Horde(Dense(), questions, 0.1, 0.2, 0.5)
    for obs, a, b, nxt in _stream(3, 60):
        s, d = sparse.step(obs, a, b, nxt), dense.step(obs, a, b, nxt)
        np.testing.assert_allclose(s.delta, d.delta, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sparse.theta, dense.theta, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("eta", [0.0, 0.3])
def test_shared_traces_group_by_policy_continuation_and_lambda_and_equal_the_plain_step(
    eta: float,
) -> None:
    """``share_traces=True`` hands GQLambda one trace group per (π, γ, λ) (lazy when η = 0):
    the same answers as the default path to rounding, and the default stays the plain step."""
    from tests.test_checkpoint import _transitions

    lean, stop = ConstantPolicy([0.3, 0.7]), DeterministicPolicy(1, N_ACTIONS)
    questions = [
        discounted_return_question(lambda obs: float(obs[0]), 0.9, lean, "a"),
        discounted_return_question(lambda obs: float(obs[0] == 3), 0.9, lean, "b"),
        discounted_return_question(lambda obs: float(obs[0] == 1), 0.5, lean, "c"),
        Question(constant(0.5), constant(2.0), constant(0.9), stop, "d"),
        Question(constant(1.0), constant(0.0), constant(0.9), DeterministicPolicy(1, 2), "e"),
    ]
    lam = [0.8, 0.8, 0.8, 0.8, 0.4]

    def make(share: bool) -> Horde:
        features = OneHotStateAction((N_STATES,), N_ACTIONS)
        return Horde(features, questions, alpha=0.1, eta=eta, lam=lam, share_traces=share)

    plain, shared = make(False), make(True)
    assert plain.learner.trace_groups is None and not plain.learner.lazy
    assert shared.learner.trace_groups.tolist() == [0, 0, 1, 2, 3]  # type: ignore[union-attr]
    assert shared.learner.lazy is (eta == 0.0)
    for step in _transitions(1, 400):
        a, b = plain.step(*step), shared.step(*step)
        np.testing.assert_allclose(b.delta, a.delta, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(shared.theta, plain.theta, rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="share_traces needs the GQLambda learner"):
        Horde(
            OneHotStateAction((N_STATES,), N_ACTIONS),
            questions,
            0.1,
            share_traces=True,
            learner=lambda *a, **k: GQLambda(*a, **k),
        )
