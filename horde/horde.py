"""The horde: many demons learning off-policy from one sensorimotor stream.

One :class:`Horde` owns the feature function φ(s, a) and a :class:`~horde.learners.gq.GQLambda`
learner with one row per demon. Each time step the robot does one thing, with behaviour
probability b(a_t|s_t), and every demon d learns about its own question
q_d = ⟨r_d, z_d, γ_d, π_d⟩ from it, with the importance-sampling ratio

    ρ_{d,t} = π_d(a_t | s_t) / b(a_t | s_t)

and the expected next features under its own target policy

    φ̄_{d,t+1} = Σ_a π_d(a | s_{t+1}) φ(s_{t+1}, a),

computed once per distinct target policy. The step returns the seed's curiosity reward
(Eq. 1),

    r_c^t = Σ_d ‖θ_{d,t+1} − θ_{d,t}‖,

with a configurable norm (the seed writes ‖·‖ without saying which; ℓ2 by default).

What is checked where. A value is validated once, where it is made: constant target policies
(:class:`~horde.questions.ConstantPolicy`) and constant cumulants, outcomes and continuations
(:func:`~horde.questions.constant`) when the horde is built; everything that changes with the
observation (a state-dependent π, a cumulant function's value, the behaviour probability, the
action, the features of a user's :class:`~horde.features.FeatureFunction`) every step, with
plain comparisons that cost little. The learner checks its own arguments (ρ, r, z, γ, φ).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from horde._checks import check_index_array, describe
from horde.features import FeatureFunction, OneHotStateAction
from horde.learners.gq import GQLambda
from horde.questions import (
    _PROBABILITY_TOLERANCE,
    ConstantPolicy,
    Policy,
    Question,
    check_probabilities,
    constant_value,
)
from horde.sparse import SparseFeatures

__all__ = ["Horde", "HordeStep"]

_NORMS: dict[Any, float] = {1: 1.0, 2: 2.0, "inf": np.inf, np.inf: np.inf}
_INF = math.inf
#: For each per-question signal: its name in messages, and the closed range of its values.
_SIGNALS = (("cumulant", -_INF, _INF), ("outcome", -_INF, _INF), ("gamma", 0.0, 1.0))


@dataclass(frozen=True)
class HordeStep:
    """What one horde step computed.

    Attributes:
        delta: the TD errors δ_t, shape (D,).
        rho: the importance-sampling ratios ρ_t, shape (D,).
        cumulant, outcome, gamma: r_{t+1}, z_{t+1}, γ_{t+1} of each question, shape (D,).
        curiosity: the curiosity reward r_c^t = Σ_d ‖θ_{d,t+1} − θ_{d,t}‖ (seed Eq. 1).
    """

    delta: np.ndarray
    rho: np.ndarray
    cumulant: np.ndarray
    outcome: np.ndarray
    gamma: np.ndarray
    curiosity: float


class _Signal:
    """One of r, z, γ for every demon: the constant values read once, the rest called.

    ``base`` holds every constant question's value (validated when the horde is built);
    ``calls`` lists (demon, function) for the questions whose value changes.
    """

    def __init__(
        self, name: str, lo: float, hi: float, questions: Sequence[Question], attr: str
    ) -> None:
        self.name, self.lo, self.hi = name, lo, hi
        self.base = np.zeros(len(questions))
        self.calls: list[tuple[int, Callable[[Any, int, Any], Any]]] = []
        for d, q in enumerate(questions):
            function = getattr(q, attr)
            value = constant_value(function)
            if value is None:
                self.calls.append((d, function))
                continue
            self.check(questions, d, value)
            self.base[d] = value
        self.base.flags.writeable = False

    def check(self, questions: Sequence[Question], d: int, value: Any) -> float:
        """``value`` as a float in [lo, hi], or an error naming the question."""
        if not isinstance(value, float):
            if isinstance(value, int | np.integer | np.floating) or (
                isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "biuf"
            ):
                value = float(value)
            else:
                raise TypeError(
                    f"question {d} ({questions[d].name!r}) gave {self.name} of type "
                    f"{type(value).__name__}; it must be a real number"
                )
        if not (self.lo <= value <= self.hi) or value == _INF or value == -_INF:
            allowed = "in [0, 1]" if self.name == "gamma" else "finite"
            raise ValueError(
                f"question {d} ({questions[d].name!r}) gave {self.name} {value!r}; "
                f"it must be {allowed}"
            )
        return value

    def values(
        self, questions: Sequence[Question], observation: Any, action: int, next_observation: Any
    ) -> NDArray[np.float64]:
        """This step's values, shape (D,) (a new array)."""
        out = self.base.copy()
        lo, hi = self.lo, self.hi
        for d, function in self.calls:
            v = function(observation, action, next_observation)
            # the common case with plain comparisons (NaN fails them); anything else is checked
            if type(v) is not float or not (lo <= v <= hi) or v - v != 0.0:
                v = self.check(questions, d, v)
            out[d] = v
        return out


