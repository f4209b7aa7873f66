r"""GQ(λ) for a horde of D demons that share one feature vector per step.

Each :meth:`GQLambda.update` does one step of GQ(λ) (Maei & Sutton 2010, Algorithm 1; the
learner of the seed paper, Modayil et al., §II) for every demon d at once:

.. code-block:: text

    δ_t     = r_{t+1} + (1 − γ_{t+1}) z_{t+1} + γ_{t+1} θ_tᵀ φ̄_{t+1} − θ_tᵀ φ_t
    e_t     = φ_t + γ_t λ ρ_t e_{t−1}            (e_{−1} = 0)
    θ_{t+1} = θ_t + α [δ_t e_t − γ_{t+1} (1 − λ) (w_tᵀ e_t) φ̄_{t+1}]
    w_{t+1} = w_t + α η [δ_t e_t − (w_tᵀ φ_t) φ_t]

where φ_t = φ(s_t, a_t), φ̄_{t+1} = Σ_a π(a|s_{t+1}) φ(s_{t+1}, a), ρ_t = π(a_t|s_t) / b(a_t|s_t)
and γ_t is the γ passed to the *previous* update (0 before the first). ``theta`` θ is the seed
paper's w_d (Q^w(s,a) = wᵀφ(s,a)); ``w`` is Maei & Sutton's secondary weights; ``gamma`` is
their 1 − β. The curiosity reward of the seed's Eq. 1 is ``last_theta_change_norm(ord).sum()``.

Backends: ``"numba"`` (default, :mod:`horde.learners._gq_kernels`) and ``"numpy"``, the plain
reference, tested equal. The numba backend also takes these shortcuts, each tested equal to
the plain step: every λ = 0 with sparse φ_t, φ̄_{t+1} of few indices (8·(k_φ + k_φ̄) < n) steps
in O(k); every η = 0 with w ≡ 0 skips w (bit for bit); ``trace_groups`` share one trace
(:mod:`horde.learners._gq_grouped`); ``dtype=np.float32`` stores θ, w, e in float32 (sums in
float64); ``lazy=True`` keeps θ lazily, O(k·D) a step (:mod:`horde.learners._gq_lazy`).

**Divergence is transactional.** A demon diverges at a step when the step would make any
entry of its θ, w, e or its δ non-finite or beyond ``DIVERGENCE_LIMIT`` (1e300 in float64,
1e36 in float32). With ``on_divergence="raise"`` (default) :meth:`~GQLambda.update` then
raises :class:`FloatingPointError` naming the step and the first diverging demon, and changes
nothing. With ``"reset"`` the diverging demons are reset (θ = w = e = 0, γ_t = 0, δ NaN, Δθ
norms 0), :attr:`~GQLambda.last_reset` marks them and :attr:`~GQLambda.n_resets` counts them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.learners import _gq_kernels as gk
from horde.learners._gq_grouped import gq_step_grouped
from horde.learners._gq_kernels import gq_step
from horde.learners._gq_lazy import LAZY_SYNC_INTERVAL, UNSAFE, LazyState, lazy_predict
from horde.learners._gq_sequence import (
    checked_sequence,
    diverged_error,
    fused_updates,
    updates_one_by_one,
)
from horde.learners._gq_sparse import gq_step_sparse_lam0
from horde.learners._gq_state import GQState
from horde.learners.base import (
    EMPTY_IDX,
    EMPTY_VAL,
    INF,
    Features,
    Scalars,
    check_backend,
    check_sizes,
    kernel_features,
    linear_predict,
    raise_not_finite,
    raise_range,
    rowdot,
)
from horde.sparse import SparseFeatures

__all__ = ["DIVERGENCE_LIMIT", "GQLambda", "per_demon"]

DIVERGENCE_LIMIT = {"float64": 1e300, "float32": 1e36}
"""|θ|, |w|, |e| or |δ| beyond this (or non-finite) is divergence, per state dtype."""


def per_demon(
    name: str, x: ArrayLike, n: int, lo: float, hi: float, lo_open: bool
) -> NDArray[np.float64]:
    """A hyper-parameter given as a real scalar or an array of shape (n,), as a (n,) float64
    array in [lo, hi] (``(lo, hi]`` with ``lo_open``), finite; else a TypeError / ValueError."""
    if isinstance(x, bool) or not isinstance(x, int | float | np.number | np.ndarray | list):
        raise TypeError(f"{name} must be a real scalar or an array of shape ({n},); got {x!r}")
    arr = np.asarray(x)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be real; got dtype {arr.dtype}")
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    elif arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},); got shape {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    m, big = arr.min(), arr.max()  # NaN fails every comparison: two reductions check all
    if not ((m > lo if lo_open else m >= lo) and big <= hi and big < INF and m > -INF):
        raise_range(name, arr, lo, hi, lo_open)
    return arr


class GQLambda(GQState):
    """D GQ(λ) demons sharing one feature vector per step (equations in the module docstring).

    Args:
      n_demons: D > 0.
      n_features: n > 0.
      alpha: α > 0, the step size of θ; scalar or shape (D,).
      eta: η ≥ 0, the ratio of w's step size to θ's (w moves by α·η); scalar or (D,).
        η = 0 keeps w at its initial value (off-policy TD(λ) when w = 0).
      lam: λ ∈ [0, 1], the trace-decay rate; scalar or (D,).
      backend: ``"numba"`` (fused, default) or ``"numpy"`` (the plain reference).
      on_divergence: ``"raise"`` (default) or ``"reset"``; see the module docstring.
      dtype: ``numpy.float64`` (default) or ``numpy.float32``, the dtype of θ, w and e (sums
        in float64 either way; float32 predictions stay within 1e-4 of float64's on a
        nexting-like stream, ``tests/test_gq_groups.py``).
      trace_groups: None (a trace per demon) or (D,) int or str labels: demons with one label
        share one trace. They must have one λ (checked here) and receive the same ρ and γ at
        every update over a φ_t shared by all (checked at every update: a ValueError naming
        two demons). With ``"reset"``, a diverging demon keeps its group's trace; a group
        whose trace overflows is reset with all its demons.
      lazy: True keeps the weights lazily whenever a step is the lazy step's exact case (one
        binary sparse φ_t and φ̄_{t+1} shared by all, w ≡ 0). Needs ``trace_groups``, η = 0,
        the numba backend and float64 (else a ValueError). Reading ``theta`` synchronises;
        :meth:`predict` with a 1-D SparseFeatures and :meth:`get_state` do not.

    Attributes: ``theta``, ``w``, ``e`` ((D, n); with trace groups ``e`` is a read-only copy
    expanded from ``traces``, (G, n)); ``trace_groups`` (the labels, or None) and
    ``group_index`` (each demon's group); ``alpha``, ``eta``, ``lam`` ((D,), read-only);
    ``steps`` (updates since construction or :meth:`reset`; one that raised is not counted);
    ``last_reset`` ((D,) bool) and ``n_resets`` ((D,) int64).

    Assigning ``theta``, ``w`` or ``e`` copies into the learner's own arrays (any shape that
    broadcasts to (D, n)); in-place edits also work (the next update then re-reads the state
    for its divergence bounds). :meth:`settings` and :meth:`get_state` are plain data; a
    learner built with those settings and given the state continues bit for bit.
    """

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
        self.n_demons, self.n_features = d, n = check_sizes(n_demons, n_features)
        # Every per-demon row the kernels read or write, one argument for them (rows named in
        # horde.learners._gq_kernels): the parameters, the divergence check's guard and ‖Δθ‖.
        self._rows = np.zeros((gk.N_ROWS, d))
        self._params = self._rows[: gk.N_PARAMS]
        self._params[gk.ALPHA] = per_demon("alpha", alpha, d, 0.0, INF, True)
        self._params[gk.ETA] = per_demon("eta", eta, d, 0.0, INF, False)
        self._params[gk.LAM] = lam_ = per_demon("lam", lam, d, 0.0, 1.0, False)
        self.backend = check_backend(backend)
        if on_divergence not in ("raise", "reset"):
            raise ValueError(f"on_divergence must be 'raise' or 'reset'; got {on_divergence!r}")
        try:
            dtype_ = np.dtype(dtype)
        except TypeError:
            raise TypeError(
                f"dtype must be numpy.float64 or numpy.float32; got {dtype!r}"
            ) from None
        if dtype_.name not in DIVERGENCE_LIMIT:
            raise ValueError(f"dtype must be numpy.float64 or numpy.float32; got {dtype_.name}")
        self.on_divergence, self.dtype = on_divergence, dtype_
        self.divergence_limit = DIVERGENCE_LIMIT[dtype_.name]
        self._groups, self._leaders, self._group_labels = _trace_groups(trace_groups, lam_)
        if self._groups is None:  # θ, w, e in one (3, D, n) block: one kernel argument
            self._state = np.zeros((3, d, n), dtype=dtype_)
            self._theta, self._w, self._e = self._state
            self._traces = np.zeros((2, 0, n), dtype=dtype_)
        else:
            self._state = np.zeros((2, d, n), dtype=dtype_)
            self._theta, self._w = self._state
            self._e = np.zeros((0, n), dtype=dtype_)  # not used
            # ê_{t−1} of each group, and the kernel's scratch for ê_t
            self._traces = np.zeros((2, len(self._leaders), n), dtype=dtype_)
            self._leader_of = self._leaders[self._groups]
        self._lam_all_zero = not lam_.any()  # selects the O(k) sparse step
        self._eta_all_zero = not self._params[gk.ETA].any()  # then w never moves: skip it at 0
        self._sparse_lines_per_index = 8  # the λ = 0 sparse rule (0 forces it: benchmarks)
        self._gamma_t = self._params[gk.GAMMA_T]
        # (D, 4) view of rows ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}: one assignment for this call's 4
        self._call_params = self._params[: gk.GAMMA_TP1 + 1].T
        self._norms = self._rows[gk.NORM_ROWS :]  # ‖θ_{t+1} − θ_t‖_1, _2, _∞ of the last update
        self._scratch = np.zeros((6, max(n, d)))
        self._guard = self._rows[gk.GUARD_ROWS : gk.NORM_ROWS]  # the check's bounds and status
        self._last_reset = np.zeros(d, dtype=bool)
        self._n_resets = np.zeros(d, dtype=np.int64)
        if not isinstance(lazy, bool):
            raise TypeError(f"lazy must be a bool; got {type(lazy).__name__} {lazy!r}")
        self.lazy = lazy
        self._lazy = self._new_lazy() if lazy else None
        self._lazy_live = False  # the lazy state holds the truth; _theta, _traces[0] are stale
        self._reset_bookkeeping()

    def _new_lazy(self) -> LazyState:
        """The lazy weights' state for ``lazy=True`` (checked against the other settings)."""
        why = []
        if self._groups is None:
            why.append("trace_groups (got None)")
        if not self._eta_all_zero:
            why.append("eta = 0 for every demon")
        if self.backend != "numba":
            why.append(f"backend 'numba' (got {self.backend!r})")
        if self.dtype.name != "float64":
            why.append(f"dtype float64 (got {self.dtype.name})")
        if why:
            raise ValueError("lazy=True needs " + ", ".join(why))
        return LazyState(self.n_demons, self.n_features, len(self._leaders), LAZY_SYNC_INTERVAL)

    def _features(self, name: str, x: Features) -> Features:
        x = self._dense_or_sparse(name, x)
        if isinstance(x, np.ndarray) and self.backend != "numba":  # the kernel checks itself
            if not gk._finite(x if x.ndim == 2 else x.reshape(1, -1)):
                raise_not_finite(name, x)
        return x

    def update(
        self, phi: Features, rho: Scalars, r: Scalars, z: Scalars, gamma: Scalars, phi_bar: Features
    ) -> NDArray[np.float64]:
        """One GQ(λ) step for every demon; returns δ_t, shape (D,).

        Args:
          phi: φ_t = φ(s_t, a_t): shape (n,) shared by all demons, (D, n), or SparseFeatures.
          rho: ρ_t = π(a_t|s_t) / b(a_t|s_t) ≥ 0: scalar or (D,).
          r: r_{t+1}, finite: scalar or (D,).
          z: z_{t+1}, the outcome if the demon terminates at t+1, finite: scalar or (D,).
          gamma: γ_{t+1} ∈ [0, 1] (β_{t+1} = 1 − γ_{t+1}): scalar or (D,). It is kept as γ_t
            for the next update's trace decay.
          phi_bar: φ̄_{t+1} = Σ_a π(a|s_{t+1}) φ(s_{t+1}, a): like ``phi``.

        Raises:
          ValueError / TypeError: an argument has the wrong shape, type or range (nothing
            is changed).
          FloatingPointError: with ``on_divergence="raise"``, a demon diverged (module
            docstring); names the step and the first such demon; nothing is changed.
        """
        if (
            type(rho) is float
            and type(r) is float
            and type(z) is float
            and type(gamma) is float
            and 0.0 <= rho < INF
            and -INF < r < INF
            and -INF < z < INF
            and 0.0 <= gamma <= 1.0
        ):  # the common case, checked with plain comparisons (NaN fails them all)
            self._call_params[...] = (rho, r, z, gamma)
        else:
            self._call_scalars(rho, r, z, gamma)
            if self._groups is not None:
                self._check_promise()
        phi_t = self._features("phi", phi)
        phi_bar_tp1 = self._features("phi_bar", phi_bar)
        delta = np.empty(self.n_demons)
        if self.backend == "numba":
            bad = self._step_numba(phi_t, phi_bar_tp1, delta)
        else:
            x = phi_t.to_dense() if isinstance(phi_t, SparseFeatures) else phi_t
            xb = phi_bar_tp1.to_dense() if isinstance(phi_bar_tp1, SparseFeatures) else phi_bar_tp1
            # Overflow is reported as FloatingPointError, not as a RuntimeWarning.
            with np.errstate(over="ignore", invalid="ignore"):
                bad = self._step_numpy(x, xb, delta)
        if bad == gk.PHI_NOT_FINITE or bad == gk.PBAR_NOT_FINITE:
            which = bad == gk.PHI_NOT_FINITE
            raise_not_finite("phi" if which else "phi_bar", phi_t if which else phi_bar_tp1)  # type: ignore[arg-type]
        if bad == gk.BOUND_BROKEN:
            raise RuntimeError("GQ(λ) kernel: a row proven bounded overflowed (a bug; report it)")
        if bad >= 0 and self.on_divergence == "raise":
            raise diverged_error(self, bad)
        self.steps += 1
        if bad >= 0:
            np.equal(self._guard[gk.STATUS], gk.DIVERGED, out=self._last_reset)
            self._n_resets += self._last_reset
        elif self._last_reset.any():
            self._last_reset.fill(False)
        return delta

    def update_sequence(self, phi_idx: Any, inputs: Any, phi_bar_idx: Any, watch: Any) -> Any:
        """T updates, step t's binary sparse φ_t and φ̄_{t+1} (active indices ``phi_idx[t]``,
        ``phi_bar_idx[t]``, (T, k)) and ``inputs[t]`` = (ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}) shared
        by the demons: bit for bit the T calls of :meth:`update`, in one kernel call where
        :meth:`update` would take that kernel (:mod:`horde.learners._gq_sequence`). Returns δ
        (T, D) and θ_{t+1}[:, watch] (T, D, m); a divergence raises after the steps before it."""
        phi_idx, inputs, phi_bar_idx, watch = checked_sequence(
            phi_idx, inputs, phi_bar_idx, watch, self.n_features
        )
        fused = self.backend == "numba" and self.on_divergence == "raise"
        fused = fused and self._groups is None and self._lazy is None and not self._lam_all_zero
        run = fused_updates if fused else updates_one_by_one
        return run(self, phi_idx, inputs, phi_bar_idx, watch)

    def _check_promise(self) -> None:
        """Demons that share a trace must get the same ρ and γ (O(D), before any change)."""
        assert self._groups is not None
        for row, name in ((gk.RHO, "rho"), (gk.GAMMA_TP1, "gamma")):
            values = self._params[row]
            differ = values != values[self._leader_of]
            if differ.any():
                d = int(np.flatnonzero(differ)[0])
                first = int(self._leader_of[d])
                label = self._group_labels[self._groups[d]].item()
                raise ValueError(
                    f"trace_groups: demons {first} and {d} share trace group {label!r} but got"
                    f" {name} {float(values[first])!r} and {float(values[d])!r}; demons that share"
                    " a trace must receive identical rho and gamma at every step (nothing was"
                    " changed)"
                )

    def _mode(self) -> int:
        """The kernels' mode bits that do not depend on the features."""
        mode = 0 if self._sums_known else gk.SUMS_UNKNOWN
        if self.on_divergence == "reset":
            mode |= gk.RESET_DIVERGED
        if self._eta_all_zero:
            if not self._w_zero:
                self._w_zero = not self._w.any()  # one read after w was handed out
            if self._w_zero:
                mode |= gk.SKIP_W
        return mode

    def _step_numba(self, phi_t: Features, phi_bar_tp1: Features, delta: NDArray) -> int:
        phi, phi_idx, pbar, pbar_idx, feature_mode = kernel_features(phi_t, phi_bar_tp1)
        mode = feature_mode | self._mode()
        if (
            self._lazy is not None
            and mode & gk.SKIP_W
            and feature_mode == gk.PHI_SPARSE | gk.PBAR_SPARSE  # both binary
            and phi_t.ndim == 1
            and phi_bar_tp1.ndim == 1
            and _unique(phi_idx[0])
            and self._step_lazy(phi_idx[0], pbar_idx[0], delta) != UNSAFE
        ):
            return -1
        self._sync_lazy()
        mode = feature_mode | self._mode()  # the sync may have changed SUMS_UNKNOWN
        state, scratch, rows, limit = self._state, self._scratch, self._rows, self.divergence_limit
        commit = self.on_divergence == "reset"  # then the step writes, whatever the outcome
        if self._groups is not None:
            if phi_t.ndim != 1:
                raise ValueError(
                    "with trace_groups, phi must be shared by all demons (shape"
                    f" ({self.n_features},) or 1-D SparseFeatures); got one row per demon"
                )
            traces, groups, leaders = self._traces, self._groups, self._leaders
            features = (phi, phi_idx, pbar, pbar_idx, mode, scratch, rows, limit, delta)
            bad = int(gq_step_grouped(state, traces, groups, leaders, *features))
        # The O(k) λ = 0 step beats the dense one only while its scattered reads (a cache
        # line of 8 doubles per active index) are fewer than a row's lines (make bench).
        elif (
            feature_mode & gk.PHI_SPARSE
            and feature_mode & gk.PBAR_SPARSE
            and self._lam_all_zero
            and self._sparse_lines_per_index * (phi_idx.shape[1] + pbar_idx.shape[1])
            < self.n_features
        ):
            support = self._e_support
            if support is None:
                support = EMPTY_IDX
            else:
                mode |= gk.E_SUPPORT_KNOWN
            bad = int(
                gq_step_sparse_lam0(
                    state, phi, phi_idx, pbar, pbar_idx, mode, support, scratch, rows, limit, delta
                )
            )
            if bad < 0 or commit:
                self._e_support = phi_idx.copy()  # the caller may reuse its index buffer
        else:
            bad = int(
                gq_step(state, phi, phi_idx, pbar, pbar_idx, mode, scratch, rows, limit, delta)
            )
            if bad < 0 or commit:
                self._e_support = None
        if bad < 0 or commit:
            self._sums_known = True
        return bad

    def _step_lazy(self, phi_idx: NDArray, pbar_idx: NDArray, delta: NDArray) -> int:
        """The lazy step (:mod:`._gq_lazy`); UNSAFE means: take the dense step instead."""
        lazy, groups = self._lazy, self._groups
        assert lazy is not None and groups is not None
        if not self._lazy_live:
            lazy.load(self._theta, self._traces[0], self._params[gk.ALPHA], groups)
            self._lazy_live = True
        return lazy.step(
            self._params, groups, self._leaders, phi_idx, pbar_idx, self.divergence_limit,
            self._norms, delta,
        )  # fmt: skip

    def _step_numpy(self, x: NDArray, xb: NDArray, delta: NDArray) -> int:
        """The reference step: the equations as numpy array expressions."""
        p = self._params
        rho_t, r_tp1, z_tp1, gamma_tp1 = p[gk.RHO], p[gk.R], p[gk.Z], p[gk.GAMMA_TP1]
        grouped = self._groups is not None
        if grouped and x.ndim != 1:
            raise ValueError("with trace_groups, phi must be shared by all demons")
        theta, w = self._theta, self._w
        e = self._traces[0][self._groups] if grouped else self._e
        alpha, eta, lam = self.alpha, self.eta, self.lam
        col = np.newaxis
        e_t = x + (self._gamma_t * lam * rho_t)[:, col] * e
        delta[:] = (
            r_tp1 + (1.0 - gamma_tp1) * z_tp1 + gamma_tp1 * rowdot(theta, xb) - rowdot(theta, x)
        )
        w_e = rowdot(w, e_t)
        w_phi = rowdot(w, x)
        d_theta = alpha[:, col] * (
            delta[:, col] * e_t - (gamma_tp1 * (1.0 - lam) * w_e)[:, col] * xb
        )
        new_w = w + (alpha * eta)[:, col] * (delta[:, col] * e_t - w_phi[:, col] * x)
        new_theta = theta + d_theta
        new_e = e_t.astype(self.dtype)
        ok = (np.abs(delta) <= self.divergence_limit) & (np.abs(w_e) <= self.divergence_limit)
        return self._commit_numpy(ok, new_theta, new_w, new_e, d_theta, gamma_tp1, delta)[0]

    def _commit_numpy(
        self, ok: NDArray, new_theta: NDArray, new_w: NDArray, new_e: NDArray,
        d_theta: NDArray, gamma_tp1: NDArray, delta: NDArray,
    ) -> tuple[int, NDArray]:  # fmt: skip
        """The reference step's transactional end, shared with the bounded-trace learners:
        a demon whose δ, wᵀe (``ok`` so far, left as it is) or new θ, w or e is beyond the
        divergence limit raises (nothing changed) or is reset; the others take their new θ, w
        and e, the norms of Δθ and γ_{t+1}. Returns the first bad demon (or −1) and every
        demon's verdict over all the checks."""
        theta, w, e = self._theta, self._w, self._e
        grouped, col = self._groups is not None, np.newaxis
        limit = self.divergence_limit
        for new in (new_theta, new_w, new_e):
            ok = ok & (np.abs(new) <= limit).all(axis=1)
        if not ok.all():
            self._guard[gk.STATUS] = np.where(ok, 0.0, gk.DIVERGED)
            if self.on_divergence == "raise":
                return int(np.flatnonzero(~ok)[0]), ok
        bad = ~ok
        keep = ok[:, col]
        theta[...] = np.where(keep, new_theta, 0.0)
        w[...] = np.where(keep, new_w, 0.0)
        if grouped:  # a group's trace restarts only when the trace itself diverged
            trace_ok = (np.abs(new_e) <= limit).all(axis=1)
            leaders = self._leaders
            self._traces[0] = np.where(trace_ok[leaders, col], new_e[leaders], 0.0)
            bad_gamma = ~trace_ok
        else:
            e[...] = np.where(keep, new_e, 0.0)
            bad_gamma = bad
        d_theta = np.where(keep, d_theta, 0.0)
        self._norms[0] = np.abs(d_theta).sum(axis=1)
        self._norms[1] = np.sqrt((d_theta * d_theta).sum(axis=1))
        self._norms[2] = np.abs(d_theta).max(axis=1)
        self._gamma_t[:] = np.where(bad_gamma, 0.0, gamma_tp1)
        delta[bad] = np.nan
        return (int(np.flatnonzero(bad)[0]) if bad.any() else -1), ok

    def predict(self, phi: Features) -> NDArray[np.float64]:
        """θᵀφ per demon, shape (D,); phi is (n,), (D, n) or SparseFeatures."""
        x = self._features("phi", phi)
        if self._lazy_live and isinstance(x, SparseFeatures) and x.ndim == 1:
            assert self._lazy is not None and self._groups is not None
            out = np.empty(self.n_demons)
            val = x.values if x.values is not None else EMPTY_VAL[0]
            lazy, alpha, has_val = self._lazy, self._params[gk.ALPHA], x.values is not None
            lazy_predict(
                lazy.theta_t,
                lazy.u,
                lazy.run_sum,
                alpha,
                self._groups,
                x.indices,
                val,
                has_val,
                out,
            )
            return out
        self._sync_lazy()
        # update's kernel checks finiteness inside its pass; predict has no kernel, so check here
        if isinstance(x, np.ndarray) and not gk._finite(x if x.ndim == 2 else x.reshape(1, -1)):
            raise_not_finite("phi", x)
        return linear_predict(self._theta, x)


