r"""Lazy GQ(λ) weights for demons that share traces over sparse binary features (private; see
:mod:`horde.learners.gq`, ``lazy=True``).

The exact case: η = 0 and w ≡ 0 (so Δθ_d = α_d δ_d e_t), trace groups, and one binary sparse
φ_t and φ̄_{t+1} shared by all demons. A group's trace is kept as e_t = C_t u_t with
C_t = c_t C_{t−1} (c_t = γ_t λ ρ_t), and each demon's weights as θ_d[i] = θ̃_d[i] + α_d u[i] S_d
with the running sum S_{d,t} = Σ_s δ_{d,s} C_s, so a step

.. code-block:: text

    θ_dᵀφ_t   = Σ_{i∈φ_t} θ̃_d[i] + α_d S_d Σ_{i∈φ_t} u[i]     (and θ_dᵀφ̄_{t+1} alike)
    δ_d       = r + (1 − γ') z + γ' θ_dᵀφ̄_{t+1} − θ_dᵀφ_t
    θ̃_d[i]  −= α_d S_d / C_t  (i ∈ φ_t);   u[i] += 1 / C_t;   S_d += δ_d C_t
    ‖Δθ_d‖_p  = |α_d δ_d| ‖e_t‖_p,  ‖e_t‖_1 = C_t Σu, ‖e_t‖_2 = C_t (Σu²)^½, ‖e_t‖_∞ = C_t max u

reads 2k and writes k entries per demon (Σu, Σu², max u kept incrementally: u only grows).
``resync`` brings every weight up to date (θ̃ ← θ̃ + α u S, S ← 0, u ← C u, C ← 1) whenever
C would leave [2^−10, 2^10], some c_t = 0 (the trace restarts), and at least every
``interval`` steps. **Transaction**: B_d ≥ max_i |θ_d[i]| (exact at a sync, grown by
|α_d δ_d| ‖e_t‖_∞ per step); a step commits only when every |δ_d|, ‖e_t‖_∞ and
B_d + |α_d δ_d| ‖e_t‖_∞ are within the limit, else it returns UNSAFE having changed nothing
(but a sync) and the caller takes the grouped kernel's exact step. θ̃ is stored (n, D).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numba as nb
import numpy as np

from horde._state import FlatState, prefixed, restore_array, saved_int
from horde.learners._gq_kernels import ALPHA, GAMMA_T, GAMMA_TP1, LAM, RHO, R, Z

OK = -1
UNSAFE = -10
RENORM_LOW = 2.0**-10  # synchronise before C would fall below this (or rise above 1/this)
RENORM_HIGH = 2.0**10
LAZY_SYNC_INTERVAL = 256  # every weight is brought up to date exactly at least this often
_FACTOR_LOW = 2.0**-500  # a lazy step's γλρ within [this, 1/this] (after a sync)


@nb.njit(cache=True, boundscheck=False)
def lazy_resync(theta_t, u, scale, u_sums, run_sum, alpha, group, bound):
    """θ̃ ← θ̃ + α u S, S ← 0, u ← C u, C ← 1; exact Σu, Σu², max u; B_d = max_i |θ_d[i]|."""
    n, n_demons = theta_t.shape
    n_groups = u.shape[0]
    coef = np.empty(n_demons)
    for d in range(n_demons):
        coef[d] = alpha[d] * run_sum[d]
        bound[d] = 0.0
    ucol = np.empty(n_demons)
    for i in range(n):
        row = theta_t[i]
        for d in range(n_demons):
            ucol[d] = u[group[d], i]
        for d in range(n_demons):
            v = row[d] + ucol[d] * coef[d]
            row[d] = v
            bound[d] = max(bound[d], abs(v))
    for d in range(n_demons):
        run_sum[d] = 0.0
    for g in range(n_groups):
        c = scale[g]
        s1 = 0.0
        s2 = 0.0
        mx = 0.0
        ug = u[g]
        for i in range(n):
            v = ug[i] * c
            ug[i] = v
            s1 += v
            s2 += v * v
            if v > mx:
                mx = v
        scale[g] = 1.0
        u_sums[0, g] = s1
        u_sums[1, g] = s2
        u_sums[2, g] = mx


@nb.njit(cache=True, boundscheck=False)
def lazy_step(
    theta_t, u, scale, u_sums, run_sum, bound, group, factor, restart, phi_idx, pbar_idx, params,
    limit, norms_out, delta_out,
):  # fmt: skip
    """One lazy step (module docstring); returns OK or UNSAFE (then nothing was changed).

    factor: (G,) c_t = γ_t λ ρ_t of each group. restart: (G,) bool, the groups whose c_t = 0
    (their factor is then ignored): e_t = φ_t, so u ← 0 and C ← 1 at commit; the caller has
    synchronised (S = 0), so θ does not depend on u there. params: GQLambda's parameter rows
    (row GAMMA_T receives γ_{t+1} at commit).
    """
    params_r, params_z, params_gtp1 = params[R], params[Z], params[GAMMA_TP1]
    gamma_t, alpha = params[GAMMA_T], params[ALPHA]
    n_demons = theta_t.shape[1]
    n_groups = u.shape[0]
    k = phi_idx.shape[0]
    kb = pbar_idx.shape[0]
    new_scale = np.empty(n_groups)
    u_phi = np.zeros(n_groups)
    u_pbar = np.zeros(n_groups)
    e_norms = np.empty((3, n_groups))
    new_sums = np.empty((3, n_groups))
    for g in range(n_groups):
        fresh = restart[g]
        ns = 1.0 if fresh else scale[g] * factor[g]
        new_scale[g] = ns
        ug = u[g]
        inv = 1.0 / ns
        s1 = 0.0 if fresh else u_sums[0, g]
        s2 = 0.0 if fresh else u_sums[1, g]
        mx = 0.0 if fresh else u_sums[2, g]
        for j in range(k):
            old = 0.0 if fresh else ug[phi_idx[j]]
            u_phi[g] += old
            new = old + inv
            s1 += inv
            s2 += new * new - old * old
            if new > mx:
                mx = new
        if not fresh:
            for j in range(kb):
                u_pbar[g] += ug[pbar_idx[j]]
        new_sums[0, g] = s1
        new_sums[1, g] = s2
        new_sums[2, g] = mx
        e_norms[0, g] = ns * s1
        e_norms[1, g] = ns * np.sqrt(max(s2, 0.0))
        e_norms[2, g] = ns * mx
    th_phi = np.zeros(n_demons)
    th_pbar = np.zeros(n_demons)
    for j in range(k):
        row = theta_t[phi_idx[j]]
        for d in range(n_demons):
            th_phi[d] += row[d]
    for j in range(kb):
        row = theta_t[pbar_idx[j]]
        for d in range(n_demons):
            th_pbar[d] += row[d]
    safe = True
    for d in range(n_demons):
        g = group[d]
        coef = alpha[d] * run_sum[d]
        gd = params_gtp1[d]
        delta = (
            params_r[d]
            + (1.0 - gd) * params_z[d]
            + gd * (th_pbar[d] + coef * u_pbar[g])
            - (th_phi[d] + coef * u_phi[g])
        )
        delta_out[d] = delta
        einf = e_norms[2, g]
        step_inf = abs(alpha[d] * delta) * einf
        if not (abs(delta) <= limit and einf <= limit and bound[d] + step_inf <= limit):
            safe = False
    if not safe:
        return UNSAFE
    # commit: θ̃ on φ_t's rows, u, C, S, the bounds, the norms, γ_t
    sub = th_phi  # reuse: α_d S_{d,t−1} / C_t
    for d in range(n_demons):
        sub[d] = alpha[d] * run_sum[d] / new_scale[group[d]]
    for j in range(k):
        row = theta_t[phi_idx[j]]
        for d in range(n_demons):
            row[d] -= sub[d]
    for g in range(n_groups):
        ns = new_scale[g]
        inv = 1.0 / ns
        ug = u[g]
        if restart[g]:
            ug[:] = 0.0
        for j in range(k):
            ug[phi_idx[j]] += inv
        u_sums[0, g] = new_sums[0, g]
        u_sums[1, g] = new_sums[1, g]
        u_sums[2, g] = new_sums[2, g]
        scale[g] = ns
    for d in range(n_demons):
        g = group[d]
        delta = delta_out[d]
        run_sum[d] += delta * new_scale[g]
        a = abs(alpha[d] * delta)
        norms_out[0, d] = a * e_norms[0, g]
        norms_out[1, d] = a * e_norms[1, g]
        norms_out[2, d] = a * e_norms[2, g]
        bound[d] += a * e_norms[2, g]
        gamma_t[d] = params_gtp1[d]
    return OK


@nb.njit(cache=True, boundscheck=False)
def lazy_predict(theta_t, u, run_sum, alpha, group, idx, val, has_val, out):
    """θ_dᵀφ for a shared sparse φ without synchronising: Σ_i v_i (θ̃_d[i] + α_d u[i] S_d)."""
    n_demons = theta_t.shape[1]
    n_groups = u.shape[0]
    u_phi = np.zeros(n_groups)
    for d in range(n_demons):
        out[d] = 0.0
    for j in range(idx.shape[0]):
        v = val[j] if has_val else 1.0
        row = theta_t[idx[j]]
        for d in range(n_demons):
            out[d] += v * row[d]
        for g in range(n_groups):
            u_phi[g] += v * u[g, idx[j]]
    for d in range(n_demons):
        out[d] += alpha[d] * run_sum[d] * u_phi[group[d]]


_ARRAYS = ("theta_t", "u", "scale", "u_sums", "run_sum", "bound")


class LazyState:
    """θ̃ (n, D), u (G, n), C (G,), Σu/Σu²/max u (3, G), S (D,), B (D,); see the module."""

    def __init__(self, n_demons: int, n_features: int, n_groups: int, interval: int) -> None:
        self.theta_t = np.zeros((n_features, n_demons))
        self.u = np.zeros((n_groups, n_features))
        self.scale = np.ones(n_groups)
        self.u_sums = np.zeros((3, n_groups))
        self.run_sum = np.zeros(n_demons)
        self.bound = np.zeros(n_demons)
        self.interval = interval
        self.since_sync = 0
        self.n_syncs = 0  # synchronisations so far (read by the benchmark)

    def get_state(self) -> FlatState:
        """Copies of the lazy arrays as they are (not synchronised: a sync rounds differently
        from the steps that would have come) and the steps since the last sync."""
        arrays = {name: getattr(self, name).copy() for name in _ARRAYS}
        return prefixed("lazy", {**arrays, "since_sync": self.since_sync})

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Load what :meth:`get_state` returned (a ValueError naming a key that does not fit)."""
        for name in _ARRAYS:
            restore_array(state, f"lazy/{name}", getattr(self, name))
        self.since_sync = saved_int(state, "lazy/since_sync")

    def load(self, theta: np.ndarray, traces: np.ndarray, alpha, group) -> None:
        """Take θ (D, n) and the groups' traces e (G, n) as the state (S = 0, C = 1)."""
        self.theta_t[...] = theta.T
        self.u[...] = traces
        self.scale.fill(1.0)
        self.run_sum.fill(0.0)
        self.resync(alpha, group)

    def step(self, params, groups, leaders, phi_idx, pbar_idx, limit, norms, delta) -> int:
        """One lazy step after :meth:`load`; UNSAFE means: take the dense step instead."""
        alpha = params[ALPHA]
        factor = params[GAMMA_T, leaders] * params[LAM, leaders] * params[RHO, leaders]
        new_scale = self.scale * factor
        restart = factor == 0.0
        if (
            self.since_sync >= self.interval
            or restart.any()
            or not (new_scale.min() >= RENORM_LOW and new_scale.max() <= RENORM_HIGH)
        ):
            self.resync(alpha, groups)
            factor[restart] = 1.0  # the kernel restarts these traces when the step commits
            if not (factor.min() >= _FACTOR_LOW and factor.max() <= 1.0 / _FACTOR_LOW):
                return UNSAFE  # 1/C would lose range: this step is the dense one
        status = lazy_step(
            self.theta_t, self.u, self.scale, self.u_sums, self.run_sum, self.bound, groups,
            factor, restart, phi_idx, pbar_idx, params, limit, norms, delta,
        )  # fmt: skip
        if status != UNSAFE:
            self.since_sync += 1
        return int(status)

    def resync(self, alpha, group) -> None:
        lazy_resync(
            self.theta_t, self.u, self.scale, self.u_sums, self.run_sum, alpha, group, self.bound
        )
        self.since_sync = 0
        self.n_syncs += 1

    def store(self, theta: np.ndarray, traces: np.ndarray, alpha, group) -> None:
        """Synchronise and write θ (D, n) and the traces e = C u (G, n)."""
        self.resync(alpha, group)
        theta[...] = self.theta_t.T
        traces[...] = self.u
