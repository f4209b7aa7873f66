r"""Intrinsic rewards from a horde's demons, for B robots at once.

Each reward is a small class whose :meth:`update` takes one step's per-demon quantities,
batched as (B, D) arrays (B robots, D demons), and returns the (B,) reward, summed over the
demons as the seed's Eq. 1 is. Its running statistics are its state (``get_state`` and
``set_state``: dicts of numpy arrays), so a run can be checkpointed and resumed bit for bit.

The family is the one Linke, Ady, White, Degris & White (2020, JAIR 69, "Adapting Behavior
via Intrinsic Reward: A Survey and Empirical Study") compare. **Their text could not be
retrieved while this module was written**, so the definitions below are the ones commonly
given in the sources they survey, each class naming its own; where Linke et al. differ, this
module should follow them, and each docstring says what is unverified.

==========================  ==========================================================
class                       reward r_t (summed over the demons d)
==========================  ==========================================================
:class:`WeightChange`       Σ_d ‖θ_{d,t+1} − θ_{d,t}‖               (the seed's Eq. 1)
:class:`ErrorReduction`     Σ_d (ē^slow_{d,t} − ē^fast_{d,t}),  ē: EMAs of |δ|
:class:`UnexpectedDemonError`  Σ_d |δ̄_{d,t}| / (√(var δ_d) + ε)
:class:`StepSizeChange`     Σ_d Σ_i |log α_{d,i,t} − log α_{d,i,t−1}|
:class:`BayesianSurprise`   Σ_d KL(N(m_{d,t}, v_{d,t}) ‖ N(m_{d,t−1}, v_{d,t−1}))
==========================  ==========================================================

Sums run in index order (a cumulative sum, not a pairwise or BLAS reduction), in float64, so
the reward does not depend on the CPU. Inputs: finite arrays of the constructed shape.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from horde._checks import check_number, check_positive_int, describe
from horde._state import FlatState, restore_array
from horde.portable_math import log as portable_log

Array = NDArray[np.float64]

__all__ = [
    "BayesianSurprise",
    "ErrorReduction",
    "IntrinsicReward",
    "StepSizeChange",
    "UnexpectedDemonError",
    "WeightChange",
]


def _sum_last(x: Array) -> Array:
    """Σ over the last axis in index order (a cumulative sum adds strictly left to right)."""
    total: Array = np.cumsum(x, axis=-1)[..., -1]
    return total


def _rate(name: str, value: Any) -> float:
    """An exponential-average rate: a real number in (0, 1] (1: no averaging)."""
    return check_number(name, value, 0.0, 1.0, open_low=True)


class IntrinsicReward:
    """The shared contract: shapes, input checks and state as data.

    Args:
        n_robots: B, the batch of robots whose rewards are computed together.
        n_demons: D, the demons summed into each robot's reward.
    """

    _state_arrays: tuple[str, ...] = ()

    def __init__(self, n_robots: int, n_demons: int) -> None:
        self.n_robots = check_positive_int("n_robots", n_robots)
        self.n_demons = check_positive_int("n_demons", n_demons)
        self.n_steps = 0

    def _batch(
        self, name: str, value: Any, *, low: float = -math.inf, strict: bool = False
    ) -> Array:
        """``value`` as a float64 (B, D) array, finite and ≥ ``low`` (> with ``strict``)."""
        return self._array(name, value, (self.n_robots, self.n_demons), low=low, strict=strict)

    @staticmethod
    def _array(name: str, value: Any, shape: tuple[int, ...], *, low: float, strict: bool) -> Array:
        if not isinstance(value, np.ndarray) or value.dtype.kind not in "iuf":
            raise TypeError(
                f"{name} must be a real numpy array of shape {shape}; got {describe(value)}"
            )
        if value.shape != shape:
            raise ValueError(f"{name} must have shape {shape}; got {value.shape}")
        x = np.asarray(value, dtype=np.float64)
        if not np.isfinite(x).all():
            raise ValueError(
                f"{name} must be finite; got {int((~np.isfinite(x)).sum())} non-finite"
            )
        bad = x <= low if strict else x < low
        if bad.any():
            sign = ">" if strict else ">="
            raise ValueError(f"{name} must be {sign} {low:g}; got minimum {x.min()!r}")
        return x

    def update(self, value: Any) -> Array:
        """The (B,) reward for one step's per-demon quantities ``value`` (B, D), or (B, D, n)
        for :class:`StepSizeChange` (each subclass says which quantity it reads)."""
        raise NotImplementedError(f"{type(self).__name__} does not define update")

    def settings(self) -> dict[str, Any]:
        """The constructor's arguments, JSON values."""
        return {"n_robots": self.n_robots, "n_demons": self.n_demons}

    def get_state(self) -> FlatState:
        """Copies of the running statistics and the step count (a 0-d int64 array)."""
        state: FlatState = {key: getattr(self, key).copy() for key in self._state_arrays}
        state["n_steps"] = np.array(self.n_steps, dtype=np.int64)
        return state

    def set_state(self, state: FlatState) -> None:
        """Continue from a ``get_state()`` dict (a ``ValueError`` naming a key that misfits)."""
        expected = {*self._state_arrays, "n_steps"}
        if set(state) != expected:
            raise ValueError(
                f"state must have the keys {sorted(expected)}; got {sorted(map(str, state))}"
            )
        steps = state["n_steps"]
        if isinstance(steps, np.ndarray) and steps.shape == () and steps.dtype == np.int64:
            steps = int(steps)  # as get_state gives it; a checkpoint file gives a plain int
        if isinstance(steps, bool) or not isinstance(steps, int):
            raise ValueError(
                f"state['n_steps'] must be an int or a 0-d int64 array; got {describe(steps)}"
            )
        if steps < 0:
            raise ValueError(f"state['n_steps'] must be >= 0; got {int(steps)}")
        staged = {key: getattr(self, key).copy() for key in self._state_arrays}
        for key, target in staged.items():
            restore_array(state, key, target)
            if not np.isfinite(target).all():
                raise ValueError(f"state[{key!r}] must be finite")
        self._check_state(staged)
        for key, target in staged.items():
            setattr(self, key, target)
        self.n_steps = steps

    def _check_state(self, staged: dict[str, Array]) -> None:
        """Extra constraints on a restored state (none by default)."""


