r"""GQ(λ) for a horde of D demons that share one feature vector per step.

Each call to :meth:`GQLambda.update` does one step of GQ(λ) (Maei & Sutton 2010, Algorithm 1;
the learner of the seed paper, Modayil et al., §II) for every demon d at once:

.. code-block:: text

    δ_t     = r_{t+1} + (1 − γ_{t+1}) z_{t+1} + γ_{t+1} θ_tᵀ φ̄_{t+1} − θ_tᵀ φ_t
    e_t     = φ_t + γ_t λ ρ_t e_{t−1}            (e_{−1} = 0)
    θ_{t+1} = θ_t + α [δ_t e_t − γ_{t+1} (1 − λ) (w_tᵀ e_t) φ̄_{t+1}]
    w_{t+1} = w_t + α η [δ_t e_t − (w_tᵀ φ_t) φ_t]

where φ_t = φ(s_t, a_t), φ̄_{t+1} = Σ_a π(a|s_{t+1}) φ(s_{t+1}, a) and
ρ_t = π(a_t|s_t) / b(a_t|s_t). γ_t is the γ passed to the *previous* update (0 before the
first), so the caller passes each γ once, when it is γ_{t+1}. Old weights are used
throughout: θ_t in δ_t, w_t in both the θ and the w update.

Symbols, in this module / the seed paper (Modayil et al.) / Maei & Sutton (2010):

==============  =====================================  ======================================
here            seed paper                             Maei & Sutton 2010
==============  =====================================  ======================================
``theta``  θ    w_d, the answer: Q^w(s,a) = wᵀφ(s,a)   θ
``w``      w    —                                      w (secondary weights)
``e``      e    —                                      e (eligibility trace)
``traces`` ê    —                                      e, one per trace group (shared)
``gamma``  γ    γ, continuation probability            1 − β (β: termination probability)
``z``           z, outcome reward at termination       z
``r``           r, instantaneous reward                r
``rho``    ρ    —                                      ρ (importance-sampling ratio)
``lam``    λ    —                                      λ
``alpha``  α    —                                      α (step size of θ)
``eta``    η    —                                      α·η is the step size of w
``phi``    φ_t  φ(s, a)                                φ_t
``phi_bar``     —                                      φ̄_{t+1}
==============  =====================================  ======================================

The curiosity reward of the seed's Eq. 1, r_c = Σ_d ‖θ_{d,t} − θ_{d,t−1}‖, is
``learner.last_theta_change_norm(ord).sum()``; the norms are accumulated inside the update.

Two backends compute the same step: ``"numba"`` (default) fuses it into two passes per demon
row over θ, w, e (:mod:`horde.learners._gq_kernels`); ``"numpy"`` is the plain reference, written
like the equations and tested equal to the fused one. The numba backend also takes these
shortcuts, each tested equal to the plain step (to rounding, or bit for bit where stated):

* every λ = 0 and both φ_t and φ̄_{t+1} :class:`~horde.sparse.SparseFeatures` with few active
  indices (8·(k_φ + k_φ̄) < n): e_t = φ_t and the step touches only the active indices
  (O(k) per demon instead of O(n));
* every η = 0 and w ≡ 0 (w then stays 0): w is neither read nor written (bit for bit);
* ``trace_groups``: demons that share λ and receive the same ρ and γ at every step, over one
  shared φ_t, share one trace (:mod:`horde.learners._gq_grouped`), so only θ (and w) are streamed;
* ``dtype=np.float32``: θ, w, e stored in float32 (sums and dot products in float64).
* ``lazy=True`` (opt-in; :mod:`horde.learners._gq_lazy`): with trace groups, η = 0 and w ≡ 0 (so
  Δθ_d = α_d δ_d e_t) and one binary sparse φ_t and φ̄_{t+1} shared by all demons, a group's
  trace is kept as e_t = C_t u_t with the scalar C_t = Π_s γ_s λ ρ_s, and each demon's weights
  as θ_d[i] = θ̃_d[i] + α_d u[i] S_d with the running sum S_{d,t} = Σ_s δ_{d,s} C_s:

  .. code-block:: text

      θ_dᵀφ = Σ_{i∈φ} θ̃_d[i] + α_d S_d Σ_{i∈φ} u[i]           (φ_t and φ̄_{t+1} alike)
      C_t = γ_t λ ρ_t C_{t−1};  u[i] += 1/C_t and θ̃_d[i] −= α_d S_{d,t−1}/C_t  (i ∈ φ_t)
      S_{d,t} = S_{d,t−1} + δ_{d,t} C_t;   ‖Δθ_d‖_p = |α_d δ_d| ‖e_t‖_p

  (‖e_t‖_1, _2, _∞ from Σu, Σu², max u, kept incrementally), so a step reads 2k and writes k
  entries per demon: O(k·D) instead of O(n·D). Every weight is brought up to date exactly
  (θ̃ += α u S, S = 0) and the trace renormalised (u *= C, C = 1) before C would leave
  [2^−10, 2^10], when some γ_t λ ρ_t = 0 (the trace restarts), and at least every
  ``LAZY_SYNC_INTERVAL`` (256) steps; reading ``theta``, ``e``, ``traces`` or the state does
  it too, so every public attribute equals the dense learner's to rounding (tested to a
  relative 1e-10 in ``tests/test_gq_lazy.py``). Any other step (dense or non-binary φ,
  repeated indices, φ per demon, w ≠ 0, or a step whose bound on |θ| below cannot rule out
  divergence) is taken by the grouped kernel above, after synchronising.

**Divergence is transactional.** A demon *diverges* at a step when that step would make any
entry of its θ, w, e or its δ non-finite or larger in magnitude than ``DIVERGENCE_LIMIT``
(1e300 for float64 state, 1e36 for float32: the margin that lets the fused kernel prove a row
safe from bounds, see :mod:`horde.learners._gq_kernels`). With ``on_divergence="raise"`` (default)
:meth:`~GQLambda.update` then raises :class:`FloatingPointError` naming the step and the
first diverging demon, and changes nothing: θ, w, e, the stored γ_t, the norms and ``steps``
are bit for bit as before the call. With ``on_divergence="reset"`` the diverging demons are
reset to their initial state (θ = w = e = 0, γ_t = 0; their δ is returned as NaN and their
Δθ norms as 0), :attr:`~GQLambda.last_reset` marks them, :attr:`~GQLambda.n_resets`
counts them per demon, and every other demon steps exactly as it would have.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde._checks import check_index_array
from horde._state import FlatState, saved_int
from horde.learners._arguments import (
    EMPTY_IDX,
    EMPTY_VAL,
    INF,
    Features,
    Scalars,
    check_backend,
    check_dense_shape,
    checked_sparse,
    in_range,
    kernel_features,
    linear_predict,
    raise_range,
    read_only,
    rowdot,
    sizes_and_rates,
    state_value,
)
from horde.learners._gq_grouped import gq_step_grouped
from horde.learners._gq_kernels import (
    ALPHA,
    BOUND_BROKEN,
    DIVERGED,
    E_SUPPORT_KNOWN,
    ETA,
    GAMMA_T,
    GAMMA_TP1,
    GUARD_ROWS,
    LAM,
    N_PARAMS,
    N_ROWS,
    NORM_ROWS,
    PBAR_NOT_FINITE,
    PBAR_SPARSE,
    PHI_NOT_FINITE,
    PHI_SPARSE,
    RESET_DIVERGED,
    RHO,
    SKIP_W,
    STATUS,
    SUMS_UNKNOWN,
    R,
    Z,
    _finite,
    gq_step,
    gq_step_sparse_lam0,
)
from horde.learners._gq_lazy import (
    RENORM_HIGH,
    RENORM_LOW,
    UNSAFE,
    LazyState,
    lazy_predict,
    lazy_step,
)
from horde.learners.base import (
    ArrayField,
    LearnerReadOuts,
)
from horde.sparse import SparseFeatures

__all__ = ["DIVERGENCE_LIMIT", "GQLambda"]

LAZY_SYNC_INTERVAL = 256
"""With ``lazy=True``, every weight is brought up to date exactly at least this often (steps)."""
DIVERGENCE_LIMIT = {"float64": 1e300, "float32": 1e36}
"""|θ|, |w|, |e| or |δ| beyond this (or non-finite) is divergence, per state dtype."""
ON_DIVERGENCE = ("raise", "reset")


_FACTOR_LOW = 2.0**-500  # a lazy step's γλρ within [this, 1/this] (after a sync)


def _state_field(source: str, doc: str) -> ArrayField:
    """θ or w of a GQLambda: the learner's own array, handed out by ``_hand_out``; assigning
    copies in (``_assign``)."""
    return ArrayField(source, None, doc, view=False, settable=True, on_read="_hand_out")


class GQLambda(LearnerReadOuts):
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
      dtype: ``numpy.float64`` (default) or ``numpy.float32``, the dtype of θ, w and e. Sums
        and dot products are taken in float64 either way; float32 halves the memory traffic.
        Accuracy: on a nexting-like stream (binary features, λ = 0.9, 4 timescales, 2000
        steps) float32 predictions stay within a relative 1e-4 of float64's (tested in
        ``tests/test_gq_groups.py``); ``make bench`` states the difference at nexting size.
        Divergence means beyond 1e36 in float32 (``DIVERGENCE_LIMIT``).
      trace_groups: None (default: a trace per demon) or a (D,) array of labels (ints or
        strings). Demons with the same label share one eligibility trace. The caller
        promises that they have the same λ (checked here) and receive the same ρ and γ at
        every update, over a φ_t shared by all demons (checked at every update: a
        violation is a ValueError naming two demons, and changes nothing). Their traces
        are then equal, so the results equal the ungrouped learner's to rounding, at
        16·D·n instead of 48·D·n bytes of memory traffic per step when η = 0 and w = 0.
        With ``on_divergence="reset"``, a diverging demon's θ and w are reset and it keeps
        its group's trace (which does not depend on weights); a group whose trace itself
        overflows is reset with all its demons.
      lazy: False (default) or True: keep the weights lazily (module docstring) whenever a
        step is the lazy step's exact case, else take the grouped kernel's step. Needs
        ``trace_groups``, η = 0 for every demon, the numba backend and float64 (otherwise a
        ValueError). The transaction is kept: a lazy step commits only when every |δ_d|,
        ‖e_t‖_∞ and a running bound B_d ≥ max_i |θ_d[i]| (exact at each synchronisation,
        grown by |α_d δ_d| ‖e_t‖_∞ per step) stay within the divergence limit, so no entry can
        diverge; otherwise that step is the grouped kernel's, whose transaction (raise, or
        ``"reset"``) is exact. :meth:`predict` with a 1-D SparseFeatures does not
        synchronise; reading ``theta`` does (O(D·n)), and the next step re-reads θ (so
        in-place edits work). :meth:`get_state` holds the lazy state as it is, without
        synchronising, so a restored learner continues bit for bit.

    Attributes:
      theta: (D, n) θ, each demon's answer weights (the seed's w_d).
      w: (D, n) Maei & Sutton's secondary weights.
      e: (D, n) the eligibility traces e_{t−1} (the last e_t computed). With trace groups, a
        read-only (D, n) copy expanded from ``traces``.
      traces: (G, n) read-only, each trace group's shared trace (with trace groups).
      trace_groups: (D,) the labels given, or None; group_index: (D,) each demon's group,
        an index into ``traces`` (groups in sorted label order).
      alpha, eta, lam: (D,) float64 arrays, read-only.
      steps: number of updates done since construction or :meth:`reset` (an update that
        raised is not counted).
      last_reset: (D,) bool, read-only: the demons the last update reset (``"reset"`` only).
      n_resets: (D,) int64, read-only: how many times each demon was reset since
        construction or :meth:`reset`.

    Assigning ``theta``, ``w`` or ``e`` copies into the learner's own C-contiguous arrays
    (any shape that broadcasts to (D, n)); in-place edits like ``learner.theta[0] = 1.0``
    also work. (With λ ≡ 0 and sparse features, e_t = φ_t is rewritten only on the previous
    and new supports, so in-place edits of ``e`` elsewhere survive; assign ``e`` instead. They
    cannot affect learning: e_{t−1} is multiplied by λ = 0.) Because the arrays handed out
    may be edited, reading ``theta``, ``w`` or ``e`` makes the next update re-derive the
    bounds of its divergence check from the state (one extra read of θ, w, e, ~1.5× that
    update's time when the state is in DRAM); :meth:`predict`, :meth:`get_state` and
    :meth:`last_theta_change_norm` do not.

    Checkpoints: :meth:`settings` (the constructor's arguments) and :meth:`get_state` are
    plain data; a learner built with those settings and given the state with
    :meth:`set_state` continues bit for bit (:mod:`horde.checkpoint` writes and reads them).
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
        d, n, alpha_, eta_, lam_ = sizes_and_rates(n_demons, n_features, alpha, eta, lam)
        self.n_demons, self.n_features = d, n
        self.backend = check_backend(backend)
        if on_divergence not in ON_DIVERGENCE:
            raise ValueError(f"on_divergence must be 'raise' or 'reset'; got {on_divergence!r}")
        dtype_ = _state_dtype(dtype)
        self.on_divergence = on_divergence
        self.dtype = dtype_
        self.divergence_limit = DIVERGENCE_LIMIT[dtype_.name]
        self._groups, self._leaders, self._group_labels = _trace_groups(trace_groups, lam_)
        if self._groups is None:
            # θ, w, e live in one (3, D, n) block so the kernel takes one argument for them.
            self._state = np.zeros((3, d, self.n_features), dtype=dtype_)
            self._theta, self._w, self._e = self._state
            self._traces = np.zeros((2, 0, self.n_features), dtype=dtype_)
        else:
            self._state = np.zeros((2, d, self.n_features), dtype=dtype_)
            self._theta, self._w = self._state
            self._e = np.zeros((0, self.n_features), dtype=dtype_)  # not used
            # ê_{t−1} of each group, and the kernel's scratch for ê_t
            self._traces = np.zeros((2, len(self._leaders), self.n_features), dtype=dtype_)
            self._leader_of = self._leaders[self._groups]
        # Every per-demon row the kernels read or write, one argument for them (rows named in
        # horde.learners._gq_kernels): the parameters, the divergence check's guard and ‖Δθ‖.
        self._rows = np.zeros((N_ROWS, d))
        self._params = self._rows[:N_PARAMS]
        self._params[ALPHA], self._params[ETA], self._params[LAM] = alpha_, eta_, lam_
        self._lam_all_zero = not lam_.any()  # selects the O(k) sparse step
        self._eta_all_zero = not eta_.any()  # then w never moves: skip it when it is 0
        self._sparse_lines_per_index = 8  # the λ = 0 sparse rule (0 forces it: benchmarks)
        self._gamma_t = self._params[GAMMA_T]
        # (D, 4) view of rows ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}: one assignment for this call's 4
        assert (RHO, R, Z, GAMMA_TP1) == (0, 1, 2, 3)
        self._call_params = self._params[: GAMMA_TP1 + 1].T
        self._norms = self._rows[NORM_ROWS:]  # ‖θ_{t+1} − θ_t‖_1, _2, _∞ of the last update
        self._scratch = np.zeros((6, max(self.n_features, d)))
        # The divergence check's per-demon row sums (bounds) and this call's status.
        self._guard = self._rows[GUARD_ROWS:NORM_ROWS]
        self._last_reset = np.zeros(d, dtype=bool)
        self._n_resets = np.zeros(d, dtype=np.int64)
        self.lazy = lazy
        self._lazy = self._lazy_state(lazy)
        self._lazy_live = False  # the lazy state holds the truth; _theta, _traces[0] are stale
        self._reset_bookkeeping()

    def _lazy_state(self, lazy: bool) -> LazyState | None:
        """The lazy weights' state for ``lazy=True`` (checked against the other settings)."""
        if not isinstance(lazy, bool):
            raise TypeError(f"lazy must be a bool; got {type(lazy).__name__} {lazy!r}")
        if not lazy:
            return None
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

    def _sync_lazy(self) -> None:
        """Bring every lazily kept weight up to date into ``_theta`` and ``_traces[0]``."""
        if self._lazy_live:
            assert self._lazy is not None and self._groups is not None
            self._lazy.store(self._theta, self._traces[0], self._params[ALPHA], self._groups)
            self._lazy_live = False
            self._sums_known = False

    def _reset_bookkeeping(self) -> None:
        # With λ ≡ 0 and sparse features the step is O(k) and e_t = φ_t is sparse: the
        # indices of e's support when known (e is then zero elsewhere), else None.
        self._e_support: NDArray[np.int64] | None = EMPTY_IDX
        self._sums_known = True  # the state is zero: the guard's zero sums are exact
        self._w_zero = True  # w ≡ 0 is known
        self._guard.fill(0.0)
        self._last_reset.fill(False)
        self._n_resets.fill(0)
        self.steps = 0

    @property
    def alpha(self) -> NDArray[np.float64]:
        """α per demon, shape (D,), read-only (fixed when the learner is made)."""
        return read_only(self._params[ALPHA])

    @property
    def eta(self) -> NDArray[np.float64]:
        """η per demon, shape (D,), read-only (fixed when the learner is made)."""
        return read_only(self._params[ETA])

    @property
    def lam(self) -> NDArray[np.float64]:
        """λ per demon, shape (D,), read-only (fixed when the learner is made)."""
        return read_only(self._params[LAM])

    @property
    def last_reset(self) -> NDArray[np.bool_]:
        """(D,) bool, read-only: the demons the last update reset (``on_divergence="reset"``)."""
        return read_only(self._last_reset)

    @property
    def n_resets(self) -> NDArray[np.int64]:
        """(D,) int64, read-only: resets per demon since construction or :meth:`reset`."""
        return read_only(self._n_resets)

    # --- state -----------------------------------------------------------------------------
    def _assign(self, name: str, target: NDArray, value: ArrayLike) -> None:
        self._sync_lazy()
        arr = state_value(name, target.shape, value)
        if np.abs(arr).max(initial=0.0) > self.divergence_limit:
            raise ValueError(f"{name} must be within ±{self.divergence_limit:g}")
        target[...] = arr
        self._handed_out(w=name == "w")

    def _handed_out(self, w: bool = True) -> None:
        """The state may change outside update: re-derive the check's bounds next time."""
        self._sums_known = False
        if w:
            self._w_zero = False

    def _hand_out(self, name: str) -> None:
        """Before ``theta`` or ``w`` is handed out: θ brought up to date (lazy weights), and
        the state marked as possibly edited in place (:meth:`_handed_out`)."""
        if name == "theta":
            self._sync_lazy()
        self._handed_out(w=name == "w")

    _set_state = _assign  # what assigning theta or w does
    theta = _state_field("_theta", "θ, shape (D, n): each demon's answer weights (the seed's w_d).")
    w = _state_field("_w", "w, shape (D, n): the secondary weights of Maei & Sutton (2010).")

    @property
    def e(self) -> NDArray:
        """e, shape (D, n): the eligibility traces (the e_t of the last update); with trace
        groups a read-only copy, each demon's row its group's trace."""
        self._sync_lazy()
        if self._groups is not None:
            return read_only(self._traces[0][self._groups])
        self._handed_out(w=False)
        return self._e

    @e.setter
    def e(self, value: ArrayLike) -> None:
        if self._groups is None:
            self._assign("e", self._e, value)
            self._e_support = None
            return
        full = np.broadcast_to(
            np.asarray(value, dtype=np.float64), (self.n_demons, self.n_features)
        )
        differ = (full != full[self._leader_of]).any(axis=1)
        if differ.any():
            d = int(np.flatnonzero(differ)[0])
            raise ValueError(
                f"e must be equal within each trace group; demon {d} differs from demon"
                f" {int(self._leader_of[d])} of its group"
            )
        self._assign("e", self._traces[0], full[self._leaders])

    @property
    def traces(self) -> NDArray:
        """(G, n) read-only: each trace group's shared trace (trace groups only)."""
        if self._groups is None:
            raise AttributeError("traces: this learner has no trace_groups (read e)")
        self._sync_lazy()
        return read_only(self._traces[0])

    @property
    def trace_groups(self) -> NDArray | None:
        """(D,) the trace-group labels given to the constructor, or None."""
        if self._groups is None:
            return None
        return read_only(self._group_labels[self._groups])

    @property
    def group_index(self) -> NDArray[np.int64] | None:
        """(D,) each demon's trace group, an index into :attr:`traces`; None without groups."""
        return None if self._groups is None else read_only(self._groups)

    def reset(self) -> None:
        """Zero θ, w, e, the stored γ_t and the last Δθ norms; zero ``steps`` and ``n_resets``."""
        self._lazy_live = False
        self._state.fill(0.0)
        self._traces.fill(0.0)
        self._gamma_t.fill(0.0)
        self._norms.fill(0.0)
        self._reset_bookkeeping()

    # --- checkpoints -------------------------------------------------------------------------
    def settings(self) -> dict[str, object]:
        """The constructor's arguments, as plain values and (D,) float64 copies."""
        return {
            "n_demons": self.n_demons,
            "n_features": self.n_features,
            "alpha": self._params[ALPHA].copy(),
            "eta": self._params[ETA].copy(),
            "lam": self._params[LAM].copy(),
            "backend": self.backend,
            "on_divergence": self.on_divergence,
            "dtype": self.dtype.name,
            "trace_groups": None if self._groups is None else self._group_labels[self._groups],
            "lazy": self.lazy,
        }

    def get_state(self) -> FlatState:
        """Copies of everything an update reads besides its arguments; the learner is not
        changed (a lazy learner's θ and traces are brought up to date on copies, and its lazy
        state is kept as it is), so a learner given this state continues bit for bit.

        Keys: ``theta``, ``w`` and ``e`` ((D, n), the state dtype; with trace groups
        ``traces``, (G, n), instead of ``e``), ``gamma_t`` ((D,), the γ_{t+1} of the last
        update), ``norms`` ((3, D), the last ‖Δθ‖_1, _2, _∞), ``n_resets`` ((D,) int64),
        ``steps`` (int), ``e_support`` (the indices where e is non-zero after a λ = 0 sparse
        step, int64 (1, k), or None); with ``lazy=True`` also ``lazy_live`` and, when it is
        true, the ``lazy/`` state of :class:`~horde.learners._gq_lazy.LazyState`.
        """
        theta, traces = self._theta.copy(), self._traces[0].copy()
        if self._lazy_live:
            assert self._lazy is not None and self._groups is not None
            copy.deepcopy(self._lazy).store(theta, traces, self._params[ALPHA], self._groups)
        support = self._e_support
        state: FlatState = {
            "theta": theta,
            "w": self._w.copy(),
            **({"e": self._e.copy()} if self._groups is None else {"traces": traces}),
            "gamma_t": self._gamma_t.copy(),
            "norms": self._norms.copy(),
            "n_resets": self._n_resets.copy(),
            "steps": self.steps,
            "e_support": None if support is None else support.copy(),
        }
        if self._lazy is not None:
            state["lazy_live"] = self._lazy_live
            if self._lazy_live:
                state |= self._lazy.get_state()
        return state

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Load what :meth:`get_state` returned. Keys, shapes and ranges are checked before
        anything is written: a state that does not fit is a ValueError naming the key."""
        d, n = self.n_demons, self.n_features
        trace_key = "e" if self._groups is None else "traces"
        shapes = {
            "theta": (d, n),
            "w": (d, n),
            trace_key: (d, n) if self._groups is None else self._traces[0].shape,
            "gamma_t": (d,),
            "norms": (3, d),
            "n_resets": (d,),
        }
        lazy = None
        keys = {*shapes, "steps", "e_support"}
        if self._lazy is not None:
            keys.add("lazy_live")
            if not isinstance(state.get("lazy_live"), bool):
                raise ValueError(f"lazy_live must be true or false; got {state.get('lazy_live')!r}")
            if state["lazy_live"]:
                lazy = LazyState(d, n, len(self._leaders), LAZY_SYNC_INTERVAL)
                keys |= set(lazy.get_state())
        if set(state) != keys:
            raise ValueError(f"state must have keys {sorted(keys)}; got {sorted(state)}")
        arrays = {k: np.asarray(state[k]) for k in shapes}
        dtypes = dict.fromkeys(shapes, np.dtype(np.float64)) | {"n_resets": np.dtype(np.int64)}
        dtypes |= dict.fromkeys(("theta", "w", trace_key), self.dtype)
        for key, shape in shapes.items():
            if arrays[key].shape != shape or arrays[key].dtype != dtypes[key]:
                raise ValueError(
                    f"state[{key!r}] must have shape {shape} and dtype {dtypes[key]}; got"
                    f" {arrays[key].dtype} of shape {arrays[key].shape}"
                )
        gamma_t = arrays["gamma_t"]
        if not in_range(gamma_t.astype(np.float64), 0.0, 1.0, False):
            raise ValueError("state['gamma_t'] must be in [0, 1]")
        steps, n_resets = saved_int(state, "steps"), arrays["n_resets"]
        if (n_resets < 0).any():
            raise ValueError("state['n_resets'] must be ints >= 0")
        if self._groups is not None and (gamma_t != gamma_t[self._leader_of]).any():
            raise ValueError("state['gamma_t'] must be equal within each trace group")
        support = state["e_support"]
        if support is not None:
            support = check_index_array("state['e_support']", support, (None, None), n)
            if support.shape[0] not in (1, d):
                raise ValueError(f"state['e_support'] must have 1 or {d} rows; got {support.shape}")
        if lazy is not None:
            lazy.set_state(state)
        self._lazy_live = False  # whatever the learner held lazily is replaced
        self._assign("theta", self._theta, arrays["theta"])
        self._assign("w", self._w, arrays["w"])
        trace = self._e if self._groups is None else self._traces[0]
        self._assign(trace_key, trace, arrays[trace_key])
        self._gamma_t[:] = gamma_t
        self._norms[...] = arrays["norms"]
        self._e_support = support
        self._last_reset.fill(False)
        self._n_resets[:] = n_resets
        self.steps = steps
        if lazy is not None:
            self._lazy, self._lazy_live = lazy, True

    # --- argument checks -------------------------------------------------------------------
    def _scalars(self, row: int, name: str, x: Scalars, lo: float, hi: float) -> None:
        """Write a per-demon scalar argument into ``self._params[row]``, checking it."""
        if type(x) is float or type(x) is int or isinstance(x, float | np.floating):
            if not (lo <= x <= hi) or x == INF:  # NaN fails the chained comparison
                what = "finite" if lo == -INF else f"in [{lo:g}, {hi:g}]"
                if hi == INF and lo != -INF:
                    what = f"finite and >= {lo:g}"
                raise ValueError(f"{name} must be {what}; got {float(x)!r}")
            self._params[row] = x
            return
        if isinstance(x, np.ndarray):
            if x.shape != (self.n_demons,):
                if x.ndim == 0:
                    return self._scalars(row, name, float(x), lo, hi)
                raise ValueError(
                    f"{name} must be a scalar or have shape ({self.n_demons},); got shape {x.shape}"
                )
            if x.dtype.kind not in "iuf":
                raise TypeError(f"{name} must be real; got dtype {x.dtype}")
            if not in_range(x, lo, hi, False):
                raise_range(name, x, lo, hi, False)
            self._params[row] = x
            return
        if isinstance(x, int | np.integer) and not isinstance(x, bool):
            return self._scalars(row, name, float(x), lo, hi)
        raise TypeError(
            f"{name} must be a real scalar or a numpy array of shape ({self.n_demons},);"
            f" got {type(x).__name__}"
        )

    def _features(self, name: str, x: Features) -> Features:
        """Check a feature argument: (n,), (D, n), or SparseFeatures of n features."""
        n, d = self.n_features, self.n_demons
        if isinstance(x, np.ndarray):
            check_dense_shape(name, x, n, d)
            if x.dtype != np.float64:
                if x.dtype.kind not in "biuf":
                    raise TypeError(f"{name} must be real; got dtype {x.dtype}")
                x = x.astype(np.float64)
            elif not x.flags.c_contiguous:
                x = np.ascontiguousarray(x)
            if self.backend != "numba" and not _finite(x if x.ndim == 2 else x.reshape(1, -1)):
                _raise_not_finite(name, x)  # the numba kernel checks this itself
            return x
        return checked_sparse(name, x, n, d)

    # --- the update --------------------------------------------------------------------------
    def update(
        self,
        phi: Features,
        rho: Scalars,
        r: Scalars,
        z: Scalars,
        gamma: Scalars,
        phi_bar: Features,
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
          FloatingPointError: with ``on_divergence="raise"``, a demon diverged (see the
            module docstring); names the step and the first such demon; nothing is changed.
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
            self._scalars(RHO, "rho", rho, 0.0, INF)
            self._scalars(R, "r", r, -INF, INF)
            self._scalars(Z, "z", z, -INF, INF)
            self._scalars(GAMMA_TP1, "gamma", gamma, 0.0, 1.0)
            if self._groups is not None:
                self._check_promise()
        phi_t = self._features("phi", phi)
        phi_bar_tp1 = self._features("phi_bar", phi_bar)
        delta = np.empty(self.n_demons)
        if self.backend == "numba":
            bad = self._step_numba(phi_t, phi_bar_tp1, delta)
        else:
            bad = self._step_numpy(phi_t, phi_bar_tp1, delta)
        if bad == PHI_NOT_FINITE or bad == PBAR_NOT_FINITE:
            _raise_not_finite(
                "phi" if bad == PHI_NOT_FINITE else "phi_bar",
                phi_t if bad == PHI_NOT_FINITE else phi_bar_tp1,
            )
        if bad == BOUND_BROKEN:
            raise RuntimeError("GQ(λ) kernel: a row proven bounded overflowed (a bug; report it)")
        if bad >= 0 and self.on_divergence == "raise":
            raise FloatingPointError(
                f"GQ(λ) diverged at step {self.steps + 1} (update number {self.steps + 1},"
                f" counting from 1): demon {bad} (the first of"
                f" {int((self._guard[STATUS] == DIVERGED).sum())}) would get θ, w, e or δ"
                f" non-finite or beyond ±{self.divergence_limit:g}; nothing was changed"
                " (on_divergence='reset' resets diverging demons instead)"
            )
        self.steps += 1
        if bad >= 0:
            np.equal(self._guard[STATUS], DIVERGED, out=self._last_reset)
            self._n_resets += self._last_reset
        elif self._last_reset.any():
            self._last_reset.fill(False)
        return delta

    def _check_promise(self) -> None:
        """Demons that share a trace must get the same ρ and γ (O(D), before any change)."""
        assert self._groups is not None
        for row, name in ((RHO, "rho"), (GAMMA_TP1, "gamma")):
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
        mode = 0
        if not self._sums_known:
            mode |= SUMS_UNKNOWN
        if self.on_divergence == "reset":
            mode |= RESET_DIVERGED
        if self._eta_all_zero:
            if not self._w_zero:
                self._w_zero = not self._w.any()  # one read after w was handed out
            if self._w_zero:
                mode |= SKIP_W
        return mode

    def _step_numba(self, phi_t: Features, phi_bar_tp1: Features, delta: NDArray) -> int:
        phi, phi_idx, pbar, pbar_idx, feature_mode = kernel_features(phi_t, phi_bar_tp1)
        mode = feature_mode | self._mode()
        if (
            self._lazy is not None
            and mode & SKIP_W
            and feature_mode == PHI_SPARSE | PBAR_SPARSE  # both binary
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
            bad = int(
                gq_step_grouped(
                    state,
                    traces,
                    groups,
                    leaders,
                    phi,
                    phi_idx,
                    pbar,
                    pbar_idx,
                    mode,
                    scratch,
                    rows,
                    limit,
                    delta,
                )
            )
        # The O(k) λ = 0 step beats the dense one only while its scattered reads (a cache
        # line of 8 doubles per active index) are fewer than a row's lines (make bench).
        elif (
            feature_mode & PHI_SPARSE
            and feature_mode & PBAR_SPARSE
            and self._lam_all_zero
            and self._sparse_lines_per_index * (phi_idx.shape[1] + pbar_idx.shape[1])
            < self.n_features
        ):
            support = self._e_support
            if support is None:
                support = EMPTY_IDX
            else:
                mode |= E_SUPPORT_KNOWN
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
        lazy, groups, leaders, params = self._lazy, self._groups, self._leaders, self._params
        assert lazy is not None and groups is not None
        alpha = params[ALPHA]
        if not self._lazy_live:
            lazy.load(self._theta, self._traces[0], alpha, groups)
            self._lazy_live = True
        factor = params[GAMMA_T, leaders] * params[LAM, leaders] * params[RHO, leaders]
        new_scale = lazy.scale * factor
        restart = factor == 0.0
        if (
            lazy.since_sync >= lazy.interval
            or restart.any()
            or not (new_scale.min() >= RENORM_LOW and new_scale.max() <= RENORM_HIGH)
        ):
            lazy.resync(alpha, groups)
            factor[restart] = 1.0  # the kernel restarts these traces when the step commits
            if not (factor.min() >= _FACTOR_LOW and factor.max() <= 1.0 / _FACTOR_LOW):
                return UNSAFE  # 1/C would lose range: this step is the dense one
        status = lazy_step(
            lazy.theta_t,
            lazy.u,
            lazy.scale,
            lazy.u_sums,
            lazy.run_sum,
            lazy.bound,
            groups,
            factor,
            restart,
            phi_idx,
            pbar_idx,
            params[R],
            params[Z],
            params[GAMMA_TP1],
            self._gamma_t,
            alpha,
            self.divergence_limit,
            self._norms,
            delta,
        )
        if status != UNSAFE:
            lazy.since_sync += 1
        return int(status)

    def _step_numpy(self, phi_t: Features, phi_bar_tp1: Features, delta: NDArray) -> int:
        """The reference step: the equations as numpy array expressions."""
        x = phi_t.to_dense() if isinstance(phi_t, SparseFeatures) else phi_t
        xb = phi_bar_tp1.to_dense() if isinstance(phi_bar_tp1, SparseFeatures) else phi_bar_tp1
        # Overflow is reported as FloatingPointError by update, not as a RuntimeWarning.
        with np.errstate(over="ignore", invalid="ignore"):
            return self._step_numpy_body(x, xb, delta)

    def _step_numpy_body(self, x: NDArray, xb: NDArray, delta: NDArray) -> int:
        rho_t, r_tp1, z_tp1, gamma_tp1 = (self._params[i] for i in (RHO, R, Z, GAMMA_TP1))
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
        limit = self.divergence_limit
        ok = (np.abs(delta) <= limit) & (np.abs(w_e) <= limit)
        for new in (new_theta, new_w, new_e):
            ok &= (np.abs(new) <= limit).all(axis=1)
        if not ok.all():
            self._guard[STATUS] = np.where(ok, 0.0, DIVERGED)
            if self.on_divergence == "raise":
                return int(np.flatnonzero(~ok)[0])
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
        return int(np.flatnonzero(bad)[0]) if bad.any() else -1

    # --- read-outs -----------------------------------------------------------------------------
    def predict(self, phi: Features) -> NDArray[np.float64]:
        """θᵀφ per demon, shape (D,); phi is (n,), (D, n) or SparseFeatures."""
        x = self._features("phi", phi)
        if self._lazy_live and isinstance(x, SparseFeatures) and x.ndim == 1:
            assert self._lazy is not None and self._groups is not None
            out = np.empty(self.n_demons)
            has_val = x.values is not None
            lazy = self._lazy
            lazy_predict(
                lazy.theta_t,
                lazy.u,
                lazy.run_sum,
                self._params[ALPHA],
                self._groups,
                x.indices,
                x.values if x.values is not None else EMPTY_VAL[0],
                has_val,
                out,
            )
            return out
        self._sync_lazy()
        # update's kernel checks finiteness inside its pass; predict has no kernel, so check here
        if isinstance(x, np.ndarray) and not _finite(x if x.ndim == 2 else x.reshape(1, -1)):
            _raise_not_finite("phi", x)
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


def _state_dtype(dtype: object) -> np.dtype:
    """``dtype`` as the numpy dtype of θ, w and e: float64 or float32, else a TypeError /
    ValueError."""
    try:
        dtype_ = np.dtype(dtype)  # type: ignore[call-overload]
    except TypeError:
        raise TypeError(f"dtype must be numpy.float64 or numpy.float32; got {dtype!r}") from None
    if dtype_.name not in DIVERGENCE_LIMIT:
        raise ValueError(f"dtype must be numpy.float64 or numpy.float32; got {dtype_.name}")
    return dtype_


def _unique(idx: NDArray) -> bool:
    """Whether the indices hold no repeats (then φ is binary: the lazy step's case)."""
    if idx.shape[0] < 2 or (idx[1:] > idx[:-1]).all():
        return True
    s = np.sort(idx)
    return bool((s[1:] != s[:-1]).all())


def _raise_not_finite(name: str, x: Features) -> None:
    assert isinstance(x, np.ndarray)
    if x.ndim == 1:
        raise ValueError(f"{name} must be finite; got NaN or infinity")
    bad = int(np.flatnonzero(~np.isfinite(x).all(axis=1))[0])
    raise ValueError(f"{name} must be finite; got NaN or infinity at demon {bad}")
