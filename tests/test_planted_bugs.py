"""Tests for the bug classes an outside run planted and the suite missed (issue 18).

An independent run planted 60 one-line bugs at 3705c4c; these five classes went unseen. Each
test's docstring names the one-line change it catches; each was checked by planting that
change by hand and watching the test fail. (The sixth class, the replay's final prediction read
one row early, is tested with the replay.)
"""

from __future__ import annotations

import importlib
import itertools
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from horde import (
    AutostepGQLambda,
    ConstantPolicy,
    FeatureFunction,
    GQLambda,
    Horde,
    OneHotStateAction,
    SparseFeatures,
    TrueOnlineGQLambda,
    discounted_return_question,
)
from horde.checkpoint import load_state, restore, save, save_state

BACKENDS = ("numba", "numpy")
KINDS = ("dense", "sparse")


def _features(kind: str, indices: list[int], values: list[float], n: int) -> Any:
    """One feature vector, dense or as SparseFeatures."""
    if kind == "sparse":
        return SparseFeatures(np.array(indices), np.array(values), n)
    x = np.zeros(n)
    np.add.at(x, indices, values)
    return x


# --- 1. a discounted-return question's cumulant is the signal of s_{t+1} -----------------------
class _Dense(FeatureFunction):
    """φ(s, a) one-hot at 2s + a, as a dense matrix (the horde's dense path)."""

    n_actions = 2

    def __init__(self, n_states: int) -> None:
        self.n_features = 2 * n_states

    def dense(self, observation: Any) -> np.ndarray:
        out = np.zeros((2, self.n_features))
        s = int(observation[0])
        out[0, 2 * s], out[1, 2 * s + 1] = 1.0, 1.0
        return out


def _signal(observation: Any) -> float:
    return 10.0 * observation[0] + 1.0


@pytest.mark.parametrize("kind", KINDS)
def test_a_discounted_return_cumulant_is_the_signal_of_the_next_observation(kind: str) -> None:
    """Catches: horde/questions.py, ``discounted_return_question``'s cumulant,
    ``return float(signal(next_observation))`` → ``return float(signal(observation))``
    (the cumulant read from s_t instead of s_{t+1}).

    Through ``Horde.step``: r_{t+1} = signal(s_{t+1}) in the step's record and in θ, which is
    checked over a stream against expected Sarsa TD(0) computed here (ρ = 1: π = b = ½;
    η = λ = 0, so GQ(λ) is TD(0) with φ̄ = ½ Σ_a φ(s_{t+1}, a)).
    """
    n_states, gamma, alpha = 5, 0.5, 0.1
    features: FeatureFunction = (
        OneHotStateAction((n_states,), 2) if kind == "sparse" else _Dense(n_states)
    )
    policy = ConstantPolicy([0.5, 0.5])
    horde = Horde(features, [discounted_return_question(_signal, gamma, policy)], alpha=alpha)
    step = horde.step((0,), 1, 0.5, (3,))
    assert step.cumulant.tolist() == [31.0]  # signal(s_{t+1}); signal(s_t) would be 1
    assert step.delta.tolist() == [31.0]  # θ_0 = 0
    rng = np.random.default_rng(3)
    states = rng.integers(0, n_states, 40)
    actions = rng.integers(0, 2, 39)
    theta = np.zeros(features.n_features)
    theta[features.dense((0,))[1].astype(bool)] = alpha * 31.0
    for s, a, s_next in zip(states[:-1], actions, states[1:], strict=True):
        phi = features.dense((s,))[a]
        phi_bar = 0.5 * features.dense((s_next,)).sum(axis=0)
        delta = _signal((s_next,)) + gamma * theta @ phi_bar - theta @ phi
        theta = theta + alpha * delta * phi
        horde.step((int(s),), int(a), 0.5, (int(s_next),))
    np.testing.assert_allclose(horde.theta[0], theta, rtol=1e-12, atol=1e-12)


# --- 2. the curiosity norms on the sparse λ = 0 kernel ----------------------------------------
N_BIG = 512  # the λ = 0 sparse kernel is taken when 8 · (k_φ + k_φ̄) < n (horde/learners/gq.py)


