r"""Off-policy learners whose traces stay bounded: gradient tree backup and gradient Retrace.

GQ(λ)'s trace e_t = φ_t + γ_t λ ρ_t e_{t−1} multiplies ρ_t = π(a_t|s_t) / b(a_t|s_t) into
every step; under a nearly deterministic behaviour ρ_t reaches 100 or more and the trace's
variance grows without bound (issue 19). These learners cut each step's trace by κ_t ≤ λ
instead (Touati, Bacon, Precup & Vincent 2018, "Convergent Tree Backup and Retrace with
Function Approximation", ICML: the gradient form they derive from a convex-concave
saddle point, with their λκ written κ_t):

- :class:`TreeBackupGQ`, GTB(λ) (tree backup, Precup, Sutton & Singh 2000):
  κ_t = λ π(a_t|s_t);
- :class:`RetraceGQ`, gradient Retrace (Retrace, Munos, Stepleton, Harutyunyan & Bellemare
  2016): κ_t = λ min(1, ρ_t).

For every demon d, with φ_t, φ̄_{t+1}, ρ_t and γ_t as in :mod:`horde.learners.gq`:

.. code-block:: text

    δ_t     = r_{t+1} + (1 − γ_{t+1}) z_{t+1} + γ_{t+1} θ_tᵀ φ̄_{t+1} − θ_tᵀ φ_t
    e_t     = φ_t + γ_t κ_t e_{t−1}                       (e_{−1} = 0)
    θ_{t+1} = θ_t + α [δ_t e_t − γ_{t+1} (w_tᵀ e_t) (φ̄_{t+1} − κ_{t+1} φ_{t+1})]
    w_{t+1} = w_t + α η [δ_t e_t − (w_tᵀ φ_t) φ_t]

(GQ(λ)'s θ-correction γ_{t+1} (1 − λ) (w_tᵀe_t) φ̄_{t+1} is the expectation under b of
γ_{t+1} (w_tᵀe_t)(φ̄_{t+1} − λ ρ_{t+1} φ_{t+1}); with κ in ρ's place the expectation needs b(·|s),
so the correction is applied sampled.) The sampled correction needs φ_{t+1} and κ_{t+1},
known only at the next update. So :meth:`update` t applies α [δ_t e_t − γ_{t+1}(w_tᵀe_t)
φ̄_{t+1}] and keeps the per-demon scalar p_t = α γ_{t+1} (w_tᵀe_t) (``pending``); update t+1
first adds p_t κ_{t+1} φ_{t+1} to θ, then forms δ_{t+1}, so every δ uses Touati et al.'s θ.
Between updates ``theta`` (and :meth:`predict`) is Touati et al.'s θ_{t+1} without that
part, which waits for a_{t+1}. ``pending`` is part of the state (:meth:`get_state`).

**Limiting cases** (tested). With η = 0 and w ≡ 0, p ≡ 0 and the step is GQ(λ)'s with κ_t/λ in
place of ρ_t (π(a_t|s_t), or min(1, ρ_t)): the numba backend then takes GQLambda's own
kernels and fast paths (trace groups, sparse λ = 0, lazy), bit for bit GQLambda(η = 0) given
that ratio. With λ = 0, κ ≡ 0: GQ(0) with the same η. The numba kernel for the rest is
:mod:`horde.learners._bounded_kernels`; ``backend="numpy"`` is the plain reference.

Divergence is transactional, as GQLambda's (θ, w, e, δ, or p beyond ``DIVERGENCE_LIMIT``);
a reset demon's p is 0. ``trace_groups`` (Horde's ``share_traces=True``) need η = 0 and
w ≡ 0: a shared trace with a per-demon gradient correction has no kernel here (ValueError).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde._state import FlatState
from horde.learners import _gq_kernels as gk
from horde.learners._bounded_kernels import bounded_step
from horde.learners._gq_sequence import checked_sequence, diverged_error, updates_one_by_one
from horde.learners.base import Features, Scalars, kernel_features, raise_not_finite, rowdot
from horde.learners.gq import GQLambda
from horde.sparse import SparseFeatures

__all__ = ["RetraceGQ", "TreeBackupGQ"]


class _BoundedTraceGQ(GQLambda):
    """GQLambda's contract with the trace cut by κ_t ≤ λ (module docstring); the subclass
    gives κ_t / λ (:meth:`_trace_ratio`)."""

    #: whether :meth:`update` needs ``pi`` = π(a_t|s_t) (:class:`horde.Horde` passes it)
    needs_target_probability: ClassVar[bool] = False
    _what: ClassVar[str] = ""

    def __init__(
        self,
        n_demons: int,
        n_features: int,
        alpha: ArrayLike,
        eta: ArrayLike,
        lam: ArrayLike,
        backend: str = "numba",
        on_divergence: str = "raise",
        dtype: type | np.dtype = np.float64,
        trace_groups: ArrayLike | None = None,
        lazy: bool = False,
    ) -> None:
        super().__init__(
            n_demons, n_features, alpha, eta, lam, backend, on_divergence, dtype, trace_groups,
            lazy,
        )  # fmt: skip
        if self._groups is not None and not self._eta_all_zero:
            raise ValueError(
                f"trace_groups need eta = 0 for every demon in {type(self).__name__} (a shared"
                " trace with a gradient correction has no kernel); got eta > 0 at demon"
                f" {int(np.flatnonzero(self._params[gk.ETA])[0])}"
            )
        self._pending = np.zeros(self.n_demons)  # p_{t−1} = α γ_t (w_{t−1}ᵀ e_{t−1})
        self._pending_live = False  # whether any p is non-zero

    @property
    def pending(self) -> NDArray[np.float64]:
        """(D,) read-only: p_t = α γ_{t+1} (w_tᵀe_t), whose p_t κ_{t+1} φ_{t+1} part of θ's
        correction the next update applies (module docstring)."""
        out = self._pending.copy()
        out.flags.writeable = False
        return out

    def _trace_ratio(self, pi: Scalars | None) -> None:
        """Write κ_t / λ into the ρ row of ``_params`` (ρ_t is there, checked)."""
        raise NotImplementedError

    def _needs_correction(self) -> bool:
        """Whether the gradient correction can be non-zero (else the step is GQ(λ)'s)."""
        if not self._eta_all_zero or self._pending_live:
            return True
        if not self._w_zero:
            self._w_zero = not self._w.any()
        return not self._w_zero

    def update(
        self,
        phi: Features,
        rho: Scalars,
        r: Scalars,
        z: Scalars,
        gamma: Scalars,
        phi_bar: Features,
        *,
        pi: Scalars | None = None,
    ) -> NDArray[np.float64]:
        """One step for every demon; returns δ_t, shape (D,).

        Arguments as :meth:`horde.learners.GQLambda.update`, and ``pi``: π(a_t|s_t) ∈ [0, 1],
        scalar or (D,) (:class:`TreeBackupGQ` needs it; :class:`RetraceGQ` ignores it).
        Errors as GQLambda's; a bad argument or a divergence with ``"raise"`` changes nothing.
        """
        self._call_scalars(rho, r, z, gamma)
        self._trace_ratio(pi)
        if self._groups is not None:
            self._check_promise()
        phi_t = self._features("phi", phi)
        phi_bar_tp1 = self._features("phi_bar", phi_bar)
        correct = self._needs_correction()
        if correct and self._groups is not None:
            raise ValueError(
                f"trace_groups in {type(self).__name__} need w ≡ 0 and eta = 0 (w was set"
                " non-zero); nothing was changed"
            )
        delta = np.empty(self.n_demons)
        if self.backend == "numba":
            step = self._step_bounded if correct else self._step_numba
            bad = step(phi_t, phi_bar_tp1, delta)
        else:
            x = phi_t.to_dense() if isinstance(phi_t, SparseFeatures) else phi_t
            xb = phi_bar_tp1.to_dense() if isinstance(phi_bar_tp1, SparseFeatures) else phi_bar_tp1
            with np.errstate(over="ignore", invalid="ignore"):
                bad = self._step_numpy(x, xb, delta)
        if bad == gk.PHI_NOT_FINITE or bad == gk.PBAR_NOT_FINITE:
            which = bad == gk.PHI_NOT_FINITE
            raise_not_finite("phi" if which else "phi_bar", phi_t if which else phi_bar_tp1)  # type: ignore[arg-type]
        if bad == gk.BOUND_BROKEN:
            raise RuntimeError(f"{self._what} kernel: a row proven bounded overflowed (a bug)")
        if bad >= 0 and self.on_divergence == "raise":
            raise FloatingPointError(str(diverged_error(self, bad)).replace("GQ(λ)", self._what))
        self.steps += 1
        if bad >= 0:
            np.equal(self._guard[gk.STATUS], gk.DIVERGED, out=self._last_reset)
            self._n_resets += self._last_reset
        elif self._last_reset.any():
            self._last_reset.fill(False)
        return delta

    def update_sequence(self, phi_idx: Any, inputs: Any, phi_bar_idx: Any, watch: Any) -> Any:
        """GQLambda's :meth:`~horde.learners.GQLambda.update_sequence`, as T calls of
        :meth:`update` (no ``pi``: :class:`TreeBackupGQ` raises its ValueError)."""
        args = checked_sequence(phi_idx, inputs, phi_bar_idx, watch, self.n_features)
        return updates_one_by_one(self, *args)

    def _step_bounded(self, phi_t: Features, phi_bar_tp1: Features, delta: NDArray) -> int:
        """The numba step with the gradient correction (:mod:`._bounded_kernels`)."""
        phi, phi_idx, pbar, pbar_idx, mode = kernel_features(phi_t, phi_bar_tp1)
        if not self._sums_known:
            mode |= gk.SUMS_UNKNOWN
        commit = self.on_divergence == "reset"
        if commit:
            mode |= gk.RESET_DIVERGED
        bad = int(
            bounded_step(
                self._state, phi, phi_idx, pbar, pbar_idx, mode, self._scratch, self._rows,
                self._pending, self.divergence_limit, delta,
            )
        )  # fmt: skip
        if bad < 0 or commit:
            self._sums_known = True
            self._e_support = None
            self._pending_live = bool(self._pending.any())
        return bad

    def _step_numpy(self, x: NDArray, xb: NDArray, delta: NDArray) -> int:
        """The reference step: the module docstring's equations as numpy array expressions."""
        p, col = self._params, np.newaxis
        ratio, r_tp1, z_tp1, gamma_tp1 = p[gk.RHO], p[gk.R], p[gk.Z], p[gk.GAMMA_TP1]
        grouped = self._groups is not None
        if grouped and x.ndim != 1:
            raise ValueError("with trace_groups, phi must be shared by all demons")
        theta, w = self._theta, self._w
        e = self._traces[0][self._groups] if grouped else self._e
        alpha, eta, lam = self.alpha, self.eta, self.lam
        e_t = x + (self._gamma_t * lam * ratio)[:, col] * e
        pk = self._pending * (lam * ratio)  # p_{t−1} κ_t
        theta_pre = theta + pk[:, col] * x  # Touati et al.'s θ_t
        delta[:] = (
            r_tp1
            + (1.0 - gamma_tp1) * z_tp1
            + gamma_tp1 * rowdot(theta_pre, xb)
            - rowdot(theta_pre, x)
        )
        w_e = rowdot(w, e_t)
        w_phi = rowdot(w, x)
        p_new = alpha * gamma_tp1 * w_e
        d_theta = pk[:, col] * x + ((alpha * delta)[:, col] * e_t - p_new[:, col] * xb)
        ae = alpha * eta
        new_w = w + ((ae * delta)[:, col] * e_t - (ae * w_phi)[:, col] * x)
        new_theta = theta + d_theta
        new_e = e_t.astype(self.dtype)
        limit = self.divergence_limit
        ok = (np.abs(delta) <= limit) & (np.abs(w_e) <= limit) & (np.abs(p_new) <= limit)
        first_bad, ok = self._commit_numpy(ok, new_theta, new_w, new_e, d_theta, gamma_tp1, delta)
        if ok.all() or self.on_divergence != "raise":  # committed (``ok`` holds every check)
            self._pending[:] = np.where(ok, p_new, 0.0)
            self._pending_live = bool(self._pending.any())
            self._sums_known = False
        return first_bad

    def reset(self) -> None:
        """GQLambda's reset, and p = 0."""
        super().reset()
        self._pending.fill(0.0)
        self._pending_live = False

    def get_state(self) -> FlatState:
        """GQLambda's state and ``pending``, p_t (D,) float64 (module docstring)."""
        return super().get_state() | {"pending": self._pending.copy()}

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Load what :meth:`get_state` returned (checked before anything is written)."""
        if "pending" not in state:
            raise ValueError(f"state must have the key 'pending'; got {sorted(state)}")
        pending = np.asarray(state["pending"])
        if pending.shape != (self.n_demons,) or pending.dtype != np.float64:
            raise ValueError(
                f"state['pending'] must have shape ({self.n_demons},) and dtype float64; got"
                f" {pending.dtype} of shape {pending.shape}"
            )
        if not (np.abs(pending) <= self.divergence_limit).all():
            raise ValueError(f"state['pending'] must be finite, within ±{self.divergence_limit:g}")
        if self._groups is not None and pending.any():
            raise ValueError("state['pending'] must be 0 with trace_groups")
        super().set_state({k: v for k, v in state.items() if k != "pending"})
        self._pending[:] = pending
        self._pending_live = bool(pending.any())


class TreeBackupGQ(_BoundedTraceGQ):
    """GTB(λ): κ_t = λ π(a_t|s_t) (module docstring); :meth:`update` needs ``pi``.

    Constructor arguments, attributes and state as :class:`~horde.learners.GQLambda`'s,
    and ``pending`` (D,), p_t of the module docstring.
    """

    needs_target_probability: ClassVar[bool] = True
    _what: ClassVar[str] = "GTB(λ)"

    def _trace_ratio(self, pi: Scalars | None) -> None:
        if pi is None:
            raise ValueError(
                "TreeBackupGQ.update needs pi=π(a_t|s_t), the target policy's probability of"
                " the action taken (scalar or shape (n_demons,), in [0, 1]); got none"
            )
        self._scalars(gk.RHO, "pi", pi, 0.0, 1.0)


class RetraceGQ(_BoundedTraceGQ):
    """Gradient Retrace: κ_t = λ min(1, ρ_t) (module docstring); ``pi`` is not needed.

    Constructor arguments, attributes and state as :class:`~horde.learners.GQLambda`'s,
    and ``pending`` (D,), p_t of the module docstring.
    """

    _what: ClassVar[str] = "gradient Retrace(λ)"

    def _trace_ratio(self, pi: Scalars | None) -> None:
        row = self._params[gk.RHO]
        np.minimum(row, 1.0, out=row)