def _shared_traces(
    questions: Sequence[Question], learner: Any, eta: Any, lam: Any, backend: str, share: Any
) -> dict[str, Any]:
    """The learner's ``trace_groups`` (and ``lazy``) for ``share_traces=True``: one label per
    (target policy, continuation, λ), numbered in order of first appearance."""
    if share is not True:
        raise TypeError(f"share_traces must be True or False; got {share!r}")
    if learner is not GQLambda:
        raise ValueError(f"share_traces needs the GQLambda learner; got {learner!r}")
    d = len(questions)
    lams = np.broadcast_to(np.asarray(lam, dtype=np.float64), (d,))
    labels: dict[Hashable, int] = {}
    groups = []
    for q, lam_d in zip(questions, lams, strict=True):
        gamma = constant_value(q.continuation)
        key = (q.policy.key, ("id", id(q.continuation)) if gamma is None else gamma, float(lam_d))
        groups.append(labels.setdefault(key, len(labels)))
    lazy = backend == "numba" and not np.asarray(eta, dtype=np.float64).any()
    return {"trace_groups": np.asarray(groups, dtype=np.int64), "lazy": bool(lazy)}


def _checked(
    features: FeatureFunction, questions: Sequence[Question], learner: Any, norm: Any
) -> list[Question]:
    """The questions as a list, after checking every argument of :class:`Horde` but the rates
    (which the learner checks)."""
    if not callable(learner):
        raise TypeError(f"learner must be a learner class or factory; got {learner!r}")
    if not isinstance(features, FeatureFunction):
        raise TypeError(f"features must be a horde.FeatureFunction; got {type(features).__name__}")
    questions = list(questions)
    if not questions:
        raise ValueError("questions must hold at least one Question; got none")
    for i, q in enumerate(questions):
        if not isinstance(q, Question):
            raise TypeError(f"questions[{i}] must be a horde.Question; got {type(q).__name__}")
        if q.policy.n_actions != features.n_actions:
            raise ValueError(
                f"questions[{i}] ({q.name!r}) has a policy over {q.policy.n_actions} actions "
                f"but the features have {features.n_actions}"
            )
    if isinstance(norm, bool) or not isinstance(norm, Hashable) or norm not in _NORMS:
        raise ValueError(f"norm must be 1, 2 or numpy.inf; got {norm!r}")
    return questions