def _spy_on_sparse_lam0(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Count the calls of GQ(λ)'s O(k) λ = 0 kernel, to prove the test reaches it."""
    module = importlib.import_module(GQLambda.__module__)
    kernel = module.gq_step_sparse_lam0
    calls: list[int] = []

    def spy(*args: Any) -> Any:
        calls.append(1)
        return kernel(*args)

    monkeypatch.setattr(module, "gq_step_sparse_lam0", spy)
    return calls


def test_the_sparse_lam0_norms_are_those_of_the_weight_change(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Catches: horde/learners/_gq_sparse.py, ``gq_step_sparse_lam0``,
    ``norms_out[1, d] = np.sqrt(n2)`` → ``norms_out[1, d] = n2`` (the square root of ‖Δθ‖_2
    dropped), and ``adth = abs(dth)`` → ``adth = dth`` (‖Δθ‖_1 and ‖Δθ‖_∞ of signed entries).

    n = 512 with k_φ = 2 and k_φ̄ = 3 selects that kernel (the spy checks it was called); φ and
    φ̄ share an index and φ̄ repeats one, so Δθ must be gathered before it is measured. The norms
    are compared with numpy's of θ_{t+1} − θ_t, demon by demon, over a few steps.
    """
    calls = _spy_on_sparse_lam0(monkeypatch)
    rng = np.random.default_rng(7)
    learner = GQLambda(3, N_BIG, alpha=[0.3, 0.1, 0.05], eta=[0.0, 0.5, 1.0], lam=0.0)
    negative = 0  # the steps with a Δθ_i < 0
    for r in (3.0, -4.0, 2.0, -5.0, 1.0, -2.0):  # both signs, so that |Δθ_i| ≠ Δθ_i
        j = rng.choice(N_BIG, 3, replace=False)
        phi = SparseFeatures(j[:2], rng.uniform(0.5, 2.0, 2), N_BIG)
        phi_bar = SparseFeatures(np.array([j[0], j[2], j[2]]), rng.uniform(0.1, 1.0, 3), N_BIG)
        before = learner.theta.copy()
        learner.update(phi, 1.0, r, 0.0, 0.9, phi_bar)
        change = learner.theta - before
        negative += int((change < 0).any())
        for ord_ in (1, 2, np.inf):
            expected = np.linalg.norm(change, ord=ord_, axis=1)
            np.testing.assert_allclose(learner.last_theta_change_norm(ord_), expected, rtol=1e-12)
    assert len(calls) == 6 and negative >= 3


def test_the_curiosity_reward_on_the_sparse_lam0_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    """Catches: the same change as above, seen through the seed's curiosity reward
    r_c = Σ_d ‖θ_{d,t+1} − θ_{d,t}‖_2 of ``Horde.step`` with one-hot features of 256 states
    (n = 512, k_φ = 1, k_φ̄ = 2: the λ = 0 sparse kernel, as the spy checks)."""
    calls = _spy_on_sparse_lam0(monkeypatch)
    policies = [ConstantPolicy([0.5, 0.5]), ConstantPolicy([0.9, 0.1])]
    questions = [discounted_return_question(_signal, 0.8, p) for p in policies]
    horde = Horde(OneHotStateAction((N_BIG // 2,), 2), questions, alpha=[0.2, 0.05], lam=0.0)
    rng = np.random.default_rng(11)
    states = rng.integers(0, N_BIG // 2, 9)
    for s, s_next in itertools.pairwise(states):
        before = horde.theta.copy()
        curiosity = horde.step((int(s),), 0, 0.5, (int(s_next),)).curiosity
        expected = np.linalg.norm(horde.theta - before, axis=1).sum()
        assert curiosity == pytest.approx(expected, rel=1e-12)
        assert curiosity > 1.5  # far from 1, where ‖·‖ and ‖·‖² agree
    assert len(calls) == 8


# --- 3. true online and Autostep: a non-finite w alone, and the demon named ---------------------
LEARNERS = {"true online": TrueOnlineGQLambda, "Autostep": AutostepGQLambda}
PATHS = [(c, b, k) for c in LEARNERS for b in BACKENDS for k in KINDS]


@pytest.mark.parametrize(("learner_class", "backend", "kind"), PATHS)
def test_a_non_finite_w_alone_is_caught(learner_class: str, backend: str, kind: str) -> None:
    """Catches, in the finiteness check of each path:

    * horde/learners/_true_online_kernels.py, ``true_online_step``:
      ``flag += (tn - tn) + (wn - wn)`` → ``flag += tn - tn``;
    * horde/learners/_autostep_kernels.py, ``autostep_step``:
      ``flag += (tn - tn) + (wn - wn) + (aj - aj)`` → ``flag += (tn - tn) + (aj - aj)``;
    * horde/learners/base.py, ``LinearLearnerBase.update`` (both learners' numpy backend):
      ``finite = np.isfinite(self._theta).all(axis=1) & np.isfinite(self._state[_W]).all(axis=1)``
      → ``finite = np.isfinite(self._theta).all(axis=1)``.

    With α = 1, η = 1e300, φ_t = e_0, φ̄ = 0 and r = 1e10, the first step's e^w = αη φ_t is
    finite and w = δ e^w overflows, while θ (which reads the old w = 0), δ and Autostep's α and
    h stay finite: only a check of w can see it (the asserts after the error check that).
    """
    learner = LEARNERS[learner_class](1, 4, alpha=1.0, eta=1e300, lam=0.0, backend=backend)
    with pytest.raises(FloatingPointError, match=r"at step 1 .* for demon 0\b"):
        learner.update(_features(kind, [0], [1.0], 4), 1.0, 1e10, 0.0, 0.5, np.zeros(4))
    assert np.isfinite(learner.theta).all() and not np.isfinite(learner.w).all()


@pytest.mark.parametrize(("learner_class", "backend", "kind"), PATHS)
def test_the_first_non_finite_demon_is_named(learner_class: str, backend: str, kind: str) -> None:
    """Catches, besides the changes of the test above (which would name demon 2):

    * horde/learners/_true_online_kernels.py, ``_finish_demon`` (both kernels):
      ``if bad < 0 and not np.isfinite(flag + delta * 0.0):`` →
      ``if not np.isfinite(flag + delta * 0.0):`` (the last non-finite demon named);
    * horde/learners/base.py, ``_numpy_outcome``:
      ``int(np.flatnonzero(~finite)[0])`` → ``int(np.flatnonzero(~finite)[-1])``.

    Demons 1 and 3 get a non-finite w only (η = 1e300, as above); demon 2 a non-finite δ
    (θ_2ᵀφ̄ = 1e308 and r = 1e308); demon 0 stays finite. The error must name demon 1.
    """
    learner = LEARNERS[learner_class](
        4, 4, alpha=1.0, eta=[0.0, 1e300, 0.0, 1e300], lam=0.0, backend=backend
    )
    theta = np.zeros((4, 4))
    theta[2, 1] = 1e308
    learner.theta = theta
    r = np.array([1e10, 1e10, 1e308, 1e10])
    phi, phi_bar = _features(kind, [0], [1.0], 4), _features(kind, [1], [1.0], 4)
    with pytest.raises(FloatingPointError, match=r"for demon 1;"):
        learner.update(phi, 1.0, r, 0.0, 1.0, phi_bar)


# --- 4. Autostep's h decays by [1 − α ē φ]⁺ ---------------------------------------------------
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kind", KINDS)
def test_autostep_h_decay_is_clipped_at_zero(backend: str, kind: str) -> None:
    """Catches: the h-decay factor left unclipped,

    * horde/learners/_autostep_kernels.py, ``autostep_step``:
      ``hd[j] = hd[j] * max(1.0 - aj * eb * xj, 0.0) + aj * delta * eb`` →
      ``hd[j] = hd[j] * (1.0 - aj * eb * xj) + aj * delta * eb``;
    * horde/learners/autostep.py, ``_step_numpy``:
      ``h * np.maximum(1.0 - alpha_t * e_bar_t * x2, 0.0)`` →
      ``h * (1.0 - alpha_t * e_bar_t * x2)``.

    Autostep (Mahmood et al. 2012) keeps h_i ← h_i [1 − α_i x_i²]⁺ + α_i δ x_i; here
    h_i ← h_i [1 − α_i ē_i φ_i]⁺ + α_i δ ē_i. Hand-computed, with μ = 0 (α fixed at α_0 = ½),
    λ = 0 (ē_t = φ_t), γ = 1 and φ̄ = φ = (2, 1) (so u = 0 and M = 1), r_1 = 1, r_2 = 0:

    * step 1: δ = 1, h = 0 · […] + ½ · 1 · (2, 1) = (1, ½), θ = δ α∘φ = (1, ½);
    * step 2: δ = 0 + θᵀφ̄ − θᵀφ = 0, α ē φ = (2, ½), so h = (1 · [1 − 2]⁺, ½ · [1 − ½]⁺)
      = (0, ¼); unclipped it would be (−1, ¼).
    """
    learner = AutostepGQLambda(1, 2, alpha=0.5, eta=0.0, lam=0.0, mu=0.0, backend=backend)
    phi = _features(kind, [0, 1], [2.0, 1.0], 2)
    learner.update(phi, 1.0, 1.0, 0.0, 1.0, phi)
    assert learner.h.tolist() == [[1.0, 0.5]]
    assert learner.step_size.tolist() == [[0.5, 0.5]]
    learner.update(phi, 1.0, 0.0, 0.0, 1.0, phi)
    assert learner.step_size.tolist() == [[0.5, 0.5]]
    assert learner.h.tolist() == [[0.0, 0.25]]


# --- 5. checkpoints: a setting of 1, 1.0 or True is not another's ------------------------------
ONE_VALUES = {"int": 1, "float": 1.0, "bool": True}
OTHER_ONES = [(a, b) for a in ONE_VALUES for b in ONE_VALUES if a != b]


@pytest.mark.parametrize(("saved", "here"), OTHER_ONES)
def test_a_run_checkpoint_refuses_settings_of_another_type(
    tmp_path: Path, saved: str, here: str
) -> None:
    """Catches: horde/checkpoint.py, ``first_difference``,
    ``if saved == here and type(saved) is type(here):`` → ``if saved == here:`` (1, 1.0 and
    True taken for the same setting).

    A whole-run checkpoint saved with lam = 1 (or 1.0, or True), at the top level and inside a
    list, must be refused by ``load_state`` where the run's setting is another of the three,
    naming the setting; the same value and type is accepted.
    """
    parts = {"demons": {"theta": np.arange(3.0)}}

    def settings(one: Any) -> dict[str, Any]:
        return {"seed": 0, "lam": one, "lams": [0.5, one]}

    path = save_state(tmp_path / "run.npz", "stream", settings(ONE_VALUES[saved]), parts)
    loaded = load_state(path, "stream", settings(ONE_VALUES[saved]))
    assert loaded is not None and loaded["demons"]["theta"].tolist() == [0.0, 1.0, 2.0]
    with pytest.raises(ValueError, match=r"other settings \(lam: "):
        load_state(path, "stream", settings(ONE_VALUES[here]))
    with pytest.raises(ValueError, match=r"other settings \(lams\[1\]: "):
        load_state(path, "stream", {**settings(ONE_VALUES[saved]), "lams": [0.5, ONE_VALUES[here]]})


def _learner(name: str, lam: Any) -> Any:
    if name == "Horde":
        question = discounted_return_question(_signal, 0.5, ConstantPolicy([0.5, 0.5]))
        return Horde(OneHotStateAction((3,), 2), [question], alpha=0.1, lam=lam)
    cls = {"GQLambda": GQLambda, "TrueOnlineGQLambda": TrueOnlineGQLambda}.get(name)
    return (cls or AutostepGQLambda)(2, 6, alpha=0.1, eta=0.0, lam=lam)


LEARNER_NAMES = ("GQLambda", "TrueOnlineGQLambda", "AutostepGQLambda", "Horde")


@pytest.mark.parametrize("name", LEARNER_NAMES)
def test_a_learner_refuses_a_bool_lam(name: str) -> None:
    """λ = True is refused when a learner (or horde) is made, so that no learner checkpoint can
    hold it; λ = 1 and λ = 1.0 make the same learner (both are stored as float64 1.0)."""
    with pytest.raises(TypeError, match="lam"):
        _learner(name, True)
    a, b = _learner(name, 1), _learner(name, 1.0)
    la, lb = (a.learner, b.learner) if name == "Horde" else (a, b)
    assert la.lam.dtype == lb.lam.dtype == np.float64 and la.lam.tolist() == lb.lam.tolist()


@pytest.mark.parametrize("name", LEARNER_NAMES)
@pytest.mark.parametrize("here", ["float", "bool"])
def test_a_learner_checkpoint_refuses_settings_of_another_type(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str, here: str
) -> None:
    """A learner (or horde) checkpoint whose settings hold λ as the int 1 must not be restored
    into a learner whose settings say 1.0 or True.

    The learners store λ as float64, so the int is put into the saved settings by wrapping the
    saved learner's ``settings()``; the learner restored into reports 1.0 (its own) or True
    (wrapped likewise). ``horde.checkpoint`` compares settings with their types (it once
    compared learner settings with ``!=`` and accepted both): this is the learner side of the
    class the outside run found (its planted change was in ``first_difference``, tested
    above).
    """
    saved, other = _learner(name, 1.0), _learner(name, 1.0)
    saved_learner = saved.learner if name == "Horde" else saved
    other_learner = other.learner if name == "Horde" else other

    def with_lam(learner: Any, lam: Any) -> None:
        settings = learner.settings
        monkeypatch.setattr(learner, "settings", lambda: {**settings(), "lam": lam})

    with_lam(saved_learner, [1] * saved_learner.n_demons)
    if here == "bool":
        with_lam(other_learner, [True] * other_learner.n_demons)
    path = tmp_path / "learner.npz"
    if name == "Horde":
        save(saved, path)
        with pytest.raises(ValueError, match="lam"):
            restore(other, path)
    else:
        save(saved, path)
        with pytest.raises(ValueError, match="lam"):
            restore(other, path)
