r"""True online GQ(λ) for a horde of D demons that share one feature vector per step.

True online GTD(λ) (van Hasselt, Mahmood & Sutton, UAI 2014, "Off-policy TD(λ) with a true
online equivalence"; the true online method of van Seijen, Mahmood, Pilarski, Machado & Sutton,
JMLR 2016) written for action values in the GQ(λ) convention of :mod:`horde.learners.gq`. Each
call to :meth:`TrueOnlineGQLambda.update` does, for every demon d at once:

.. code-block:: text

    δ_t       = r_{t+1} + (1 − γ_{t+1}) z_{t+1} + γ_{t+1} θ_tᵀ φ̄_{t+1} − θ_tᵀ φ_t
    c_t       = γ_t λ ρ_t                                         (c_0 = 0)
    e_t       = c_t e_{t−1} + α (1 − c_t e_{t−1}ᵀ φ_t) φ_t           dutch trace of θ
    ē_t       = φ_t + c_t ē_{t−1}                                   GQ(λ)'s accumulating trace
    e^w_t     = c_t e^w_{t−1} + αη (1 − c_t (e^w_{t−1})ᵀ φ_t) φ_t   dutch trace of w
    θ_{t+1}   = θ_t + δ_t e_t + (e_t − α φ_t) (θ_t − θ_{t−1})ᵀ φ_t
                − α γ_{t+1} (1 − λ) (w_tᵀ ē_t) φ̄_{t+1}
    w_{t+1}   = w_t + δ_t e^w_t − αη (w_tᵀ φ_t) φ_t

with φ_t = φ(s_t, a_t), φ̄_{t+1} = Σ_a π(a|s_{t+1}) φ(s_{t+1}, a), ρ_t = π(a_t|s_t) / b(a_t|s_t),
γ_t the γ of the *previous* update (0 before the first) and θ_{−1} = θ_0, exactly as in
:class:`~horde.learners.GQLambda` (same arguments, same meaning).

Where the action-value form differs from the paper's state-value one: for state values the
λ-return carries ρ_t of the current action in front, so the paper's traces are
e_t = ρ_t [γ_t λ e_{t−1} + α (1 − ρ_t γ_t λ e_{t−1}ᵀφ_t) φ_t] and its θ update has α ρ_t φ_t. For
action values the current action needs no correction (φ_t is already φ(s_t, a_t)) and ρ_t
weighs only the continuation, so ρ moves into c_t and out of the front, as in GQ(λ)'s
e_t = φ_t + γ_t λ ρ_t e_{t−1}.

The forward view (why it is "true online")
    For h ≥ 1 let the interim λ-return at horizon h be

    .. code-block:: text

        G^h_k     = r_{k+1} + (1 − γ_{k+1}) z_{k+1} + γ_{k+1} θ_kᵀ φ̄_{k+1}
                    + c_{k+1} (G^h_{k+1} − θ_kᵀ φ_{k+1})                  (k < h − 1)
        G^h_{h−1} = r_h + (1 − γ_h) z_h + γ_h θ_{h−1}ᵀ φ̄_h

    (the off-line return GQ(λ) estimates, truncated at h and bootstrapping from the weights of
    its own time), and run the forward view θ^h_{k+1} = θ^h_k + α (G^h_k − θ^hᵀ_k φ_k) φ_k for
    k = 0 … h − 1 from θ^h_0 = θ_0. With η = 0 and w = 0 (or λ = 1, where the correction term
    vanishes), θ_h = θ^h_h at every h, for any α: the online weights are those of the forward
    view, and the online bias of accumulating traces (which grows with α) is gone. w has its
    own forward view: w_h is the least-mean-squares forward view, step αη, of the regression
    of Σ_{j≥k} (Π_{i=k+1..j} c_i) δ_j on φ_k, truncated at h — the target whose off-line sum is
    GQ(λ)'s Σ_t δ_t ē_t. Both equivalences are checked numerically in the tests.

Limiting cases: λ = 0 gives e_t = α φ_t, ē_t = φ_t, e^w_t = αη φ_t and the update is GQ(0)
(linear TDC) exactly; ρ ≡ 1 and η = 0 give true online TD(λ) (van Seijen et al. 2016, Alg. 1)
for action values.

Symbols, here / the seed paper (Modayil et al.) / van Hasselt, Mahmood & Sutton (2014):

==============  =====================================  ======================================
here            seed paper                             van Hasselt et al. 2014
==============  =====================================  ======================================
``theta``  θ    w_d, the answer: Q^w(s,a) = wᵀφ(s,a)   θ
``w``      w    —                                      h (secondary weights)
``e``      e    —                                      e (the dutch trace, α inside)
``e_bar``  ē    —                                      e^∇ (accumulating trace)
``e_w``    e^w  —                                      e^h (dutch trace of h, β inside)
``theta_change``  —                                    θ_{t+1} − θ_t of the last update
``gamma``  γ    γ, continuation probability            γ
``rho``    ρ    —                                      ρ (in c_t here; see above)
``lam``    λ    —                                      λ
``alpha``  α    —                                      α
``eta``    η    —                                      β = α η
``phi``    φ_t  φ(s, a)                                φ_t
``phi_bar``     —                                      φ_{t+1} (state values)
==============  =====================================  ======================================

The curiosity reward of the seed's Eq. 1, r_c = Σ_d ‖θ_{d,t+1} − θ_{d,t}‖, is
``learner.last_theta_change_norm(ord).sum()``, as for GQ(λ).

Two backends compute the same step: ``"numba"`` (default) fuses it into two passes per demon
row (:mod:`horde.learners._true_online_kernels`); ``"numpy"`` is the plain reference, written
like the equations and tested equal to the fused one.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.learners._arguments import (
    rowdot,
)
from horde.learners._true_online_kernels import true_online_step
from horde.learners.base import (
    ArrayField,
    LinearLearnerBase,
)

__all__ = ["TrueOnlineGQLambda"]

_E, _E_BAR, _E_W = 2, 3, 4  # state rows besides θ, w and Δθ (0, 1, 5)


class TrueOnlineGQLambda(LinearLearnerBase):
    """D true online GQ(λ) demons sharing one feature vector per step (equations in the
    module docstring).

    Args:
      n_demons: D > 0.
      n_features: n > 0.
      alpha: α > 0, the step size of θ; scalar or shape (D,).
      eta: η ≥ 0, the ratio of w's step size to θ's (w moves by α·η); scalar or (D,).
      lam: λ ∈ [0, 1]; scalar or (D,).
      backend: ``"numba"`` (fused, default) or ``"numpy"`` (the plain reference).

    Attributes:
      theta: (D, n), θ, each demon's answer weights.
      w: (D, n), the secondary weights.
      e: (D, n), the dutch trace e_t of θ (α inside).
      e_bar: (D, n), the accumulating trace ē_t (GQ(λ)'s e).
      e_w: (D, n), the dutch trace e^w_t of w (αη inside).
      theta_change: (D, n), θ_{t+1} − θ_t of the last update (read-only; zeros after reset).
      alpha, eta, lam: (D,) arrays, read-only.
      steps: number of updates since construction or :meth:`reset`.

    Assigning ``theta``, ``w``, ``e``, ``e_bar`` or ``e_w`` copies into the learner's own
    arrays (any shape that broadcasts to (D, n)). Assigning ``theta`` also zeroes
    ``theta_change``: the next step's correction (θ_t − θ_{t−1})ᵀφ_t then starts afresh, as at
    t = 0.

    Checkpoints: :meth:`settings` (the constructor's arguments) and :meth:`get_state` (every
    state row above, γ_t, the last ‖Δθ‖ norms and ``steps``) are plain data; a learner built
    with those settings and given the state with :meth:`set_state` continues bit for bit
    (:mod:`horde.checkpoint` writes and reads them).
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
        alpha_, eta_, lam_ = self._set_sizes(n_demons, n_features, alpha, eta, lam)
        # parameter rows ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}, γ_t, α, η, λ (the kernel's one argument)
        self._allocate(backend, 6, 8)
        self._params[5], self._params[6], self._params[7] = alpha_, eta_, lam_
        self.steps = 0

    # --- hyper-parameters and state ---------------------------------------------------------
    alpha = ArrayField("_params", 5, "α per demon, shape (D,), read-only.")
    eta = ArrayField("_params", 6, "η per demon, shape (D,), read-only.")
    lam = ArrayField("_params", 7, "λ per demon, shape (D,), read-only.")
    e = ArrayField(
        "_state",
        _E,
        "e, shape (D, n): the dutch trace of θ of the last update (α inside).",
        view=False,
        settable=True,
    )
    e_bar = ArrayField(
        "_state",
        _E_BAR,
        "ē, shape (D, n): the accumulating trace of the last update (GQ(λ)'s e).",
        view=False,
        settable=True,
    )
    e_w = ArrayField(
        "_state",
        _E_W,
        "e^w, shape (D, n): the dutch trace of w of the last update (αη inside).",
        view=False,
        settable=True,
    )

    def reset(self) -> None:
        """Zero every weight and trace, the stored γ_t and the last Δθ; ``steps`` to 0."""
        self._reset_common()

    # --- the step ----------------------------------------------------------------------------
    def _step_numpy(self, x: NDArray, xb: NDArray, delta: NDArray) -> int:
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
        return self._numpy_outcome(step, delta)
