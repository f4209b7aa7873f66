"""Questions q = ⟨r, z, γ, π⟩ and target policies (seed paper, Sec. II).

A demon answers one question with a generalized value function

    Q^q(s, a) = E[r_{t+1} + … + r_{t+T} + z_{t+T} | s_t = s, a_t = a],

following the target policy π after a: the cumulant r is collected every step, the episode
continues each step with probability γ (Maei & Sutton's termination probability is β = 1 − γ)
and the outcome z is collected on termination. r, z and γ are functions of the transition
``(observation, action, next_observation)``; π gives the action probabilities of an observation.
"""

import abc
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: r, z or γ: a function of (observation, action, next_observation) giving a float.
TransitionFunction = Callable[[Any, int, Any], float]

_PROBABILITY_TOLERANCE = 1e-9


def check_probabilities(
    probabilities: Any, n_actions: int, name: str = "probabilities"
) -> NDArray[np.float64]:
    """``probabilities`` as float64, or an error naming ``name`` unless it is a distribution
    over ``n_actions`` (within 1e-9 of summing to 1)."""
    p = probabilities
    if type(p) is np.ndarray and p.shape == (n_actions,) and p.dtype == np.float64:
        # the common case: NaN and ±inf fail the sum's comparison, a negative entry the minimum
        if abs(float(p.sum()) - 1.0) <= _PROBABILITY_TOLERANCE and float(p.min()) >= 0.0:
            return p
    p = np.asarray(p)
    if p.shape != (n_actions,):
        raise ValueError(f"{name} must have shape ({n_actions},); got shape {p.shape}")
    if not np.issubdtype(p.dtype, np.number) or np.issubdtype(p.dtype, np.complexfloating):
        raise TypeError(f"{name} must be real numbers; got dtype {p.dtype}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be finite; got {p.tolist()}")
    if np.any(p < 0):
        raise ValueError(f"{name} must be non-negative; got {p.tolist()}")
    total = float(p.sum())
    if abs(total - 1.0) > _PROBABILITY_TOLERANCE:
        raise ValueError(f"{name} must sum to 1; got {p.tolist()} (sum {total!r})")
    return np.asarray(p, dtype=np.float64)


class Policy(abc.ABC):
    """A target or behaviour policy: π(·|s) as an array of ``n_actions`` probabilities."""

    n_actions: int

    @abc.abstractmethod
    def probabilities(self, observation: Any) -> np.ndarray:
        """π(·|observation), shape ``(n_actions,)``, non-negative, summing to 1."""

    @property
    def key(self) -> Hashable:
        """Equal keys promise equal probabilities everywhere (a horde then computes φ̄ once for
        all their demons); by default each object is its own."""
        return ("object", id(self))


class ConstantPolicy(Policy):
    """The same action distribution in every state."""

    def __init__(self, probabilities: ArrayLike, name: str | None = None) -> None:
        p = np.array(probabilities, dtype=float)
        if p.ndim != 1 or p.size < 1:
            raise ValueError(f"probabilities must be a non-empty 1-d sequence; got shape {p.shape}")
        check_probabilities(p, p.size)
        p.setflags(write=False)
        self._p = p
        self.n_actions = p.size
        self.name = name or f"constant{p.tolist()}"

    def probabilities(self, observation: Any) -> np.ndarray:
        return self._p

    @property
    def key(self) -> Hashable:
        return ("constant", tuple(self._p.tolist()))

    def __repr__(self) -> str:
        return f"ConstantPolicy({self._p.tolist()}, name={self.name!r})"


class DeterministicPolicy(ConstantPolicy):
    """Always the same action, e.g. the seed's π = STOP."""

    def __init__(self, action: int, n_actions: int, name: str | None = None) -> None:
        if not isinstance(n_actions, int | np.integer) or n_actions < 1:
            raise ValueError(f"n_actions must be a positive int; got {n_actions!r}")
        if not isinstance(action, int | np.integer) or not 0 <= action < n_actions:
            raise ValueError(f"action must be an int in [0, {n_actions}); got {action!r}")
        super().__init__(np.eye(n_actions)[action], name=name or f"always{action}")
        self.action = int(action)


def constant(value: float) -> TransitionFunction:
    """A transition function that always returns ``value`` (e.g. r = 1, z = 0); a horde reads
    its value once (:func:`constant_value`) instead of calling it every step."""
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"value must be finite; got {value!r}")

    def _constant(observation: Any, action: int, next_observation: Any) -> float:
        return value

    _constant.__name__ = f"constant({value!r})"
    _constant.constant_value = value  # type: ignore[attr-defined]
    return _constant


def constant_value(function: TransitionFunction) -> float | None:
    """The value of a function made by :func:`constant`, or None for any other function."""
    value = getattr(function, "constant_value", None)
    return value if type(value) is float else None


@dataclass(frozen=True)
class Question:
    """q = ⟨r, z, γ, π⟩, with a name for tables and plots: ``cumulant`` r_{t+1}, collected
    every step; ``outcome`` z_{t+1}, collected on termination; ``continuation`` γ_{t+1} in
    [0, 1]; the target ``policy`` π."""

    cumulant: TransitionFunction
    outcome: TransitionFunction
    continuation: TransitionFunction
    policy: Policy
    name: str = "question"

    def __post_init__(self) -> None:
        for attr in ("cumulant", "outcome", "continuation"):
            if not callable(getattr(self, attr)):
                raise TypeError(
                    f"{attr} must be a callable (observation, action, next_observation) -> "
                    f"float; got {type(getattr(self, attr)).__name__}"
                )
        if not isinstance(self.policy, Policy):
            raise TypeError(f"policy must be a horde.Policy; got {type(self.policy).__name__}")


def stopping_time_question(
    is_moving: Callable[[Any], bool],
    stop_action: int = 0,
    n_actions: int = 2,
    name: str = "time_to_stop",
) -> Question:
    """The seed's question q = ⟨r = 1, z = 0, γ = 1{v_wheel ≠ 0}, π = STOP⟩ (Sec. III): Q(s, a)
    is the expected number of steps, counting a's, until ``is_moving(next_observation)`` is
    False when STOP is applied from then on (1 if the wheel reads 0 right after a)."""

    def continuation(observation: Any, action: int, next_observation: Any) -> float:
        return 1.0 if is_moving(next_observation) else 0.0

    policy = DeterministicPolicy(stop_action, n_actions, name="STOP")
    return Question(constant(1.0), constant(0.0), continuation, policy, name)


def discounted_return_question(
    signal: Callable[[Any], float], gamma: float, policy: Policy, name: str = "nexting"
) -> Question:
    """Nexting, q = ⟨r = signal(s_{t+1}), z = 0, γ, π⟩: Σ_k γ^k signal_{t+k+1} under π."""
    if not 0.0 <= float(gamma) <= 1.0:
        raise ValueError(f"gamma must be in [0, 1]; got {gamma!r}")

    def cumulant(observation: Any, action: int, next_observation: Any) -> float:
        return float(signal(next_observation))

    return Question(cumulant, constant(0.0), constant(float(gamma)), policy, name)