def _trace_groups(
    labels: ArrayLike | None, lam: NDArray[np.float64]
) -> tuple[NDArray[np.int64] | None, NDArray[np.int64], NDArray]:
    """(group of each demon, first demon of each group, sorted labels) from the labels."""
    if labels is None:
        return None, np.zeros(0, dtype=np.int64), np.zeros(0)
    arr = np.asarray(labels)
    if arr.shape != lam.shape:
        raise ValueError(f"trace_groups must have shape {lam.shape}; got shape {arr.shape}")
    if arr.dtype.kind not in "iuUS":
        raise TypeError(f"trace_groups must hold int or str labels; got dtype {arr.dtype}")
    uniq, leaders, groups = np.unique(arr, return_index=True, return_inverse=True)
    groups = np.ascontiguousarray(groups.reshape(-1), dtype=np.int64)
    leaders = np.ascontiguousarray(leaders, dtype=np.int64)
    differ = lam != lam[leaders[groups]]
    if differ.any():
        d = int(np.flatnonzero(differ)[0])
        first = int(leaders[groups[d]])
        raise ValueError(
            f"trace_groups: demons {first} and {d} share trace group {uniq[groups[d]].item()!r}"
            f" but have lam {float(lam[first])!r} and {float(lam[d])!r}; demons that share a"
            " trace need one λ"
        )
    return groups, leaders, uniq


def _unique(idx: NDArray) -> bool:
    """Whether the indices hold no repeats (then φ is binary: the lazy step's case)."""
    if idx.shape[0] < 2 or (idx[1:] > idx[:-1]).all():
        return True
    s = np.sort(idx)
    return bool((s[1:] != s[:-1]).all())