class WeightChange(IntrinsicReward):
    r"""The seed's Eq. 1: r_t = Σ_d ‖θ_{d,t+1} − θ_{d,t}‖.

    Modayil, Pilarski, White, Degris & Sutton (the seed), Eq. 1; Linke et al. (2020) call it
    weight change. With a fixed step size it does not fall to zero where the target is noisy
    (‖Δθ‖ ≈ α |δ| ‖e‖); with an introspective learner (Autostep) α anneals and it does. The
    norm is the learner's (``last_theta_change_norm``); the reward has no state.
    """

    def update(self, weight_change: Any) -> Array:
        """The (B,) reward Σ_d ‖Δθ_d‖ for one step's norms ``weight_change`` (B, D), ≥ 0."""
        norms = self._batch("weight_change", weight_change, low=0.0)
        self.n_steps += 1
        return _sum_last(norms)


class ErrorReduction(IntrinsicReward):
    r"""Learning progress as error reduction: a slow minus a fast average of |δ|.

    .. code-block:: text

        ē^fast_t = ē^fast_{t−1} + β_fast (|δ_t| − ē^fast_{t−1})
        ē^slow_t = ē^slow_{t−1} + β_slow (|δ_t| − ē^slow_{t−1})      β_slow < β_fast
        r_t      = Σ_d (ē^slow_{d,t} − ē^fast_{d,t})

    both averages starting at the first |δ| (so r_1 = 0). The reward is positive while the
    recent error is below the older error, i.e. while the demon is learning, and tends to 0
    when |δ| settles, learned or not: the learning progress of Schmidhuber (1991, "Curious
    model-building control systems") and Oudeyer, Kaplan & Hafner (2007, IEEE TEC, the
    decrease of the mean error between an older and a recent window), with exponential
    windows in place of their sliding ones. Unverified against Linke et al. (2020), whose
    "error reduction" / "learning progress" may use windows or the error before and after
    the update. The reward is signed (a rising error gives r < 0); clip it where needed.

    Args:
        fast_rate: β_fast in (0, 1], default 0.1 (a window of about 10 steps).
        slow_rate: β_slow in (0, β_fast), default 0.01 (about 100 steps): ten times slower,
            so that the two averages see different epochs of learning. Both to be chosen on
            selection seeds by the study.
    """

    _state_arrays = ("fast", "slow")

    def __init__(
        self, n_robots: int, n_demons: int, *, fast_rate: float = 0.1, slow_rate: float = 0.01
    ) -> None:
        super().__init__(n_robots, n_demons)
        self.fast_rate = _rate("fast_rate", fast_rate)
        self.slow_rate = _rate("slow_rate", slow_rate)
        if not self.slow_rate < self.fast_rate:
            raise ValueError(
                f"slow_rate must be < fast_rate ({self.fast_rate!r}); got {self.slow_rate!r}"
            )
        self.fast = np.zeros((self.n_robots, self.n_demons))
        self.slow = np.zeros((self.n_robots, self.n_demons))

    def settings(self) -> dict[str, Any]:
        return {**super().settings(), "fast_rate": self.fast_rate, "slow_rate": self.slow_rate}

    def update(self, delta: Any) -> Array:
        """The (B,) reward for one step's TD errors ``delta`` (B, D)."""
        error = np.abs(self._batch("delta", delta))
        if self.n_steps == 0:
            self.fast[...] = error
            self.slow[...] = error
        else:
            self.fast += self.fast_rate * (error - self.fast)
            self.slow += self.slow_rate * (error - self.slow)
        self.n_steps += 1
        return _sum_last(self.slow - self.fast)


