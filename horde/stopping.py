"""The seed's time-to-stop demon, for a batch of B independent robots at once.

Each robot has one demon answering q = ⟨r = 1, z = 0, γ = 1{v_wheel ≠ 0}, π = STOP⟩ (seed,
Sec. III) over state-action features crossed with the action (:mod:`horde.encoding`). With the
seed's encoding the state is s = 2 · velocity_level + desired_mode, 16 states, 32 features, one
active; its answer Q(s, STOP) = θ[STOP · 16 + s] is the expected number of control steps,
counting the step that takes STOP, until the velocity reading is 0 when STOP is held from then
on.

The B demons are the D = B rows of one learner (by default :class:`~horde.gq.GQLambda`), so a
batch of seeds costs one fused update per step. Row d learns only from robot d's stream.

How a new experiment uses it
    * another representation: ``StoppingDemons(B, α, η, λ, n_states=32)`` and pass each step's
      active state indices, (B,) for one-hot or (B, k) for k active binary features (tile
      codes); φ(s, a) is the state block of action a (:func:`horde.encoding.state_action_index`).
    * another learner: ``learner=`` any callable ``(n_demons, n_features, alpha, eta, lam)`` →
      an object with GQLambda's contract (:class:`Learner`): ``update(phi, rho, r, z, gamma,
      phi_bar) → δ``, ``theta`` (D, n), and ``last_theta_change_norm(ord)``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.encoding import (
    N_ACTIONS,
    N_SEED_STATES,
    STOP,
    seed_state,
    state_action_index,
    stop_block,
    stop_rho,
)
from horde.learners.gq import GQLambda
from horde.sparse import SparseFeatures

__all__ = ["N_SEED_STATES", "STOP", "Learner", "LearnerFactory", "StoppingDemons", "seed_state"]


class Learner(Protocol):
    """What the demons need of a learner: GQLambda's update contract and its weights."""

    theta: NDArray[np.float64]

    def update(
        self, phi: Any, rho: Any, r: Any, z: Any, gamma: Any, phi_bar: Any
    ) -> NDArray[np.float64]: ...

    def last_theta_change_norm(self, ord: float = 2) -> NDArray[np.float64]: ...


LearnerFactory = Callable[[int, int, ArrayLike, ArrayLike, ArrayLike], Learner]
"""``(n_demons, n_features, alpha, eta, lam) → Learner``, e.g. :class:`~horde.gq.GQLambda`."""