class Horde:
    """Many GQ(λ) demons sharing one feature function and one stream of experience.

    Args:
        features: φ(s, a) for every action of an observation.
        questions: one question per demon.
        alpha, eta, lam: GQ(λ)'s step size α, the secondary step-size ratio η and the trace
            decay λ; scalars or one value per demon.
        norm: the norm in the curiosity reward: 1, 2 or ``numpy.inf`` (or ``"inf"``).
        backend: the learner's backend (see :class:`~horde.learners.gq.GQLambda`).
        learner: the learner class (or a factory with its signature), called as
            ``learner(D, n, alpha=, eta=, lam=, backend=)``; any learner with GQLambda's
            contract, e.g. :class:`~horde.learners.TrueOnlineGQLambda`. Default GQ(λ).
        share_traces: False (default) or True (GQLambda only): demons with the same target
            policy, continuation γ (the same constant, or the same function) and λ receive
            the same ρ and γ at every step over the one φ_t, so their traces are equal; the
            horde then gives the learner these groups as ``trace_groups`` (and ``lazy=True``
            when every η = 0 and the backend is numba), the fast paths of
            :mod:`horde.learners.gq`. Their results equal the default's to rounding only (sums
            taken in another order), which is why the default stays the plain step: a run
            whose numbers are committed must not change by the rounding of another path.
    """

    def __init__(
        self,
        features: FeatureFunction,
        questions: Sequence[Question],
        alpha: float | Sequence[float] | np.ndarray,
        eta: float | Sequence[float] | np.ndarray = 0.0,
        lam: float | Sequence[float] | np.ndarray = 0.0,
        norm: float | str = 2,
        backend: str = "numba",
        learner: Callable[..., Any] = GQLambda,
        share_traces: bool = False,
    ) -> None:
        questions = _checked(features, questions, learner, norm)
        self.features = features
        self.questions = questions
        self.norm = _NORMS[norm]
        fast: dict[str, Any] = {}
        if share_traces is not False:
            fast = _shared_traces(questions, learner, eta, lam, backend, share_traces)
        self.learner = learner(
            len(questions),
            features.n_features,
            alpha=alpha,
            eta=eta,
            lam=lam,
            backend=backend,
            **fast,
        )
        # One φ̄ per distinct target policy: demons whose policies have equal keys (the same
        # object, or equal constant probabilities) share a group.
        self._policies: list[Policy] = []
        group_of: dict[Hashable, int] = {}
        groups = []
        for q in questions:
            key = q.policy.key
            if key not in group_of:
                group_of[key] = len(self._policies)
                self._policies.append(q.policy)
            groups.append(group_of[key])
        self._group_of_demon = np.asarray(groups, dtype=np.intp)
        self._signals = [
            _Signal(name, lo, hi, questions, attr)
            for (name, lo, hi), attr in zip(
                _SIGNALS, ("cumulant", "outcome", "continuation"), strict=True
            )
        ]
        # Constant target policies are checked when they are made; their π, ρ's numerator per
        # action and φ̄'s policy weights are computed here once.
        self._constant_pi: NDArray[np.float64] | None = None
        self._rho_numerator: list[NDArray[np.float64]] = []
        self._bar_values: dict[int, NDArray[np.float64]] = {}
        if all(type(p).probabilities is ConstantPolicy.probabilities for p in self._policies):
            pi = np.stack(
                [np.asarray(p.probabilities(None), dtype=np.float64) for p in self._policies]
            )
            self._constant_pi = pi
            self._rho_numerator = [
                np.ascontiguousarray(pi[self._group_of_demon, a]) for a in range(features.n_actions)
            ]
        # A OneHotStateAction makes indices that are valid by construction.
        self._trusted_indices = (
            isinstance(features, OneHotStateAction)
            and type(features).active_indices is OneHotStateAction.active_indices
        )

    @property
    def n_demons(self) -> int:
        return len(self.questions)

    @property
    def theta(self) -> np.ndarray:
        """The answer weights, shape (D, n): row d is the seed's w_d."""
        return self.learner.theta

    # --- per-step values, checked where they are made ------------------------------------------
    def _policy_probabilities(self, observation: Any, which: str) -> NDArray[np.float64]:
        """π_g(·|observation) for every policy group g: shape (G, n_actions)."""
        if self._constant_pi is not None:
            return self._constant_pi
        n_actions = self.features.n_actions
        probs = np.empty((len(self._policies), n_actions))
        for g, policy in enumerate(self._policies):
            p = policy.probabilities(observation)
            if type(p) is np.ndarray and p.shape == (n_actions,) and p.dtype == np.float64:
                total = float(p.sum())
                # NaN and ±inf make the sum fail the comparison; a negative entry the minimum
                if abs(total - 1.0) <= _PROBABILITY_TOLERANCE and float(p.min()) >= 0.0:
                    probs[g] = p
                    continue
            check_probabilities(p, n_actions, name=f"{which} target policy {g} ({policy!r})")
            probs[g] = np.asarray(p, dtype=np.float64)
        return probs

    def _phi_of_all_actions(self, observation: Any, name: str) -> NDArray[Any]:
        """φ(s, ·): active indices (n_actions, k) if sparse, else dense (n_actions, n)."""
        features = self.features
        if features.is_sparse:
            idx = features.active_indices(observation)
            if self._trusted_indices:
                return idx
            return self._check_indices(idx, name)
        phi = features.dense(observation)
        if (
            type(phi) is not np.ndarray
            or phi.shape != (features.n_actions, features.n_features)
            or phi.dtype.kind not in "biuf"
        ):
            raise ValueError(
                f"features.dense({name}) must return an array of real numbers of shape "
                f"({features.n_actions}, {features.n_features}); got {describe(phi)}"
            )
        return phi  # its finiteness is checked by the learner's kernel

    def _check_indices(self, idx: Any, name: str) -> NDArray[np.int64]:
        features = self.features
        return check_index_array(
            f"features.active_indices({name})",
            idx,
            (features.n_actions, None),
            features.n_features,
            verb="return",
        )

    def _check_transition(self, action: Any, behaviour_probability: Any) -> tuple[int, float]:
        n_actions = self.features.n_actions
        if type(action) is not int:
            if isinstance(action, bool) or not isinstance(action, int | np.integer):
                raise TypeError(
                    f"action must be an int in [0, {n_actions}); got {type(action).__name__} "
                    f"{action!r}"
                )
            action = int(action)
        if not 0 <= action < n_actions:
            raise ValueError(f"action must be an int in [0, {n_actions}); got {action!r}")
        b = behaviour_probability
        if type(b) is not float:
            if isinstance(b, bool) or not isinstance(b, int | float | np.integer | np.floating):
                raise TypeError(
                    f"behaviour_probability must be a real number in (0, 1]; got "
                    f"{type(b).__name__} {b!r}"
                )
            b = float(b)
        if not (0.0 < b <= 1.0):
            if b > 1.0:
                why = "a probability cannot exceed 1"
            elif b <= 0.0:
                why = "a behaviour that gives the action taken probability 0 cannot have taken it"
            else:
                why = "not a number"
            raise ValueError(
                f"behaviour_probability must be in (0, 1] for the action taken; got {b!r} ({why})"
            )
        return action, b

    # --- the step -------------------------------------------------------------------------------
    def step(
        self,
        observation: Any,
        action: int,
        behaviour_probability: float,
        next_observation: Any,
    ) -> HordeStep:
        """Update every demon from one transition (s_t, a_t, s_{t+1}).

        Args:
            observation: s_t.
            action: a_t, an int in ``[0, n_actions)``.
            behaviour_probability: b(a_t | s_t), in (0, 1].
            next_observation: s_{t+1}.

        Raises:
            ValueError / TypeError: a bad argument, or a question, policy or feature function
                gave a bad value (the message names it); no demon has changed.
            FloatingPointError: the learner's weights became non-finite (see
                :meth:`horde.learners.gq.GQLambda.update`).
        """
        action, b = self._check_transition(action, behaviour_probability)
        groups = self._group_of_demon
        if self._constant_pi is not None:
            pi_tp1 = self._constant_pi
            rho = self._rho_numerator[action] / b
        else:
            pi_t = self._policy_probabilities(observation, "current")
            pi_tp1 = self._policy_probabilities(next_observation, "next")
            rho = pi_t[groups, action] / b

        questions = self.questions
        r_signal, z_signal, gamma_signal = self._signals
        cumulant = r_signal.values(questions, observation, action, next_observation)
        outcome = z_signal.values(questions, observation, action, next_observation)
        gamma = gamma_signal.values(questions, observation, action, next_observation)

        phi_all_t = self._phi_of_all_actions(observation, "observation")
        phi_all_tp1 = self._phi_of_all_actions(next_observation, "next_observation")
        phi_t: np.ndarray | SparseFeatures
        phi_bar: np.ndarray | SparseFeatures
        if self.features.is_sparse:
            nf = self.features.n_features
            phi_t = SparseFeatures._trusted(phi_all_t[action], None, nf)
            k = phi_all_tp1.shape[1]
            indices: NDArray[np.int64] = phi_all_tp1.reshape(-1)  # k per action a = 0, 1, …
            values = self._phi_bar_values(pi_tp1, k)
            if values.ndim == 2:
                per_demon = np.empty(values.shape, dtype=np.int64)
                per_demon[...] = indices  # the same indices for every demon, weighted per group
                indices = per_demon
            phi_bar = SparseFeatures._trusted(indices, values, nf)
        else:
            phi_t = phi_all_t[action]
            bars = pi_tp1 @ phi_all_tp1  # (G, n)
            phi_bar = bars[0] if len(self._policies) == 1 else bars[groups]

        delta = self.learner.update(phi_t, rho, cumulant, outcome, gamma, phi_bar)
        curiosity = float(self.learner.last_theta_change_norm(self.norm).sum())
        return HordeStep(delta, rho, cumulant, outcome, gamma, curiosity)

    def _phi_bar_values(self, pi_tp1: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        """The weight of each of φ̄'s n_actions · k indices: π(a|s_{t+1}) repeated k times per
        action, shape (n_actions · k,) for one policy group or (D, n_actions · k)."""
        if self._constant_pi is not None and k in self._bar_values:
            return self._bar_values[k]
        values = np.repeat(pi_tp1, k, axis=1)
        values = values[0] if len(self._policies) == 1 else values[self._group_of_demon]
        if self._constant_pi is not None:
            values.flags.writeable = False
            self._bar_values[k] = values
        return values

    def predict(self, observation: Any, action: int) -> np.ndarray:
        """Every demon's answer Q_d(s, a) = θ_dᵀ φ(s, a), shape (D,)."""
        action, _ = self._check_transition(action, 1.0)
        phi_all = self._phi_of_all_actions(observation, "observation")
        if self.features.is_sparse:
            return self.learner.predict(
                SparseFeatures._trusted(phi_all[action], None, self.features.n_features)
            )
        return self.learner.predict(phi_all[action])

    # --- checkpoints: settings and state as data (horde.checkpoint writes them) -------------
    def settings(self) -> dict[str, Any]:
        """What a horde must share with the one a checkpoint came from, item by item: the
        questions (names; each constant cumulant, outcome and continuation, None where it is
        a function), the target-policy groups and constant policies' probabilities, the
        feature function (class, sizes, sparsity), the curiosity norm, and the learner's class
        and ``settings()``."""
        features = self.features
        policies = []
        for policy in self._policies:
            if type(policy).probabilities is ConstantPolicy.probabilities:
                probabilities = [float(p) for p in policy.probabilities(None)]
                policies.append({"class": type(policy).__name__, "probabilities": probabilities})
            else:
                policies.append({"class": f"{type(policy).__module__}.{type(policy).__qualname__}"})
        constants = {}
        for name, signal in zip(("cumulant", "outcome", "gamma"), self._signals, strict=True):
            called = {d for d, _ in signal.calls}
            constants[f"constant_{name}"] = [
                None if d in called else float(signal.base[d]) for d in range(self.n_demons)
            ]
        return {
            "n_demons": self.n_demons,
            "question_names": [q.name for q in self.questions],
            **constants,
            "policy_group_of_demon": [int(g) for g in self._group_of_demon],
            "policies": policies,
            "n_features": int(features.n_features),
            "n_actions": int(features.n_actions),
            "is_sparse": bool(features.is_sparse),
            "features_class": f"{type(features).__module__}.{type(features).__qualname__}",
            "features_sizes": [int(s) for s in getattr(features, "sizes", ())],
            "norm": "inf" if self.norm == np.inf else float(self.norm),
            "learner_class": type(self.learner).__name__,
            "learner": self.learner.settings(),
        }

    def get_state(self) -> dict[str, Any]:
        """The learner's state (:meth:`horde.learners.GQLambda.get_state`): all a horde keeps."""
        return self.learner.get_state()

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`get_state`'s state (the learner checks it)."""
        self.learner.set_state(state)