class UnexpectedDemonError(IntrinsicReward):
    r"""Unexpected demon error (UDE): a recent mean of δ against δ's standard deviation.

    .. code-block:: text

        δ̄_t   = δ̄_{t−1} + β (δ_t − δ̄_{t−1})                     fast mean
        d_t   = δ_t − μ_{t−1};   μ_t = μ_{t−1} + β_v d_t          slow mean
        σ²_t  = (1 − β_v) (σ²_{t−1} + β_v d_t²)                  its exponential variance
        r_t   = Σ_d |δ̄_{d,t}| / (√σ²_{d,t} + ε)

    all starting at 0 (a TD error's expected value when the prediction is right). White,
    Modayil & Sutton (2014, "Surprise and curiosity for big data robotics", AAAI workshop):
    UDE = |δ̄ / (√var[δ] + ε)|, δ̄ a short exponential average and var[δ] over a long window;
    the variance is West's (1979) exponentially weighted one (Finch 2009). For i.i.d. zero-mean
    noise of any size δ̄ has variance β/(2 − β) var δ, so UDE's root mean square stays about
    √(β/(2 − β)) per demon (0.23 at β = 0.1; its mean, for Gaussian δ, √(2/π) times that:
    0.18): it is bounded for an unlearnable noisy target and large for a
    bias that the noise does not explain. Unverified against Linke et al.'s exact windows.

    Args:
        mean_rate: β in (0, 1], default 0.1 (about 10 steps: "recent").
        variance_rate: β_v in (0, 1], default 0.01 (about 100 steps: "long").
        epsilon: ε > 0, default 1e-3: keeps the ratio finite when δ has no variance yet,
            small beside the time-to-stop demon's δ (its cumulant is 1 a step).
    """

    _state_arrays = ("mean", "slow_mean", "variance")

    def __init__(
        self,
        n_robots: int,
        n_demons: int,
        *,
        mean_rate: float = 0.1,
        variance_rate: float = 0.01,
        epsilon: float = 1e-3,
    ) -> None:
        super().__init__(n_robots, n_demons)
        self.mean_rate = _rate("mean_rate", mean_rate)
        self.variance_rate = _rate("variance_rate", variance_rate)
        self.epsilon = check_number("epsilon", epsilon, 0.0, open_low=True)
        shape = (self.n_robots, self.n_demons)
        self.mean = np.zeros(shape)
        self.slow_mean = np.zeros(shape)
        self.variance = np.zeros(shape)

    def settings(self) -> dict[str, Any]:
        return {
            **super().settings(),
            "mean_rate": self.mean_rate,
            "variance_rate": self.variance_rate,
            "epsilon": self.epsilon,
        }

    def _check_state(self, staged: dict[str, Array]) -> None:
        if (staged["variance"] < 0).any():
            raise ValueError("state['variance'] must be >= 0")

    def update(self, delta: Any) -> Array:
        """The (B,) reward for one step's TD errors ``delta`` (B, D)."""
        d = self._batch("delta", delta)
        self.mean += self.mean_rate * (d - self.mean)
        deviation = d - self.slow_mean
        self.slow_mean += self.variance_rate * deviation
        self.variance = (1.0 - self.variance_rate) * (
            self.variance + self.variance_rate * deviation * deviation
        )
        self.n_steps += 1
        return _sum_last(np.abs(self.mean) / (np.sqrt(self.variance) + self.epsilon))


