r"""Autostep true online GQ(λ): per-feature step sizes adapted online, for D demons at once.

:class:`~horde.learners.TrueOnlineGQLambda` with its scalar α replaced by a vector of step
sizes α_t (one per demon and feature) that Autostep (Mahmood, Sutton, Degris & Pilarski,
ICASSP 2012, "Tuning-free step-size adaptation") adapts at every step. The true online
equivalence survives a diagonal step size A_t = diag(α_t) chosen at time t: the forward view
becomes θ^h_{k+1} = θ^h_k + A_k (G^h_k − θ^hᵀ_k φ_k) φ_k, and its backward view is the
true online one with α φ_t replaced by A_t φ_t (checked numerically in the tests).

Each call to :meth:`AutostepGQLambda.update` does, for every demon and every feature i:

.. code-block:: text

    δ_t      = r_{t+1} + (1 − γ_{t+1}) z_{t+1} + γ_{t+1} θ_tᵀ φ̄_{t+1} − θ_tᵀ φ_t
    c_t      = γ_t λ min(ρ_t, ρ_max)                              ρ_max = ∞: GQ(λ)'s trace
    ē_t      = φ_t + c_t ē_{t−1}                                 accumulating trace
    u_i      = ē_{t,i} (φ_{t,i} − γ_{t+1} φ̄_{t+1,i})             Autostep's x_i²
    g_i      = δ_t ē_{t,i} h_i                                   Autostep's δ x_i h_i
    v_i      ← max(|g_i|, v_i + (1/τ) α_i u_i (|g_i| − v_i))      (old α_i)
    α_i      ← α_i exp(μ g_i / v_i)                              (when v_i > 0)
    M        = max(Σ_i α_i u_i, 1);   α_i ← min(α_i / M, α_max)   M: the step cannot overshoot
    e_t      = c_t e_{t−1} + (1 − c_t e_{t−1}ᵀ φ_t) α ∘ φ_t        dutch trace, A_t inside
    e^w_t    = c_t e^w_{t−1} + η (1 − c_t (e^w_{t−1})ᵀ φ_t) α ∘ φ_t   dutch trace of w
    θ_{t+1}  = θ_t + δ_t e_t + (e_t − α ∘ φ_t) (θ_t − θ_{t−1})ᵀ φ_t
               − γ_{t+1} (1 − λ) (w_tᵀ ē_t) α ∘ φ̄_{t+1}
    w_{t+1}  = w_t + δ_t e^w_t − η (w_tᵀ φ_t) α ∘ φ_t
    h_i      ← h_i [1 − α_i ē_{t,i} φ_{t,i}]⁺ + α_i δ_t ē_{t,i}

with the conventions of :mod:`horde.learners.gq`, α_i starting at α_0 and h = v = 0. w's step
sizes are η α_t, so that w stays η times faster than θ however Autostep moves α.

From the paper to TD (our mapping, not the paper's): LMS's direction δ x becomes δ ē and
its curvature x_i² the diagonal entry ē_i (φ_i − γ φ̄_i) of the expected TD update's matrix, so
M bounds the step as Dabney & Barto (2012) bound α for TD; h_i decays by [1 − α_i ē_i φ_i]⁺
as in TIDBD (Kearney, Veeriah, Travnik, Pilarski & Sutton, 2019). μ = 0 gives the base
method with fixed α as long as M = 1. A known weakness: a feature with φ_{t,i} = φ̄_{t+1,i}
and γ = 1 has u_i = 0, so M does not bound its α_i; in the time-to-stop trials (issue 11)
μ ≥ 0.07 let some demons diverge. The ceiling ``alpha_max`` (ours; default ∞) made that rarer.

A second weakness, and the one the adaptation study met (issue 19: seed 2001, robot 77 of
100): M and the decay of h see only the features active at t and t + 1, but the trace of an
inactive feature i is multiplied by ρ_t too. A STOP taken by an ε = 0.01 behaviour in ROTATE
mode has ρ_t = 200, so ē_i of the state left a few steps earlier jumps from 5 to 1010 while
u_i = 0 (φ_{t,i} = φ̄_{t+1,i} = 0): M = 1, and the next δs move θ_i by about 200 α_i δ each
(there a prediction of 19.7 fell to 10.1 in one step, 20.3 being the truth). Autostep had by
then annealed α_i to 0.0015, so the error was still 26 % 6000 steps later. No step-size rule
that looks at the current features can see it: it is the importance ratio's variance in the
trace. ``rho_max`` truncates the ratio in the trace, c_t = γ_t λ min(ρ_t, ρ_max), as Retrace
(Munos, Stepleton, Harutyunyan & Bellemare 2016, c = λ min(1, ρ)) and, for a deterministic
target policy, where min(1, ρ) = π(a_t|s_t), tree backup (Precup, Sutton & Singh 2000) do; δ_t
already bootstraps from π's expected next features φ̄, so for tabular features the fixed point
is still Q^π, and with ρ_max = 1 ē_i grows by at most 1 a step.

Symbols: ``step_size`` the paper's α_i, ``alpha`` α_0 (their α_i(0)), ``mu`` μ, ``tau`` τ,
``h``, ``v`` their h_i, v_i, ``theta`` θ (their w); the rest as :mod:`horde.learners.true_online`.
Two backends compute the same step: ``"numba"`` (default,
:mod:`horde.learners._autostep_kernels`) and ``"numpy"``, the plain reference, tested equal.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.learners._autostep_kernels import autostep_step
from horde.learners.base import INF, ArrayField, LinearLearnerBase, in_range, rowdot, state_row
from horde.learners.gq import per_demon

__all__ = ["AutostepGQLambda"]


class AutostepGQLambda(LinearLearnerBase):
    """D true online GQ(λ) demons whose per-feature step sizes Autostep adapts (equations in
    the module docstring).

    Args:
      n_demons: D > 0.
      n_features: n > 0.
      alpha: α_0 > 0, every step size's initial value; scalar or (D,).
      eta: η ≥ 0, the ratio of w's step sizes to θ's (η α_t); scalar or (D,).
      lam: λ ∈ [0, 1]; scalar or (D,).
      mu: μ ≥ 0, Autostep's meta step size (0: fixed step sizes); scalar or (D,).
      tau: τ > 0, the time scale of v's decay; scalar or (D,).
      alpha_max: a ceiling on every step size, > 0 (``inf``: none); scalar or (D,).
      rho_max: the truncation of ρ in the traces, > 0 (``inf``: none, GQ(λ)'s traces;
        1: Retrace's); scalar or (D,).
      backend: ``"numba"`` (fused, default) or ``"numpy"`` (the plain reference).

    Attributes:
      theta, w, e, e_bar, e_w, theta_change: as :class:`~horde.learners.TrueOnlineGQLambda`'s.
      step_size: (D, n), the α_i used by the last update (read-only).
      h, v: (D, n), Autostep's h_i and v_i (read-only).
      alpha, eta, lam, mu, tau, alpha_max, rho_max: (D,) arrays, read-only.
      steps: number of updates since construction or :meth:`reset`.

    Checkpoints: as :class:`~horde.learners.TrueOnlineGQLambda`'s; the state also holds
    ``step_size``, ``h`` and ``v``, and the settings ``mu``, ``tau``, ``alpha_max`` and
    ``rho_max``.
    """

    _kernel = staticmethod(autostep_step)
    _what = "Autostep GQ(λ)"
    _state_rows = (*LinearLearnerBase._state_rows, "step_size", "h", "v")  # rows 6, 7, 8

    def __init__(
        self,
        n_demons: int,
        n_features: int,
        alpha: ArrayLike,
        eta: ArrayLike,
        lam: ArrayLike,
        mu: ArrayLike = 0.01,
        tau: ArrayLike = 1e4,
        alpha_max: ArrayLike = float("inf"),
        backend: str = "numba",
        rho_max: ArrayLike = float("inf"),
    ) -> None:
        # parameter rows ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}, γ_t, η, λ, μ, 1/τ, α_max, ρ_max
        self._allocate(n_demons, n_features, backend, 9, 11)
        d = self.n_demons
        self._alpha0 = per_demon("alpha", alpha, d, 0.0, INF, True)
        self._eta = per_demon("eta", eta, d, 0.0, INF, False)
        lam_ = per_demon("lam", lam, d, 0.0, 1.0, False)
        mu_ = per_demon("mu", mu, d, 0.0, INF, False)
        self._tau = per_demon("tau", tau, d, 0.0, INF, True)
        self._alpha_max = per_demon("alpha_max", _finite_ceiling(alpha_max), d, 0.0, INF, True)
        self._rho_max = per_demon("rho_max", _finite_ceiling(rho_max), d, 0.0, INF, True)
        self._params[5], self._params[9] = self._eta, self._alpha_max
        self._params[10] = self._rho_max
        self._params[6], self._params[7], self._params[8] = lam_, mu_, 1.0 / self._tau
        self.reset()

    alpha = ArrayField(
        "_alpha0", None, "α_0 per demon, the step sizes' initial value, shape (D,), read-only."
    )
    eta = ArrayField("_eta", None, "η per demon, shape (D,), read-only.")
    lam = ArrayField("_params", 6, "λ per demon, shape (D,), read-only.")
    mu = ArrayField("_params", 7, "μ per demon, shape (D,), read-only.")
    tau = ArrayField("_tau", None, "τ per demon, shape (D,), read-only.")
    alpha_max = ArrayField(
        "_alpha_max",
        None,
        "The ceiling on every step size per demon, shape (D,), read-only (the largest float"
        " when there is none).",
    )
    rho_max = ArrayField(
        "_rho_max",
        None,
        "The truncation of ρ in the traces per demon, shape (D,), read-only (the largest float"
        " when there is none).",
    )
    e = state_row(2, "e, shape (D, n): the dutch trace of θ (A_t inside).", settable=False)
    e_bar = state_row(3, "ē, shape (D, n): the accumulating trace.", settable=False)
    e_w = state_row(4, "e^w, shape (D, n): the dutch trace of w.", settable=False)
    step_size = ArrayField("_state", 6, "The step sizes α_i of the last update, (D, n), read-only.")
    h = ArrayField("_state", 7, "Autostep's h, shape (D, n), read-only.")
    v = ArrayField("_state", 8, "Autostep's v, shape (D, n), read-only.")

    def settings(self) -> dict[str, object]:
        """The constructor's arguments, as plain values and (D,) float64 copies (``alpha``
        is α_0; ``alpha_max`` and ``rho_max`` the largest float where there is none)."""
        return {
            **super().settings(),
            "mu": np.array(self.mu),
            "tau": np.array(self.tau),
            "alpha_max": np.array(self.alpha_max),
            "rho_max": np.array(self.rho_max),
        }

    def _check_state(self, arrays: Mapping[str, NDArray[np.float64]]) -> None:
        """Autostep's own: every step size > 0 (it is multiplied, never reset) and v ≥ 0."""
        if not in_range(arrays["step_size"], 0.0, INF, True):
            raise ValueError("state['step_size'] must be > 0")
        if not in_range(arrays["v"], 0.0, INF, False):
            raise ValueError("state['v'] must be >= 0")

    def reset(self) -> None:
        """Weights, traces, h, v to 0, step sizes to α_0, the stored γ_t to 0, steps to 0."""
        super().reset()
        self._state[6] = self._alpha0[:, np.newaxis]

    def _step_numpy(self, x: NDArray, xb: NDArray, delta: NDArray) -> tuple[NDArray, NDArray]:
        """The reference step: the module docstring's equations as numpy expressions."""
        (rho_t, r_tp1, z_tp1, gamma_tp1, gamma_t, eta, lam, mu, inv_tau, alpha_max,
         rho_max) = self._params  # fmt: skip
        theta, w, e, e_bar, e_w, d_theta, alpha, h, v = self._state
        col = np.newaxis
        x2 = np.broadcast_to(x, theta.shape)
        xb2 = np.broadcast_to(xb, theta.shape)
        delta[:] = (
            r_tp1 + (1.0 - gamma_tp1) * z_tp1 + gamma_tp1 * rowdot(theta, xb) - rowdot(theta, x)
        )
        c = gamma_t * lam * np.minimum(rho_t, rho_max)
        e_bar_t = x2 + c[:, col] * e_bar
        u = e_bar_t * (x2 - gamma_tp1[:, col] * xb2)
        grad = delta[:, col] * e_bar_t * h
        v_new = np.maximum(np.abs(grad), v + inv_tau[:, col] * alpha * u * (np.abs(grad) - v))
        ratio = np.divide(grad, v_new, out=np.zeros_like(grad), where=v_new > 0.0)
        alpha_t = alpha * np.exp(mu[:, col] * ratio)
        alpha_t /= np.maximum((alpha_t * u).sum(axis=1), 1.0)[:, col]
        alpha_t = np.minimum(alpha_t, alpha_max[:, col])
        a_phi = alpha_t * x2
        e_t = c[:, col] * e + (1.0 - c * rowdot(e, x))[:, col] * a_phi
        e_w_t = c[:, col] * e_w + (eta * (1.0 - c * rowdot(e_w, x)))[:, col] * a_phi
        old_change = rowdot(d_theta, x)
        step = (
            delta[:, col] * e_t
            + old_change[:, col] * (e_t - a_phi)
            - (gamma_tp1 * (1.0 - lam) * rowdot(w, e_bar_t))[:, col] * alpha_t * xb2
        )
        w += delta[:, col] * e_w_t - (eta * rowdot(w, x))[:, col] * a_phi
        theta += step
        h[...] = (
            h * np.maximum(1.0 - alpha_t * e_bar_t * x2, 0.0) + alpha_t * delta[:, col] * e_bar_t
        )
        e[...], e_bar[...], e_w[...], d_theta[...] = e_t, e_bar_t, e_w_t, step
        v[...], alpha[...] = v_new, alpha_t
        return step, alpha_t


def _finite_ceiling(value: ArrayLike) -> ArrayLike:
    """A ceiling with ∞ (none) as the largest float, which the kernel takes; anything that is
    not a number is passed on for :func:`per_demon` to refuse, naming the argument."""
    if isinstance(value, float | int | np.ndarray | list) and not isinstance(value, bool):
        arr = np.asarray(value)
        if arr.dtype.kind in "iuf":
            return np.where(np.isposinf(arr), np.finfo(np.float64).max, arr)
    return value
