"""Curiosity rewards from introspective demons (issue 22): what a curiosity behaviour sees as
r_c, computed each step from the time-to-stop demon and, in the "distractors" condition, from
demons that predict pure noise.

``"eq1_fixed"`` is today's study: the seed's Eq. 1 from the fixed-α GQ(λ) demon, computed by
the stream itself (and the distractors' share by :class:`~experiments.curiosity.run.Distractors`);
no object here is used for it. Every other reward comes from *introspective* demons (Linke et
al. 2020): Autostep GQ(λ) (:class:`~horde.learners.AutostepGQLambda`), whose step sizes fall
once a prediction is learned. An introspective twin of the time-to-stop demon learns the same
question from the same steps beside it, and every distractor is introspective too; one of
:mod:`horde.intrinsic`'s rewards is computed over their columns D = 1 + n_distractors. The
demon that is judged (whose convergence the study measures) stays the fixed-α GQ(λ) demon of
every other behaviour, so a reward changes only what the robot does, never what is judged:

==========================  ===========================================  ======================
reward                      r_c of robot b (Σ over its D demons)         :mod:`horde.intrinsic`
==========================  ===========================================  ======================
``eq1_autostep``            Σ_d ‖Δθ_d‖₂                                  WeightChange
``error_reduction``         Σ_d (ē^slow_d − ē^fast_d), ē: EMAs of |δ_d|  ErrorReduction
``unexpected_demon_error``  Σ_d |δ̄_d| / (√var δ_d + ε)                   UnexpectedDemonError
``step_size_change``        Σ_d Σ_i |Δ log α_{d,i}|                      StepSizeChange
``bayesian_surprise``       Σ_d KL of δ_d's Gaussian belief              BayesianSurprise
==========================  ===========================================  ======================

A distractor k of robot b predicts q = ⟨r ~ N(0, 1) i.i.d., z = 0, γ = 0, π = STOP⟩ over the
demon's features, as :class:`~experiments.curiosity.run.Distractors`' do: its answer is 0
everywhere, and nothing about it can be learned past that.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import NDArray

from experiments.common.stream import StreamStep, check_in
from horde._state import part_of, prefixed, rng_state, set_rng_state
from horde.intrinsic import (
    BayesianSurprise,
    ErrorReduction,
    IntrinsicReward,
    StepSizeChange,
    UnexpectedDemonError,
    WeightChange,
)
from horde.learners import AutostepGQLambda
from horde.robot.encoding import N_ACTIONS, STOP, state_action_index, stop_rho
from horde.robot.stopping import StoppingDemons
from horde.sparse import SparseFeatures

__all__ = ["REWARDS", "IntrospectiveCuriosity", "IntrospectiveDemon", "RewardName"]

RewardName = Literal[
    "eq1_fixed", "eq1_autostep", "error_reduction", "unexpected_demon_error",
    "step_size_change", "bayesian_surprise",
]  # fmt: skip
"""the curiosity reward: eq1_fixed is the seed's Eq. 1 from the fixed-α demon (the baseline);
every other one is computed from Autostep demons (:mod:`experiments.curiosity.rewards`)"""
REWARDS: tuple[str, ...] = get_args(RewardName)


@dataclass(frozen=True)
class IntrospectiveDemon:
    """The Autostep GQ(λ) settings of the introspective demons (the time-to-stop demon and
    every distractor). The defaults are the adaptation study's ``autostep_tuned`` as it chose
    them on its own selection seed (α₀ = 0.02, μ = 0.1, α_max = 0.05) with its truncation of ρ
    in the traces (ρ_max = 1), which kept the hunt's 200 robots within the band; λ and η are
    the time-to-stop demon's."""

    alpha0: float = 0.02
    """Autostep's initial step size α₀"""
    mu: float = 0.1
    """Autostep's meta step size μ"""
    alpha_max: float = 0.05
    """the ceiling on every step size"""
    rho_max: float = 1.0
    """the truncation of ρ in the traces (Retrace's c = γλ min(ρ, 1))"""

    def __post_init__(self) -> None:
        for name in ("alpha0", "alpha_max", "rho_max"):
            check_in(name, getattr(self, name), "> 0")
        if not self.mu >= 0:
            raise ValueError(f"mu must be >= 0; got {self.mu!r}")

    def learner(
        self, n_demons: int, n_features: int, alpha: Any, eta: Any, lam: Any
    ) -> AutostepGQLambda:
        """The stream's learner factory: Autostep at these settings (``alpha`` is unused: α₀
        replaces the fixed demon's α)."""
        del alpha
        return AutostepGQLambda(n_demons, n_features, self.alpha0, eta, lam, mu=self.mu,
                                alpha_max=self.alpha_max, rho_max=self.rho_max)  # fmt: skip


def _intrinsic(reward: str, n_robots: int, n_demons: int, n_features: int) -> IntrinsicReward:
    """The :mod:`horde.intrinsic` reward of that name, at its documented defaults."""
    if reward == "eq1_autostep":
        return WeightChange(n_robots, n_demons)
    if reward == "error_reduction":
        return ErrorReduction(n_robots, n_demons)
    if reward == "unexpected_demon_error":
        return UnexpectedDemonError(n_robots, n_demons)
    if reward == "step_size_change":
        return StepSizeChange(n_robots, n_demons, n_features)
    if reward == "bayesian_surprise":
        return BayesianSurprise(n_robots, n_demons)
    raise ValueError(
        f"reward must be one of {sorted(set(REWARDS) - {'eq1_fixed'})} here (eq1_fixed is the "
        f"stream's own r_c); got {reward!r}"
    )


