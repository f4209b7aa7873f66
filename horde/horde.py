"""The horde: many demons learning off-policy from one sensorimotor stream.

Demon d learns its question q_d = ⟨r_d, z_d, γ_d, π_d⟩ from each transition with the ratio
ρ_{d,t} = π_d(a_t|s_t) / b(a_t|s_t) and the expected next features
φ̄_{d,t+1} = Σ_a π_d(a|s_{t+1}) φ(s_{t+1}, a) (once per distinct target policy). A step returns
the seed's curiosity reward (Eq. 1) r_c^t = Σ_d ‖θ_{d,t+1} − θ_{d,t}‖ (ℓ2 unless told: the
seed does not say). Constant policies and signals are checked when the horde is built, all else
every step (the learner checks ρ, r, z, γ and φ itself).
"""

import math
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from horde._checks import check_index_array, describe
from horde.features import FeatureFunction, OneHotStateAction
from horde.learners.gq import GQLambda
from horde.questions import ConstantPolicy, Policy, Question, check_probabilities, constant_value
from horde.sparse import SparseFeatures

_NORMS: dict[Any, float] = {1: 1.0, 2: 2.0, "inf": np.inf, np.inf: np.inf}


@dataclass(frozen=True)
class HordeStep:
    """One step's TD errors δ_t, ratios ρ_t, r_{t+1} (``cumulant``), z_{t+1} (``outcome``)
    and γ_{t+1} (``gamma``), each of shape (D,), and the curiosity reward r_c^t."""

    delta: np.ndarray
    rho: np.ndarray
    cumulant: np.ndarray
    outcome: np.ndarray
    gamma: np.ndarray
    curiosity: float


class _Signal:
    """One of r, z, γ for every demon: ``base`` holds the constant questions' values (checked
    once), ``calls`` the (demon, function) pairs called every step."""

    def __init__(self, name: str, lo: float, hi: float, questions: list[Question]) -> None:
        self.name, self.lo, self.hi = name, lo, hi
        self.question_names = [q.name for q in questions]
        self.base = np.zeros(len(questions))
        self.calls: list[tuple[int, Callable[[Any, int, Any], Any]]] = []
        for d, q in enumerate(questions):
            function = getattr(q, "continuation" if name == "gamma" else name)
            value = constant_value(function)
            if value is None:
                self.calls.append((d, function))
            else:
                self.base[d] = self.check(d, value)
        self.base.flags.writeable = False

    def check(self, d: int, value: Any) -> float:
        """``value`` as a float in [lo, hi], or an error naming the question."""
        which = f"question {d} ({self.question_names[d]!r}) gave {self.name}"
        if not isinstance(value, int | float | np.integer | np.floating) and not (
            isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "biuf"
        ):
            raise TypeError(f"{which} of type {type(value).__name__}; it must be a real number")
        value = float(value)
        if not (self.lo <= value <= self.hi) or math.isinf(value):
            allowed = "in [0, 1]" if self.name == "gamma" else "finite"
            raise ValueError(f"{which} {value!r}; it must be {allowed}")
        return value

    def values(self, observation: Any, action: int, next_observation: Any) -> NDArray[np.float64]:
        """This step's values, shape (D,) (a new array)."""
        out = self.base.copy()
        lo, hi = self.lo, self.hi
        for d, function in self.calls:
            v = function(observation, action, next_observation)
            # the common case with plain comparisons (NaN fails them); anything else is checked
            if type(v) is not float or not (lo <= v <= hi) or v - v != 0.0:
                v = self.check(d, v)
            out[d] = v
        return out


def _shared_traces(
    questions: list[Question], learner: Any, eta: Any, lam: Any, backend: str, share: Any
) -> dict[str, Any]:
    """``share_traces=True``'s ``trace_groups`` (one label per (target policy, continuation,
    λ), in order of first appearance) and ``lazy``."""
    if share is not True:
        raise TypeError(f"share_traces must be True or False; got {share!r}")
    if not (isinstance(learner, type) and issubclass(learner, GQLambda)):
        raise ValueError(
            "share_traces needs the GQLambda learner or a subclass (TreeBackupGQ, RetraceGQ);"
            f" got {learner!r}"
        )
    lams = np.broadcast_to(np.asarray(lam, dtype=np.float64), (len(questions),))
    labels: dict[Hashable, int] = {}
    groups = []
    for q, lam_d in zip(questions, lams, strict=True):
        gamma = constant_value(q.continuation)
        key = (q.policy.key, ("id", id(q.continuation)) if gamma is None else gamma, float(lam_d))
        groups.append(labels.setdefault(key, len(labels)))
    lazy = backend == "numba" and not np.asarray(eta, dtype=np.float64).any()
    return {"trace_groups": np.asarray(groups, dtype=np.int64), "lazy": bool(lazy)}


