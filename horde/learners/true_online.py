r"""True online GQ(λ) for a horde of D demons that share one feature vector per step.

True online GTD(λ) (van Hasselt, Mahmood & Sutton, UAI 2014, "Off-policy TD(λ) with a true
online equivalence"; van Seijen, Mahmood, Pilarski, Machado & Sutton, JMLR 2016) for action
values in the GQ(λ) convention of :mod:`horde.learners.gq`. Each update does, per demon:

.. code-block:: text

    δ_t       = r_{t+1} + (1 − γ_{t+1}) z_{t+1} + γ_{t+1} θ_tᵀ φ̄_{t+1} − θ_tᵀ φ_t
    c_t       = γ_t λ ρ_t                                         (c_0 = 0)
    e_t       = c_t e_{t−1} + α (1 − c_t e_{t−1}ᵀ φ_t) φ_t           dutch trace of θ
    ē_t       = φ_t + c_t ē_{t−1}                                   GQ(λ)'s accumulating trace
    e^w_t     = c_t e^w_{t−1} + αη (1 − c_t (e^w_{t−1})ᵀ φ_t) φ_t   dutch trace of w
    θ_{t+1}   = θ_t + δ_t e_t + (e_t − α φ_t) (θ_t − θ_{t−1})ᵀ φ_t
                − α γ_{t+1} (1 − λ) (w_tᵀ ē_t) φ̄_{t+1}
    w_{t+1}   = w_t + δ_t e^w_t − αη (w_tᵀ φ_t) φ_t

with φ_t, φ̄_{t+1}, ρ_t and γ_t (the previous update's γ, 0 at first) as in
:class:`~horde.learners.GQLambda`, and θ_{−1} = θ_0. For action values ρ_t weighs only the
continuation, so it moves into c_t (the paper's state-value traces carry ρ_t in front).
With η = 0 and w = 0 (or λ = 1) θ_h equals the forward view's θ^h_h of the interim λ-return
at every horizon h, for any α; λ = 0 gives GQ(0) exactly; ρ ≡ 1 and η = 0 give true online
TD(λ) (van Seijen et al. 2016, Alg. 1). The tests check these numerically.

Symbols: ``theta`` θ (the seed paper's w_d), ``w`` w (van Hasselt et al.'s h), ``e`` the
dutch trace e (α inside), ``e_bar`` ē (their e^∇), ``e_w`` e^w (their e^h), ``eta`` η (their
β = αη). Backends: ``"numba"`` (default, :mod:`horde.learners._true_online_kernels`) and
``"numpy"``, the plain reference, tested equal.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.learners._true_online_kernels import true_online_step
from horde.learners.base import INF, ArrayField, LinearLearnerBase, rowdot, state_row
from horde.learners.gq import per_demon

__all__ = ["TrueOnlineGQLambda"]


class TrueOnlineGQLambda(LinearLearnerBase):
    """D true online GQ(λ) demons sharing one feature vector per step (module docstring).

    Args:
      n_demons: D > 0.
      n_features: n > 0.
      alpha: α > 0, the step size of θ; scalar or shape (D,).
      eta: η ≥ 0, the ratio of w's step size to θ's (w moves by α·η); scalar or (D,).
      lam: λ ∈ [0, 1]; scalar or (D,).
      backend: ``"numba"`` (fused, default) or ``"numpy"`` (the plain reference).

    Attributes: ``theta``, ``w``, ``e``, ``e_bar``, ``e_w`` ((D, n); assigning copies in any
    value that broadcasts, and assigning ``theta`` zeroes ``theta_change``), ``theta_change``
    (θ_{t+1} − θ_t of the last update, read-only), ``alpha``, ``eta``, ``lam`` ((D,),
    read-only) and ``steps``. :meth:`settings` and :meth:`get_state` are plain data; a learner
    built with those settings and given the state (:meth:`set_state`) continues bit for bit.
    """

    _kernel = staticmethod(true_online_step)
    _what = "true online GQ(λ)"

    def __init__(
        self,
        n_demons: int,
        n_features: int,
        alpha: ArrayLike,
        eta: ArrayLike,
        lam: ArrayLike,
        backend: str = "numba",
    ) -> None:
        # parameter rows ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}, γ_t, α, η, λ (the kernel's one argument)
        self._allocate(n_demons, n_features, backend, 6, 8)
        d = self.n_demons
        self._params[5] = per_demon("alpha", alpha, d, 0.0, INF, True)
        self._params[6] = per_demon("eta", eta, d, 0.0, INF, False)
        self._params[7] = per_demon("lam", lam, d, 0.0, 1.0, False)
        self.steps = 0

    alpha = ArrayField("_params", 5, "α per demon, shape (D,), read-only.")
    eta = ArrayField("_params", 6, "η per demon, shape (D,), read-only.")
    lam = ArrayField("_params", 7, "λ per demon, shape (D,), read-only.")
    e = state_row(2, "e, shape (D, n): the dutch trace of θ (α inside).")
    e_bar = state_row(3, "ē, shape (D, n): the accumulating trace (GQ(λ)'s e).")
    e_w = state_row(4, "e^w, shape (D, n): the dutch trace of w (αη inside).")

    def _step_numpy(self, x: NDArray, xb: NDArray, delta: NDArray) -> tuple[NDArray, NDArray]:
        """The reference step: the module docstring's equations as numpy expressions."""
        rho_t, r_tp1, z_tp1, gamma_tp1, gamma_t, alpha, eta, lam = self._params
        theta, w, e, e_bar, e_w, d_theta = self._state
        col = np.newaxis
        beta = alpha * eta
        delta[:] = (
            r_tp1 + (1.0 - gamma_tp1) * z_tp1 + gamma_tp1 * rowdot(theta, xb) - rowdot(theta, x)
        )
        c = gamma_t * lam * rho_t
        e_t = c[:, col] * e + (alpha * (1.0 - c * rowdot(e, x)))[:, col] * x
        e_bar_t = x + c[:, col] * e_bar
        e_w_t = c[:, col] * e_w + (beta * (1.0 - c * rowdot(e_w, x)))[:, col] * x
        old_change = rowdot(d_theta, x)  # (θ_t − θ_{t−1})ᵀ φ_t
        step = (
            delta[:, col] * e_t
            + old_change[:, col] * (e_t - alpha[:, col] * x)
            - (alpha * gamma_tp1 * (1.0 - lam) * rowdot(w, e_bar_t))[:, col] * xb
        )
        w += delta[:, col] * e_w_t - (beta * rowdot(w, x))[:, col] * x
        theta += step
        e[...], e_bar[...], e_w[...], d_theta[...] = e_t, e_bar_t, e_w_t, step
        return step, step