class IntrospectiveCuriosity:
    """A :class:`~experiments.common.stream.CuriosityReward`: r_c by ``reward`` from an Autostep
    twin of the time-to-stop demon (η = ``eta`` and λ = ``lam``, the judged demon's) and
    ``n_distractors`` Autostep distractors per robot (η = ``eta``, λ = 0: their γ is 0), all at
    the settings ``demon``."""

    def __init__(
        self,
        reward: str,
        n_distractors: int,
        demon: IntrospectiveDemon,
        eta: float,
        lam: float = 1.0,
    ) -> None:
        if reward not in REWARDS or reward == "eq1_fixed":
            _intrinsic(reward, 1, 1, 1)  # raises the ValueError that names the choices
        if isinstance(n_distractors, bool) or not isinstance(n_distractors, int):
            raise TypeError(f"n_distractors must be an int; got {n_distractors!r}")
        if n_distractors < 0:
            raise ValueError(f"n_distractors must be >= 0; got {n_distractors}")
        self.reward = reward
        self.n_distractors = n_distractors
        self.demon = demon
        self.eta = eta
        self.lam = lam
        self._intrinsic: IntrinsicReward | None = None
        self._twin: StoppingDemons | None = None
        self._distractors: AutostepGQLambda | None = None
        self._rng = np.random.default_rng(0)

    def start(self, batch_size: int, n_features: int, rng: np.random.Generator) -> None:
        k, d = self.n_distractors, self.demon
        self._batch, self._n_features, self._rng = batch_size, n_features, rng
        self._intrinsic = _intrinsic(self.reward, batch_size, 1 + k, n_features)
        n_states = n_features // N_ACTIONS
        self._twin = StoppingDemons(
            batch_size, d.alpha0, self.eta, self.lam, n_states=n_states, learner=d.learner
        )
        if k:
            self._distractors = d.learner(batch_size * k, n_features, None, self.eta, 0.0)
            self._zeros = np.zeros(batch_size * k)

    def step(self, step: StreamStep) -> NDArray[np.float64]:
        """This step's r_c, (B,): the twin and the distractors learn from the step, then the
        reward reads each one's column."""
        assert self._intrinsic is not None and self._twin is not None, "start was not called"
        delta = self._twin.update(step.demon_state, step.action, step.behaviour_probability,
                                  step.reading, step.next_demon_state)  # fmt: skip
        columns = [self._column(self._twin.learner, delta, 1)]
        if self._distractors is not None:
            columns.append(self._column(self._distractors, self._learn_noise(step),
                                        self.n_distractors))  # fmt: skip
        return self._intrinsic.update(np.concatenate(columns, axis=1))

    def _learn_noise(self, step: StreamStep) -> NDArray[np.float64]:
        """One update of every distractor (cumulant N(0, 1), γ = 0); their δ, (B·k,)."""
        learner, k = self._distractors, self.n_distractors
        assert learner is not None
        n_states = step.demons.n_states
        phi = np.repeat(state_action_index(step.demon_state, step.action, n_states), k)
        phi_bar = np.repeat(state_action_index(step.next_demon_state, STOP, n_states), k)
        rho = np.repeat(stop_rho(step.action, step.behaviour_probability), k)
        noise = self._rng.standard_normal(learner.n_demons)
        n = learner.n_features
        delta: NDArray[np.float64] = learner.update(
            SparseFeatures(phi[:, None], None, n), rho, noise, self._zeros, self._zeros,
            SparseFeatures(phi_bar[:, None], None, n),
        )  # fmt: skip
        return delta

    def _column(self, learner: Any, delta: NDArray[np.float64], k: int) -> NDArray[np.float64]:
        """What the reward reads of ``learner``'s last update, as (B, k) (or (B, k, n))."""
        b = self._batch
        if self.reward == "eq1_autostep":
            return np.asarray(learner.last_theta_change_norm(2)).reshape(b, k)
        if self.reward == "step_size_change":
            return np.asarray(learner.step_size).reshape(b, k, self._n_features)
        return np.asarray(delta, dtype=np.float64).reshape(b, k)

    def _twin_learner(self) -> AutostepGQLambda:
        assert self._twin is not None and isinstance(self._twin.learner, AutostepGQLambda)
        return self._twin.learner

    def get_state(self) -> dict[str, Any]:
        """The reward's statistics, the twin's and the distractors' learners and the noise,
        for a checkpoint."""
        assert self._intrinsic is not None and self._twin is not None, "start was not called"
        state = {"rng": rng_state(self._rng), **prefixed("reward", self._intrinsic.get_state())}
        state |= prefixed("twin", self._twin_learner().get_state())
        if self._distractors is not None:
            state |= prefixed("distractors", self._distractors.get_state())
        return state

    def set_state(self, state: dict[str, Any]) -> None:
        assert self._intrinsic is not None and self._twin is not None, "start was not called"
        set_rng_state(self._rng, state.get("rng"), "rng")
        self._intrinsic.set_state(part_of("reward", state))
        self._twin_learner().set_state(part_of("twin", state))
        if self._distractors is not None:
            self._distractors.set_state(part_of("distractors", state))
