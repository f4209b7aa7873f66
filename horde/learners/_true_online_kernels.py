"""Fused numba kernel for one true online GQ(λ) step of every demon (private; see
:mod:`horde.learners.true_online`).

Two passes per demon row over θ, w, e, ē, e^w, Δθ: pass 1 forms the seven dot products the
step needs (ē_t built on the fly), pass 2 writes every row and ‖Δθ‖. Sparse features are
scattered into a dense scratch row and cleared afterwards (repeated indices summed).
"""

from __future__ import annotations

import numba as nb
import numpy as np

# sign 1 adds a sparse row into a dense buffer, sign 0 clears what it wrote (GQ's own helper)
from horde.learners._gq_kernels import _fill as _scatter


@nb.njit(cache=True, inline="always")
def _feature_arg(floats, idx, buf, mode, sparse_bit, values_bit):
    """(floats: dense rows or sparse values, indices, scratch row, sparse?, has values?, row
    count, 1 meaning shared by all): one feature argument as the helpers below take it."""
    sparse = (mode & sparse_bit) != 0
    rows = idx.shape[0] if sparse else floats.shape[0]
    return (floats, idx, buf, sparse, (mode & values_bit) != 0, rows)


@nb.njit(cache=True, inline="always")
def _scatter_shared(f, sign):
    if f[3] and f[5] == 1:
        _scatter(f[2], f[1], f[0], f[4], 0, sign)


@nb.njit(cache=True, inline="always")
def _demon_features(f, d):
    """Demon d's feature vector (a per-demon sparse row scattered: clear with _clear_demon)."""
    if f[3]:
        if f[5] != 1:
            _scatter(f[2], f[1], f[0], f[4], d, 1)
        return f[2]
    return f[0][0 if f[5] == 1 else d]


@nb.njit(cache=True, inline="always")
def _clear_demon(f, d):
    if f[3] and f[5] != 1:
        _scatter(f[2], f[1], f[0], f[4], d, 0)


@nb.njit(cache=True, inline="always")
def _begin(phi, phi_idx, pbar, pbar_idx, mode, scratch):
    """φ_t and φ̄_{t+1} as :func:`_feature_arg` tuples, their shared sparse rows scattered."""
    f_phi = _feature_arg(phi, phi_idx, scratch[0], mode, 1, 2)
    f_pbar = _feature_arg(pbar, pbar_idx, scratch[1], mode, 4, 8)
    _scatter_shared(f_phi, 1)
    _scatter_shared(f_pbar, 1)
    return f_phi, f_pbar


@nb.njit(cache=True, inline="always")
def _demon_rows(state, f_phi, f_pbar, d):
    x = _demon_features(f_phi, d)
    xb = _demon_features(f_pbar, d)
    return x, xb, state[0, d], state[1, d], state[2, d], state[3, d], state[4, d], state[5, d]


@nb.njit(cache=True, inline="always")
def _dots(x, xb, th, wd, ed, ewd, dth, ebd, c, n):
    """Pass 1 of both true online kernels: θᵀφ_t, θᵀφ̄_{t+1}, Δθ_{t−1}ᵀφ_t, e_{t−1}ᵀφ_t,
    e^w_{t−1}ᵀφ_t, wᵀφ_t and wᵀē_t, with ē_t = φ_t + c ē_{t−1} formed but not stored."""
    th_phi = th_pbar = dth_phi = e_phi = ew_phi = w_phi = w_ebar = 0.0
    for j in range(n):
        xj = x[j]
        wj = wd[j]
        th_phi += th[j] * xj
        th_pbar += th[j] * xb[j]
        dth_phi += dth[j] * xj
        e_phi += ed[j] * xj
        ew_phi += ewd[j] * xj
        w_phi += wj * xj
        w_ebar += wj * (xj + c * ebd[j])
    return th_phi, th_pbar, dth_phi, e_phi, ew_phi, w_phi, w_ebar


