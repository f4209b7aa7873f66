"""A GQLambda's state: θ, w, e and the trace groups' traces as attributes, and the state as
data (``settings()``, ``get_state()``, ``set_state()``, which :mod:`horde.checkpoint` writes
and reads). Private: the base of :class:`horde.learners.GQLambda`, which makes the arrays."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde._checks import check_index_array
from horde._state import FlatState, saved_int
from horde.learners import _gq_kernels as gk
from horde.learners._gq_lazy import LAZY_SYNC_INTERVAL, LazyState
from horde.learners.base import (
    EMPTY_IDX,
    ArrayField,
    LearnerReadOuts,
    in_range,
    read_only,
    state_value,
)


class GQState(LearnerReadOuts):
    """θ, w, e of D GQ(λ) demons (``_state``), the traces of their groups (``_traces``), the
    per-demon rows the kernels read (``_rows``) and the lazy state; see GQLambda."""

    on_divergence: str
    dtype: np.dtype
    divergence_limit: float
    lazy: bool
    _state: NDArray
    _theta: NDArray
    _w: NDArray
    _e: NDArray
    _traces: NDArray
    _gamma_t: NDArray[np.float64]
    _guard: NDArray[np.float64]
    _last_reset: NDArray[np.bool_]
    _n_resets: NDArray[np.int64]
    _groups: NDArray[np.int64] | None
    _leaders: NDArray[np.int64]
    _leader_of: NDArray[np.int64]
    _group_labels: NDArray
    _lazy: LazyState | None
    _lazy_live: bool
    _sums_known: bool
    _w_zero: bool

    def _sync_lazy(self) -> None:
        """Bring every lazily kept weight up to date into ``_theta`` and ``_traces[0]``."""
        if self._lazy_live:
            assert self._lazy is not None and self._groups is not None
            self._lazy.store(self._theta, self._traces[0], self._params[gk.ALPHA], self._groups)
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

    alpha = ArrayField("_params", gk.ALPHA, "α per demon, shape (D,), read-only.")
    eta = ArrayField("_params", gk.ETA, "η per demon, shape (D,), read-only.")
    lam = ArrayField("_params", gk.LAM, "λ per demon, shape (D,), read-only.")
    last_reset = ArrayField("_last_reset", None, "(D,) bool: the demons the last update reset.")
    n_resets = ArrayField("_n_resets", None, "(D,) int64: resets per demon since reset().")

    def _set_state(self, name: str, target: NDArray, value: ArrayLike) -> None:
        """Assign ``theta``, ``w`` or e: checked, copied in; the check's bounds re-derived."""
        self._sync_lazy()
        arr = state_value(name, target.shape, value)
        if np.abs(arr).max(initial=0.0) > self.divergence_limit:
            raise ValueError(f"{name} must be within ±{self.divergence_limit:g}")
        target[...] = arr
        self._hand_out(name)

    def _hand_out(self, name: str) -> None:
        """Before ``theta``, ``w`` or ``e`` is handed out (it may be edited in place): θ brought
        up to date (lazy weights), and the check's bounds re-derived at the next update."""
        if name == "theta":
            self._sync_lazy()
        self._sums_known = False
        if name == "w":
            self._w_zero = False

    theta = ArrayField(
        "_theta", None, "θ, shape (D, n): each demon's answer weights (the seed's w_d).",
        view=False, settable=True, on_read="_hand_out",
    )  # fmt: skip
    w = ArrayField(
        "_w", None, "w, shape (D, n): the secondary weights of Maei & Sutton (2010).",
        view=False, settable=True, on_read="_hand_out",
    )  # fmt: skip

    @property
    def e(self) -> NDArray:
        """e, shape (D, n): the eligibility traces (the e_t of the last update); with trace
        groups a read-only copy, each demon's row its group's trace."""
        self._sync_lazy()
        if self._groups is not None:
            return read_only(self._traces[0][self._groups])
        self._hand_out("e")
        return self._e

    @e.setter
    def e(self, value: ArrayLike) -> None:
        if self._groups is None:
            self._set_state("e", self._e, value)
            self._e_support = None
            return
        full = np.broadcast_to(np.asarray(value, dtype=np.float64), self._theta.shape)
        differ = (full != full[self._leader_of]).any(axis=1)
        if differ.any():
            d = int(np.flatnonzero(differ)[0])
            raise ValueError(
                f"e must be equal within each trace group; demon {d} differs from demon"
                f" {int(self._leader_of[d])} of its group"
            )
        self._set_state("e", self._traces[0], full[self._leaders])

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
        return None if self._groups is None else read_only(self._group_labels[self._groups])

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

    def settings(self) -> dict[str, object]:
        """The constructor's arguments, as plain values and (D,) float64 copies."""
        return {
            "n_demons": self.n_demons,
            "n_features": self.n_features,
            "alpha": self._params[gk.ALPHA].copy(),
            "eta": self._params[gk.ETA].copy(),
            "lam": self._params[gk.LAM].copy(),
            "backend": self.backend,
            "on_divergence": self.on_divergence,
            "dtype": self.dtype.name,
            "trace_groups": None if self._groups is None else self._group_labels[self._groups],
            "lazy": self.lazy,
        }

    def get_state(self) -> FlatState:
        """Copies of everything an update reads besides its arguments (the learner is not
        changed; a lazy learner's θ and traces are brought up to date on copies).

        Keys: ``theta``, ``w`` and ``e`` ((D, n), the state dtype; with trace groups
        ``traces``, (G, n), instead of ``e``), ``gamma_t`` (D,), ``norms`` (3, D),
        ``n_resets`` ((D,) int64), ``steps``, ``e_support`` (the indices where e is non-zero
        after a λ = 0 sparse step, or None); with ``lazy=True`` also ``lazy_live`` and, when
        true, the ``lazy/`` state of :class:`~horde.learners._gq_lazy.LazyState`.
        """
        theta, traces = self._theta.copy(), self._traces[0].copy()
        if self._lazy_live:
            assert self._lazy is not None and self._groups is not None
            copy.deepcopy(self._lazy).store(theta, traces, self._params[gk.ALPHA], self._groups)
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
        trace = self._e if self._groups is None else self._traces[0]
        shapes = {
            "theta": (d, n),
            "w": (d, n),
            trace_key: (d, n) if self._groups is None else trace.shape,
        }
        shapes |= {"gamma_t": (d,), "norms": (3, d), "n_resets": (d,)}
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
        self._set_state("theta", self._theta, arrays["theta"])
        self._set_state("w", self._w, arrays["w"])
        self._set_state(trace_key, trace, arrays[trace_key])
        self._gamma_t[:] = gamma_t
        self._norms[...] = arrays["norms"]
        self._e_support = support
        self._last_reset.fill(False)
        self._n_resets[:] = n_resets
        self.steps = steps
        if lazy is not None:
            self._lazy, self._lazy_live = lazy, True