def _checked(features: Any, questions: Any, learner: Any, norm: Any) -> list[Question]:
    """The questions as a list, after checking the other arguments but the rates."""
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
        alpha, eta, lam: GQ(λ)'s step size α, secondary step-size ratio η and trace decay λ;
            scalars or one value per demon.
        norm: the curiosity reward's norm: 1, 2 or ``numpy.inf`` (or ``"inf"``).
        backend: the learner's backend (see :class:`~horde.learners.gq.GQLambda`).
        learner: a class or factory called as ``learner(D, n, alpha=, eta=, lam=, backend=)``
            with GQLambda's contract (e.g. ``TrueOnlineGQLambda``); a learner whose
            ``needs_target_probability`` is true (``TreeBackupGQ``) also gets ``pi=π(a_t|s_t)``.
        share_traces: True (GQLambda or a subclass) gives the learner one trace group per (target
            policy, continuation, λ), whose traces are equal, and ``lazy=True`` when every
            η = 0 on numba: the fast paths of :mod:`horde.learners.gq`. They equal the default
            plain step to rounding only, so committed runs keep the default False.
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
        self.questions = qs = _checked(features, questions, learner, norm)
        self.features, self.norm = features, _NORMS[norm]
        kwargs = {"alpha": alpha, "eta": eta, "lam": lam, "backend": backend}
        if share_traces is not False:
            kwargs |= _shared_traces(qs, learner, eta, lam, backend, share_traces)
        self.learner = learner(len(qs), features.n_features, **kwargs)
        # one φ̄ per group of demons whose target policies have equal keys
        self._policies: list[Policy] = []
        group_of: dict[Hashable, int] = {}
        for q in qs:
            if q.policy.key not in group_of:
                group_of[q.policy.key] = len(self._policies)
                self._policies.append(q.policy)
        self._group_of_demon = np.asarray([group_of[q.policy.key] for q in qs], dtype=np.intp)
        self._signals = [
            _Signal("cumulant", -math.inf, math.inf, qs),
            _Signal("outcome", -math.inf, math.inf, qs),
            _Signal("gamma", 0.0, 1.0, qs),
        ]
        # constant target policies: π, ρ's numerator per action and φ̄'s weights computed once
        self._constant_pi: NDArray[np.float64] | None = None
        self._bar_values: dict[int, NDArray[np.float64]] = {}
        if all(type(p).probabilities is ConstantPolicy.probabilities for p in self._policies):
            pi = np.stack([np.asarray(p.probabilities(None), np.float64) for p in self._policies])
            self._constant_pi = pi
            self._rho_numerator = [
                np.ascontiguousarray(pi[self._group_of_demon, a]) for a in range(features.n_actions)
            ]
        # a OneHotStateAction makes indices that are valid by construction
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

    def _policy_probabilities(self, observation: Any, which: str) -> NDArray[np.float64]:
        """π_g(·|observation) for every policy group g: shape (G, n_actions)."""
        n = self.features.n_actions
        return np.stack(
            [
                check_probabilities(
                    p.probabilities(observation), n, f"{which} target policy {g} ({p!r})"
                )
                for g, p in enumerate(self._policies)
            ]
        )

    def _phi_of_all_actions(self, observation: Any, name: str) -> NDArray[Any]:
        """φ(s, ·): active indices (n_actions, k) if sparse, else dense (n_actions, n)."""
        f = self.features
        if f.is_sparse:
            idx = f.active_indices(observation)
            if self._trusted_indices:
                return idx
            where = f"features.active_indices({name})"
            return check_index_array(where, idx, (f.n_actions, None), f.n_features, verb="return")
        phi = f.dense(observation)
        shape = (f.n_actions, f.n_features)
        if type(phi) is not np.ndarray or phi.shape != shape or phi.dtype.kind not in "biuf":
            raise ValueError(
                f"features.dense({name}) must return an array of real numbers of shape {shape}; "
                f"got {describe(phi)}"
            )
        return phi  # its finiteness is checked by the learner's kernel

    def _check_transition(self, action: Any, b: Any) -> tuple[int, float]:
        n = self.features.n_actions
        if type(action) is not int:
            if isinstance(action, bool) or not isinstance(action, int | np.integer):
                raise TypeError(
                    f"action must be an int in [0, {n}); got {type(action).__name__} {action!r}"
                )
            action = int(action)
        if not 0 <= action < n:
            raise ValueError(f"action must be an int in [0, {n}); got {action!r}")
        if type(b) is not float:
            if isinstance(b, bool) or not isinstance(b, int | float | np.integer | np.floating):
                raise TypeError(
                    "behaviour_probability must be a real number in (0, 1]; got "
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

    def step(
        self, observation: Any, action: int, behaviour_probability: float, next_observation: Any
    ) -> HordeStep:
        """Update every demon from one transition (s_t, a_t, s_{t+1}), ``action`` an int in
        ``[0, n_actions)`` taken with ``behaviour_probability`` b(a_t|s_t) in (0, 1].

        Raises:
            ValueError / TypeError: a bad argument, or a question, policy or feature function
                gave a bad value (the message names it); no demon has changed.
            FloatingPointError: the weights became non-finite (see ``GQLambda.update``).
        """
        action, b = self._check_transition(action, behaviour_probability)
        groups = self._group_of_demon
        if self._constant_pi is not None:
            pi_tp1 = self._constant_pi
            pi_a = self._rho_numerator[action]  # π(a_t|s_t) per demon
        else:
            pi_t = self._policy_probabilities(observation, "current")
            pi_tp1 = self._policy_probabilities(next_observation, "next")
            pi_a = pi_t[groups, action]
        rho = pi_a / b
        r, z, gamma = (s.values(observation, action, next_observation) for s in self._signals)
        phi_all_t = self._phi_of_all_actions(observation, "observation")
        phi_all_tp1 = self._phi_of_all_actions(next_observation, "next_observation")
        phi_t: np.ndarray | SparseFeatures
        phi_bar: np.ndarray | SparseFeatures
        if self.features.is_sparse:
            nf = self.features.n_features
            phi_t = SparseFeatures._trusted(phi_all_t[action], None, nf)
            k = phi_all_tp1.shape[1]
            indices: NDArray[np.int64] = phi_all_tp1.reshape(-1)  # k per action a = 0, 1, …
            values = self._bar_values.get(k)
            if values is None:  # π(a|s_{t+1}) for each of φ̄'s n_actions · k indices
                values = np.repeat(pi_tp1, k, axis=1)
                values = values[0] if len(self._policies) == 1 else values[groups]
                if self._constant_pi is not None:
                    values.flags.writeable = False
                    self._bar_values[k] = values
            if values.ndim == 2:
                per_demon = np.empty(values.shape, dtype=np.int64)
                per_demon[...] = indices  # the same indices for every demon, weighted per group
                indices = per_demon
            phi_bar = SparseFeatures._trusted(indices, values, nf)
        else:
            phi_t = phi_all_t[action]
            bars = pi_tp1 @ phi_all_tp1  # (G, n)
            phi_bar = bars[0] if len(self._policies) == 1 else bars[groups]
        if getattr(self.learner, "needs_target_probability", False):
            delta = self.learner.update(phi_t, rho, r, z, gamma, phi_bar, pi=pi_a)
        else:
            delta = self.learner.update(phi_t, rho, r, z, gamma, phi_bar)
        curiosity = float(self.learner.last_theta_change_norm(self.norm).sum())
        return HordeStep(delta, rho, r, z, gamma, curiosity)

    def predict(self, observation: Any, action: int) -> np.ndarray:
        """Every demon's answer Q_d(s, a) = θ_dᵀ φ(s, a), shape (D,)."""
        action, _ = self._check_transition(action, 1.0)
        phi = self._phi_of_all_actions(observation, "observation")[action]
        if self.features.is_sparse:
            return self.learner.predict(
                SparseFeatures._trusted(phi, None, self.features.n_features)
            )
        return self.learner.predict(phi)

    def settings(self) -> dict[str, Any]:
        """What a horde must share with the one a checkpoint came from: the questions' names
        and constant signals (None for a function), the target-policy groups and constant
        policies' probabilities, the features, the norm, and the learner's class and settings."""
        f = self.features
        policies = []
        for p in self._policies:
            if type(p).probabilities is ConstantPolicy.probabilities:
                probabilities = [float(x) for x in p.probabilities(None)]
                policies.append({"class": type(p).__name__, "probabilities": probabilities})
            else:
                policies.append({"class": f"{type(p).__module__}.{type(p).__qualname__}"})
        constants = {}
        for signal in self._signals:
            called = {d for d, _ in signal.calls}
            constants[f"constant_{signal.name}"] = [
                None if d in called else float(signal.base[d]) for d in range(self.n_demons)
            ]
        return {
            "n_demons": self.n_demons,
            "question_names": [q.name for q in self.questions],
            **constants,
            "policy_group_of_demon": [int(g) for g in self._group_of_demon],
            "policies": policies,
            "n_features": int(f.n_features),
            "n_actions": int(f.n_actions),
            "is_sparse": bool(f.is_sparse),
            "features_class": f"{type(f).__module__}.{type(f).__qualname__}",
            "features_sizes": [int(s) for s in getattr(f, "sizes", ())],
            "norm": "inf" if self.norm == np.inf else float(self.norm),
            "learner_class": type(self.learner).__name__,
            "learner": self.learner.settings(),
        }

    def get_state(self) -> dict[str, Any]:
        """The learner's state: all a horde keeps."""
        return self.learner.get_state()

    def set_state(self, state: dict[str, Any]) -> None:
        self.learner.set_state(state)
