"""State-action features φ(s, a) for the demons (the seed's Q^w(s, a) = wᵀφ(s, a)).

A feature function gives the features of every action of an observation at once: the horde
needs φ(s_t, a_t) and φ̄_{t+1} = Σ_a π(a|s_{t+1}) φ(s_{t+1}, a).
"""

import abc
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


class FeatureFunction(abc.ABC):
    """φ(s, a) for every action of one observation. Subclasses set ``n_features`` and
    ``n_actions`` and implement :meth:`active_indices` (binary features, ``is_sparse = True``)
    or :meth:`dense` (``is_sparse = False``)."""

    n_features: int
    n_actions: int
    is_sparse: bool = False

    def dense(self, observation: Any) -> np.ndarray:
        """φ(s, ·) as a float64 array of shape ``(n_actions, n_features)``."""
        out = np.zeros((self.n_actions, self.n_features))
        np.put_along_axis(out, self.active_indices(observation), 1.0, axis=1)
        return out

    def active_indices(self, observation: Any) -> np.ndarray:
        """The active feature indices of φ(s, a) for every a: int64 ``(n_actions, k)``."""
        raise NotImplementedError(f"{type(self).__name__} has dense features only")


class OneHotStateAction(FeatureFunction):
    """One-hot features of a discretised state crossed with the action: the state
    ``(x_1, …, x_m)``, ``0 ≤ x_j < sizes[j]``, has the mixed-radix index
    s = ((x_1 · sizes[2] + x_2) · sizes[3] + …), and φ(s, a) the one active index
    a · n_states + s. The seed's 16 state bits × 2 actions are
    :func:`horde.robot.encoding.seed_features`.

    Args:
        sizes: the number of values of each state component, e.g. ``(8, 2)``.
        n_actions: the number of actions.
        discretise: maps an observation to the state tuple; the identity if omitted.
    """

    is_sparse = True

    def __init__(
        self,
        sizes: Sequence[int],
        n_actions: int,
        discretise: Callable[[Any], Sequence[int]] | None = None,
    ) -> None:
        sizes = tuple(sizes)
        if not sizes or any(not isinstance(s, int | np.integer) or s < 1 for s in sizes):
            raise ValueError(f"sizes must be a non-empty sequence of positive ints; got {sizes!r}")
        if not isinstance(n_actions, int | np.integer) or n_actions < 1:
            raise ValueError(f"n_actions must be a positive int; got {n_actions!r}")
        self.sizes = tuple(int(s) for s in sizes)
        self.n_states = int(np.prod(self.sizes))
        self.n_actions = int(n_actions)
        self.n_features = self.n_states * self.n_actions
        self._discretise = discretise
        self._action_offsets = (np.arange(self.n_actions, dtype=np.int64) * self.n_states)[:, None]

    def state_index(self, observation: Any) -> int:
        """The index s of the observation's state, in ``[0, n_states)``; a component that is
        not an integer (an int, numpy integer, or float of integer value) is an error."""
        state = self._discretise(observation) if self._discretise is not None else observation
        if type(state) is tuple and len(state) == len(self.sizes):  # the common case, fast
            index = 0
            for x, size in zip(state, self.sizes, strict=True):
                if type(x) is not int or not 0 <= x < size:
                    break  # the careful path below says what is wrong
                index = index * size + x
            else:
                return index
        m = len(self.sizes)
        wanted = f"observation must discretise to a sequence of {m} ints; got {state!r}"
        try:
            x = np.asarray(state)
        except ValueError as err:  # ragged
            raise TypeError(wanted) from err
        if x.dtype.kind not in "biuf" or x.ndim != 1:
            raise TypeError(wanted)
        if x.shape != (m,):
            raise ValueError(f"discretised state must have {m} components; got {state!r}")
        if (x != np.floor(x)).any():
            raise ValueError(f"state components must be integers; got {state!r}")
        bad = (x < 0) | (x >= self.sizes)
        if bad.any():
            j = int(np.argmax(bad))
            raise ValueError(
                f"state component {j} must be in [0, {self.sizes[j]}); got {x[j]} (state {state!r})"
            )
        return int(np.ravel_multi_index(tuple(x.astype(np.int64)), self.sizes))

    def active_indices(self, observation: Any) -> np.ndarray:
        return self._action_offsets + self.state_index(observation)