class StepSizeChange(IntrinsicReward):
    r"""Step-size change: how far an introspective learner moved its step sizes this step.

    .. code-block:: text

        r_t = Σ_d Σ_i |log α_{d,i,t} − log α_{d,i,t−1}|          r_1 = 0

    α the per-demon, per-feature step sizes of :class:`~horde.learners.AutostepGQLambda`
    (``step_size``, (D, n) per robot; here (B, D, n)). Autostep (Mahmood et al. 2012) moves
    α multiplicatively, α ← α exp(μ g / v), and shrinks it while the errors are noise, so the
    change is large while a prediction is being learned and falls once it is. The log makes
    the reward free of α's scale. Linke et al. (2020) compare a step-size-change reward with
    Autostep learners; whether theirs is on α or log α, and its norm, is unverified.
    A fixed-α learner gives r ≡ 0.

    Args:
        n_features: n, the features per demon.
    """

    _state_arrays = ("log_step_size",)

    def __init__(self, n_robots: int, n_demons: int, n_features: int) -> None:
        super().__init__(n_robots, n_demons)
        self.n_features = check_positive_int("n_features", n_features)
        self.log_step_size = np.zeros((self.n_robots, self.n_demons, self.n_features))

    def settings(self) -> dict[str, Any]:
        return {**super().settings(), "n_features": self.n_features}

    def update(self, step_size: Any) -> Array:
        """The (B,) reward for the step sizes ``step_size`` (B, D, n), all > 0, after a step."""
        shape = (self.n_robots, self.n_demons, self.n_features)
        alpha = self._array("step_size", step_size, shape, low=0.0, strict=True)
        log_alpha = portable_log(alpha)  # the same bits on every CPU
        if self.n_steps == 0:
            change = np.zeros(shape)
        else:
            change = np.abs(log_alpha - self.log_step_size)
        self.log_step_size = log_alpha
        self.n_steps += 1
        return _sum_last(_sum_last(change))


class BayesianSurprise(IntrinsicReward):
    r"""Bayesian surprise: the KL divergence between successive Gaussian beliefs about δ.

    .. code-block:: text

        d_t   = δ_t − m_{t−1};   m_t = m_{t−1} + β d_t
        v_t   = max((1 − β) (v_{t−1} + β d_t²), v_min)          m_0 = 0, v_0 = prior_variance
        r_t   = Σ_d ½ [log(v_{t−1} / v_t) + (v_t + (m_t − m_{t−1})²) / v_{t−1} − 1]

    the last line KL(N(m_t, v_t) ‖ N(m_{t−1}, v_{t−1})), the posterior's divergence from the
    prior (Itti & Baldi 2005/2009, "Bayesian surprise attracts human attention"), with the
    belief a Gaussian on the demon's TD error whose mean and variance are exponential
    averages (West 1979), as :class:`UnexpectedDemonError`'s are. This is an approximation of
    ours for a linear demon; Linke et al. (2020) include a Bayesian-surprise reward, but how
    they approximate the belief is unverified. It is ≥ 0, 0 when δ is constant once v has
    reached v_min (clipped at 0 against rounding), and O(β²) a step for stationary noise.

    Args:
        rate: β in (0, 1), default 0.01 (about 100 steps; 1 would forget the prior at once).
        prior_variance: v_0 > 0, default 1.0 (the time-to-stop demon's cumulant scale).
        min_variance: v_min > 0, default 1e-12: the floor that keeps v > 0 (without it a
            demon with δ ≡ 0 underflows v after ~70 000 steps at β = 0.01).
    """

    _state_arrays = ("mean", "variance")

    def __init__(
        self,
        n_robots: int,
        n_demons: int,
        *,
        rate: float = 0.01,
        prior_variance: float = 1.0,
        min_variance: float = 1e-12,
    ) -> None:
        super().__init__(n_robots, n_demons)
        self.rate = _rate("rate", rate)
        if self.rate == 1.0:
            raise ValueError("rate must be in (0, 1) for BayesianSurprise; got 1.0")
        self.min_variance = check_number("min_variance", min_variance, 0.0, open_low=True)
        self.prior_variance = check_number(
            "prior_variance", prior_variance, self.min_variance, open_low=False
        )
        shape = (self.n_robots, self.n_demons)
        self.mean = np.zeros(shape)
        self.variance = np.full(shape, self.prior_variance)

    def settings(self) -> dict[str, Any]:
        return {
            **super().settings(),
            "rate": self.rate,
            "prior_variance": self.prior_variance,
            "min_variance": self.min_variance,
        }

    def _check_state(self, staged: dict[str, Array]) -> None:
        if (staged["variance"] < self.min_variance).any():
            raise ValueError(f"state['variance'] must be >= min_variance ({self.min_variance!r})")

    def update(self, delta: Any) -> Array:
        """The (B,) reward for one step's TD errors ``delta`` (B, D)."""
        d = self._batch("delta", delta)
        old_mean, old_variance = self.mean, self.variance
        deviation = d - old_mean
        mean = old_mean + self.rate * deviation
        variance = np.maximum(
            (1.0 - self.rate) * (old_variance + self.rate * deviation * deviation),
            self.min_variance,
        )
        shift = mean - old_mean
        kl = 0.5 * (
            portable_log(old_variance / variance) + (variance + shift * shift) / old_variance - 1.0
        )
        kl = np.maximum(kl, 0.0)  # KL ≥ 0; rounding can leave −1e−17
        self.mean, self.variance = mean, variance
        self.n_steps += 1
        return _sum_last(kl)