class StoppingDemons:
    """B time-to-stop demons, one per robot, learning with GQ(λ) (or ``learner``).

    Args:
        batch_size: B, the number of robots (seeds).
        alpha, eta, lam: GQ(λ)'s α, η and λ (scalars or one per robot).
        backend: the default learner's backend.
        n_states: the size of the state block (16: the seed's encoding).
        learner: builds the learner (see the module docstring), e.g.
            :class:`~horde.true_online.TrueOnlineGQLambda`; default GQLambda.
    """

    def __init__(self, batch_size: int, alpha: ArrayLike, eta: ArrayLike, lam: ArrayLike,
                 backend: str = "numba", *, n_states: int = N_SEED_STATES,
                 learner: LearnerFactory | None = None) -> None:  # fmt: skip
        if isinstance(n_states, bool) or not isinstance(n_states, int) or n_states < 1:
            raise ValueError(f"n_states must be a positive int; got {n_states!r}")
        self.n_states = n_states
        self.n_features = n_states * N_ACTIONS
        if learner is None:
            self.learner: Learner = GQLambda(
                batch_size, self.n_features, alpha, eta, lam, backend=backend
            )
        elif not callable(learner):
            raise TypeError(f"learner must be a learner class or factory; got {learner!r}")
        else:
            self.learner = learner(batch_size, self.n_features, alpha, eta, lam)
        self.batch_size = int(self.learner.theta.shape[0])
        self._ones = np.ones(self.batch_size)
        self._zeros = np.zeros(self.batch_size)

    def update(
        self,
        state: NDArray[np.int64],
        action: NDArray[np.int64],
        behaviour_probability: NDArray[np.float64],
        next_reading: NDArray[np.int64],
        next_state: NDArray[np.int64],
    ) -> NDArray[np.float64]:
        """One learner step for every robot; returns δ_t, shape (B,).

        Args:
            state: s_t's active state indices, (B,) or (B, k) ints in [0, n_states).
            action: a_t, (B,) ints, 0 = STOP, 1 = ROTATE.
            behaviour_probability: b(a_t|s_t), (B,) in (0, 1].
            next_reading: the velocity reading (encoder ticks) at t + 1; γ_{t+1} = 1{≠ 0}.
            next_state: s_{t+1}'s active state indices, like ``state``.
        """
        state = self._check_ints("state", state, self.n_states)
        action = self._check_ints("action", action, N_ACTIONS)
        next_state = self._check_ints("next_state", next_state, self.n_states)
        reading = np.asarray(next_reading)
        if reading.shape != (self.batch_size,) or reading.dtype.kind not in "iu":
            raise ValueError(
                f"next_reading must be an int array of shape ({self.batch_size},); got "
                f"{reading.dtype} of shape {reading.shape}"
            )
        b = np.asarray(behaviour_probability, dtype=np.float64)
        if b.shape != (self.batch_size,) or not np.all((b > 0) & (b <= 1)):
            raise ValueError(
                f"behaviour_probability must have shape ({self.batch_size},) with every entry "
                f"in (0, 1]; got shape {b.shape}, min {np.min(b) if b.size else None}"
            )
        gamma = (reading != 0).astype(np.float64)
        n, k = self.n_features, self.n_states
        phi_t = SparseFeatures(
            indices=_columns(state_action_index(state, _column(action, state), k)),
            values=None,
            n_features=n,
        )
        phi_bar = SparseFeatures(
            indices=_columns(state_action_index(next_state, STOP, k)), values=None, n_features=n
        )
        rho = stop_rho(action, b)
        return self.learner.update(phi_t, rho, self._ones, self._zeros, gamma, phi_bar)

    def _check_ints(self, name: str, x: ArrayLike, limit: int) -> NDArray[np.int64]:
        """``x`` as an int64 array of B rows with entries in [0, limit), or a ValueError."""
        arr = np.asarray(x)
        if arr.ndim not in (1, 2) or arr.shape[0] != self.batch_size or arr.dtype.kind not in "iu":
            raise ValueError(
                f"{name} must be an int array of shape ({self.batch_size},) or "
                f"({self.batch_size}, k); got {arr.dtype} of shape {arr.shape}"
            )
        if arr.min() < 0 or arr.max() >= limit:
            raise ValueError(
                f"{name} must be in [0, {limit}); got values {np.unique(arr).tolist()}"
            )
        return arr.astype(np.int64, copy=False)

    def stop_values(self) -> NDArray[np.float64]:
        """Q(s, STOP) for every state block entry of every robot: a (B, n_states) view of θ."""
        return stop_block(self.learner.theta, self.n_states)

    def get_state(self) -> dict[str, Any]:
        """The learner's state, for a checkpoint (:mod:`horde.state_checkpoint`); a learner
        without ``get_state`` is a ``TypeError`` naming it."""
        from horde._state import state_of

        return state_of("the demons' learner", self.learner)

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`get_state`'s result."""
        from horde._state import state_of

        state_of("the demons' learner", self.learner)  # the TypeError, if it has no state
        self.learner.set_state(state)  # type: ignore[attr-defined]

    def curiosity(self, ord: float = 2) -> NDArray[np.float64]:
        """Each robot's curiosity reward for the last step, ‖θ_{t+1} − θ_t‖ (seed Eq. 1)."""
        return self.learner.last_theta_change_norm(ord)


def _column(action: NDArray[np.int64], state: NDArray[np.int64]) -> NDArray[np.int64]:
    """``action`` shaped to broadcast against ``state`` ((B,) or (B, k))."""
    return action if state.ndim == 1 else action[:, None]


def _columns(indices: NDArray[np.int64]) -> NDArray[np.int64]:
    """Active indices as SparseFeatures wants them, (B, k)."""
    return indices[:, None] if indices.ndim == 1 else indices