@nb.njit(cache=True, inline="always")
def _finish_demon(norms_out, delta_out, d, n1, n2, ninf, delta, flag, bad, f_phi, f_pbar):
    """Store demon d's δ and ‖Δθ‖, clear its sparse rows; the first non-finite demon so far
    (-1: none), flag being 0 unless a new weight is inf or NaN."""
    delta_out[d] = delta
    norms_out[0, d] = n1
    norms_out[1, d] = np.sqrt(n2)
    norms_out[2, d] = ninf
    _clear_demon(f_phi, d)
    _clear_demon(f_pbar, d)
    if bad < 0 and not np.isfinite(flag + delta * 0.0):
        return d
    return bad


@nb.njit(cache=True, inline="always")
def _end(f_phi, f_pbar, gamma_t, g_tp1):
    _scatter_shared(f_phi, 0)
    _scatter_shared(f_pbar, 0)
    for d in range(gamma_t.shape[0]):
        gamma_t[d] = g_tp1[d]


@nb.njit(cache=True, boundscheck=False)
def true_online_step(
    state, phi, phi_idx, pbar, pbar_idx, mode, scratch, params, norms_out, delta_out
):
    """One true online GQ(λ) step for all demons, in place; returns -1, or the first demon
    whose new weights (or δ) are not finite.

    state: (6, D, n), rows θ, w, e, ē, e^w, Δθ (θ_t − θ_{t−1} on entry, θ_{t+1} − θ_t on
    exit). Features and mode: :func:`horde.learners.base.kernel_features`. params: (8, D),
    rows ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}, γ_t (receives γ_{t+1}), α, η, λ. scratch: (2, n)
    zeros, returned zeroed. norms_out: (3, D) receives ‖Δθ‖_1, _2, _∞.
    """
    n_demons, n = state.shape[1], state.shape[2]
    f_phi, f_pbar = _begin(phi, phi_idx, pbar, pbar_idx, mode, scratch)
    # ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}, γ_t: the transition, rows 0 to 4 in both kernels
    rho, r, z, g_tp1, gamma_t = params[0], params[1], params[2], params[3], params[4]
    alpha, eta, lam = params[5], params[6], params[7]
    bad = -1
    for d in range(n_demons):
        x, xb, th, wd, ed, ebd, ewd, dth = _demon_rows(state, f_phi, f_pbar, d)
        lam_d = lam[d]
        c = gamma_t[d] * lam_d * rho[d]
        # Pass 1: the dot products (ē_t formed but not stored).
        th_phi, th_pbar, dth_phi, e_phi, ew_phi, w_phi, w_ebar = _dots(
            x, xb, th, wd, ed, ewd, dth, ebd, c, n
        )
        g = g_tp1[d]
        delta = r[d] + (1.0 - g) * z[d] + g * th_pbar - th_phi
        a = alpha[d]
        beta = a * eta[d]
        k_e = a * (1.0 - c * e_phi)  # e_t = c e_{t−1} + k_e φ_t
        k_ew = beta * (1.0 - c * ew_phi)  # e^w_t = c e^w_{t−1} + k_ew φ_t
        k_delta = delta + dth_phi  # θ gains (δ_t + Δθ_{t−1}ᵀφ_t) e_t
        k_phi = a * dth_phi  # ... − α (Δθ_{t−1}ᵀφ_t) φ_t
        k_bar = a * g * (1.0 - lam_d) * w_ebar  # ... − α γ_{t+1} (1 − λ) (w_tᵀē_t) φ̄_{t+1}
        k_w = beta * w_phi
        # Pass 2: write every row; the flag stays 0 unless something is inf/NaN.
        n1 = n2 = ninf = flag = 0.0
        for j in range(n):
            xj = x[j]
            en = c * ed[j] + k_e * xj
            ed[j] = en
            ebd[j] = xj + c * ebd[j]
            ewn = c * ewd[j] + k_ew * xj
            ewd[j] = ewn
            step = k_delta * en - k_phi * xj - k_bar * xb[j]
            dth[j] = step
            tn = th[j] + step
            th[j] = tn
            wn = wd[j] + (delta * ewn - k_w * xj)
            wd[j] = wn
            s_abs = abs(step)
            n1 += s_abs
            n2 += step * step
            ninf = max(ninf, s_abs)
            flag += (tn - tn) + (wn - wn)
        bad = _finish_demon(norms_out, delta_out, d, n1, n2, ninf, delta, flag, bad, f_phi, f_pbar)
    _end(f_phi, f_pbar, gamma_t, g_tp1)
    return bad
