"""What the horde's linear learners share: array attributes, read-outs and the true online base.

:class:`LearnerReadOuts` (``last_theta_change_norm``, the repr) is every learner's, GQLambda's
too; :class:`LinearLearnerBase` is the rest of :mod:`horde.learners.true_online` and
:mod:`horde.learners.autostep`, written once: the constructor's checks, ``predict``, and the
state as data (``settings``, ``get_state``, ``set_state``, which :mod:`horde.checkpoint`
writes and reads). The argument checks all three share are :mod:`horde.learners._arguments`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, ClassVar, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.learners._arguments import (
    INF,
    Features,
    Scalars,
    _one_per_demon,
    check_backend,
    check_dense_shape,
    checked_sparse,
    dense,
    in_range,
    kernel_features,
    linear_predict,
    norm_of_change,
    raise_range,
    read_only,
    sizes_and_rates,
    state_value,
    store_step_norms,
)

_THETA, _W, _D_THETA = 0, 1, 5  # state rows every subclass shares
_GAMMA_TP1, _GAMMA_T = 3, 4  # parameter rows every subclass shares


class ArrayField:
    """A learner attribute that reads ``getattr(learner, source)[row]`` (all of it when row is
    None): a read-only view when ``view``, else the learner's own array (after calling the
    learner's method named ``on_read``, if any, with the attribute's name); assigning copies in
    (checked by the learner's ``_set_state``) when ``settable`` and is an AttributeError
    otherwise."""

    def __init__(
        self,
        source: str,
        row: int | None,
        doc: str,
        *,
        view: bool = True,
        settable: bool = False,
        on_read: str | None = None,
    ) -> None:
        self.source, self.row, self.view, self.settable = source, row, view, settable
        self.on_read = on_read
        self.__doc__ = doc
        self.name = source

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def _array(self, obj: Any) -> NDArray[np.float64]:
        arr = getattr(obj, self.source)
        return arr if self.row is None else arr[self.row]

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> ArrayField: ...

    @overload
    def __get__(self, obj: object, owner: type | None = None) -> NDArray[np.float64]: ...

    def __get__(self, obj: object, owner: type | None = None) -> ArrayField | NDArray[np.float64]:
        if obj is None:
            return self
        if self.on_read is not None:
            getattr(obj, self.on_read)(self.name)
        arr = self._array(obj)
        return read_only(arr) if self.view else arr

    def __set__(self, obj: Any, value: ArrayLike) -> None:
        if not self.settable:
            raise AttributeError(f"{self.name} is read-only")
        obj._set_state(self.name, self._array(obj), value)


class LearnerReadOuts:
    """The read-outs every horde learner (GQLambda too) has: ‖Δθ‖ of the last update from
    ``_norms`` (3, D) and the repr."""

    n_demons: int
    n_features: int
    backend: str
    steps: int
    _norms: NDArray[np.float64]

    def last_theta_change_norm(self, ord: float = 2) -> NDArray[np.float64]:
        """‖θ_{t+1} − θ_t‖ per demon for the most recent update, shape (D,) (a new array).

        ``ord`` is 1, 2 or ``numpy.inf``. Zeros before any update. The seed paper's curiosity
        reward (Eq. 1) is ``last_theta_change_norm(ord).sum()``.
        """
        return norm_of_change(self._norms, ord)

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(n_demons={self.n_demons}, n_features={self.n_features},"
            f" backend={self.backend!r}, steps={self.steps})"
        )


class LinearLearnerBase(LearnerReadOuts):
    """D true online GQ(λ) demons θ_d with GQLambda's argument contract; a subclass supplies
    its extra state rows, its parameter rows and the numpy reference step.

    ``_state`` is (rows, D, n) with rows 0 to 5 θ, w, e, ē, e^w, Δθ; ``_params`` is (rows, D)
    with rows 0 to 4 ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}, γ_t, as ``_kernel`` (the fused step,
    :func:`horde.learners._true_online_kernels.true_online_step`'s arguments) reads them. ``_norms``
    (3, D) holds ‖Δθ‖_1, _2, _∞ of the last update.
    """

    _kernel: ClassVar[Callable[..., int]]
    #: the names of the ``_state`` rows, in row order, as :meth:`get_state` returns them
    _state_rows: ClassVar[tuple[str, ...]] = ("theta", "w", "e", "e_bar", "e_w", "theta_change")
    alpha: ClassVar[ArrayField]  # α, η, λ per demon, (D,) (each subclass's)
    eta: ClassVar[ArrayField]
    lam: ClassVar[ArrayField]
    _what: ClassVar[str]  # the learner in a divergence message, e.g. "true online GQ(λ)"
    _state: NDArray[np.float64]  # (and LearnerReadOuts' sizes, backend, steps and _norms)
    _theta: NDArray[np.float64]
    _params: NDArray[np.float64]
    _scratch: NDArray[np.float64]

    def _set_sizes(
        self, n_demons: int, n_features: int, alpha: ArrayLike, eta: ArrayLike, lam: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Check and store D and n (:func:`sizes_and_rates`); returns α, η, λ per demon."""
        self.n_demons, self.n_features, alpha_, eta_, lam_ = sizes_and_rates(
            n_demons, n_features, alpha, eta, lam
        )
        return alpha_, eta_, lam_

    def _allocate(self, backend: str, state_rows: int, param_rows: int) -> None:
        """Check the backend; zero state, parameter, norm and scratch arrays."""
        self.backend = check_backend(backend)
        d, n = self.n_demons, self.n_features
        self._state = np.zeros((state_rows, d, n))
        self._theta = self._state[_THETA]
        self._params = np.zeros((param_rows, d))
        self._norms = np.zeros((3, d))
        self._scratch = np.zeros((2, n))

    # --- state -----------------------------------------------------------------------------
    @staticmethod
    def _set_state(name: str, target: NDArray[np.float64], value: ArrayLike) -> None:
        target[...] = state_value(name, target.shape, value)

    @property
    def theta(self) -> NDArray[np.float64]:
        """θ, shape (D, n): each demon's answer weights (the seed paper's w_d)."""
        return self._theta

    @theta.setter
    def theta(self, value: ArrayLike) -> None:
        # the next step's correction (θ_t − θ_{t−1})ᵀφ_t then starts afresh, as at t = 0
        self._set_state("theta", self._theta, value)
        self._state[_D_THETA].fill(0.0)

    w = ArrayField(
        "_state",
        _W,
        "w, shape (D, n): the secondary weights (van Hasselt et al.'s h).",
        view=False,
        settable=True,
    )
    theta_change = ArrayField(
        "_state", _D_THETA, "θ_{t+1} − θ_t of the last update, shape (D, n), read-only."
    )

    # --- checkpoints ---------------------------------------------------------------------------
    def settings(self) -> dict[str, object]:
        """The constructor's arguments, as plain values and (D,) float64 copies: the sizes,
        α, η, λ and the backend (a subclass adds its own)."""
        return {
            "n_demons": self.n_demons,
            "n_features": self.n_features,
            "alpha": np.array(self.alpha),
            "eta": np.array(self.eta),
            "lam": np.array(self.lam),
            "backend": self.backend,
        }

    def get_state(self) -> dict[str, NDArray]:
        """Copies of everything an update reads besides its arguments.

        Keys: every state row (``theta``, ``w``, ``e``, ``e_bar``, ``e_w``, ``theta_change``
        and the subclass's, each (D, n)), ``gamma_t`` ((D,), the γ_{t+1} of the last update),
        ``norms`` ((3, D), the last ‖Δθ‖_1, _2, _∞) and ``steps`` (an int64 scalar array).
        """
        return {
            **{name: row.copy() for name, row in zip(self._state_rows, self._state, strict=True)},
            "gamma_t": self._params[_GAMMA_T].copy(),
            "norms": self._norms.copy(),
            "steps": np.array(self.steps, dtype=np.int64),
        }

    def set_state(self, state: Mapping[str, ArrayLike]) -> None:
        """Load what :meth:`get_state` returned. Every key, shape and value is checked
        (finite, γ_t ∈ [0, 1], steps ≥ 0, and the subclass's ranges) before anything is
        written, so a state that does not fit is a ValueError that changes nothing."""
        d, n = self.n_demons, self.n_features
        keys = (*self._state_rows, "gamma_t", "norms", "steps")
        if set(state) != set(keys):
            raise ValueError(f"state must have keys {sorted(keys)}; got {sorted(state)}")
        shapes = {**dict.fromkeys(self._state_rows, (d, n)), "gamma_t": (d,), "norms": (3, d)}
        arrays = {}
        for key, shape in shapes.items():
            arr = np.asarray(state[key])
            if arr.shape != shape:
                raise ValueError(f"state[{key!r}] must have shape {shape}; got {arr.shape}")
            arrays[key] = state_value(f"state[{key!r}]", shape, arr)
        if not in_range(arrays["gamma_t"], 0.0, 1.0, False):
            raise ValueError("state['gamma_t'] must be in [0, 1]")
        steps = np.asarray(state["steps"])
        if steps.shape != () or steps.dtype.kind not in "iu" or int(steps) < 0:
            raise ValueError(f"state['steps'] must be an int >= 0; got {state['steps']!r}")
        self._check_state(arrays)
        for name, row in zip(self._state_rows, self._state, strict=True):
            row[...] = arrays[name]
        self._params[_GAMMA_T] = arrays["gamma_t"]
        self._norms[...] = arrays["norms"]
        self.steps = int(steps)

    def _check_state(self, arrays: Mapping[str, NDArray[np.float64]]) -> None:
        """A subclass's checks of a state's values (a ValueError naming the key)."""

    def _reset_common(self) -> None:
        """Zero every state row, the stored γ_t and the norms; ``steps`` to 0."""
        self._state.fill(0.0)
        self._params[_GAMMA_T].fill(0.0)
        self._norms.fill(0.0)
        self.steps = 0

    # --- the update --------------------------------------------------------------------------
    def update(
        self, phi: Features, rho: Scalars, r: Scalars, z: Scalars, gamma: Scalars, phi_bar: Features
    ) -> NDArray[np.float64]:
        """One step for every demon; returns δ_t, shape (D,).

        Arguments, shapes and ranges as :meth:`horde.learners.GQLambda.update` (φ_t, ρ_t, r_{t+1},
        z_{t+1}, γ_{t+1}, kept as the next γ_t, and φ̄_{t+1}). A ValueError / TypeError for a
        bad argument changes nothing; a FloatingPointError names the step and the demon
        whose θ, w or δ became non-finite.
        """
        scalars = self._call_scalars(rho, r, z, gamma)
        phi_t = self._features("phi", phi)
        phi_bar_tp1 = self._features("phi_bar", phi_bar)
        self._params[0:4] = scalars
        delta = np.empty(self.n_demons)
        if self.backend == "numba":
            features = kernel_features(phi_t, phi_bar_tp1)
            kernel = type(self)._kernel
            bad = int(
                kernel(self._state, *features, self._scratch, self._params, self._norms, delta)
            )
        else:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                bad = self._step_numpy(dense(phi_t), dense(phi_bar_tp1), delta)
            self._params[_GAMMA_T] = self._params[_GAMMA_TP1]
        self.steps += 1
        self._raise_if_not_finite(bad, self._what)
        return delta

    def _step_numpy(self, x: NDArray, xb: NDArray, delta: NDArray) -> int:
        raise NotImplementedError

    def _numpy_outcome(self, step: NDArray, delta: NDArray, *also_finite: NDArray) -> int:
        """After a numpy reference step: store ‖Δθ‖; return -1, or the first demon whose θ,
        w, δ (or a row of ``also_finite``) is not finite."""
        store_step_norms(self._norms, step)
        finite = np.isfinite(self._theta).all(axis=1) & np.isfinite(self._state[_W]).all(axis=1)
        finite &= np.isfinite(delta)
        for extra in also_finite:
            finite &= np.isfinite(extra).all(axis=1)
        return -1 if finite.all() else int(np.flatnonzero(~finite)[0])

    # --- argument checks -------------------------------------------------------------------
    def _scalars(self, name: str, x: Scalars, lo: float, hi: float) -> NDArray[np.float64]:
        """A per-demon scalar argument as a (D,) float64 array, checked against [lo, hi]."""
        d = self.n_demons
        if isinstance(x, bool) or not isinstance(x, int | float | np.number | np.ndarray):
            raise TypeError(
                f"{name} must be a real scalar or a numpy array of shape ({d},);"
                f" got {type(x).__name__}"
            )
        arr = _one_per_demon(name, x, d).astype(np.float64)
        if not in_range(arr, lo, hi, False):
            raise_range(name, arr, lo, hi, False)
        return arr

    def _call_scalars(
        self, rho: Scalars, r: Scalars, z: Scalars, gamma: Scalars
    ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """ρ_t ≥ 0, r_{t+1} and z_{t+1} finite, γ_{t+1} ∈ [0, 1], each as (D,) (checked)."""
        return (
            self._scalars("rho", rho, 0.0, INF),
            self._scalars("r", r, -INF, INF),
            self._scalars("z", z, -INF, INF),
            self._scalars("gamma", gamma, 0.0, 1.0),
        )

    def _features(self, name: str, x: Features) -> Features:
        """Check a feature argument: (n,), (D, n), or SparseFeatures of n features."""
        n, d = self.n_features, self.n_demons
        if isinstance(x, np.ndarray):
            check_dense_shape(name, x, n, d)
            if x.dtype.kind not in "biuf":
                raise TypeError(f"{name} must be real; got dtype {x.dtype}")
            x = np.ascontiguousarray(x, dtype=np.float64)
            if not np.isfinite(x).all():
                where = ""
                if x.ndim == 2:
                    where = f" at demon {int(np.flatnonzero(~np.isfinite(x).all(axis=1))[0])}"
                raise ValueError(f"{name} must be finite; got NaN or infinity{where}")
            return x
        return checked_sparse(name, x, n, d)

    def _raise_if_not_finite(self, bad: int, what: str) -> None:
        if bad >= 0:
            raise FloatingPointError(
                f"{what} weights or δ became non-finite at step {self.steps} (update number"
                f" {self.steps}, counting from 1) for demon {bad}; reset the learner"
            )

    # --- read-outs -----------------------------------------------------------------------------
    def predict(self, phi: Features) -> NDArray[np.float64]:
        """θᵀφ per demon, shape (D,); phi is (n,), (D, n) or SparseFeatures."""
        return linear_predict(self._theta, self._features("phi", phi))
