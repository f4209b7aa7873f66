"""The fused numba kernel of one gradient tree-backup / Retrace step with a gradient
correction (private; see :mod:`horde.learners.bounded`).

It is :func:`horde.learners._gq_kernels.gq_step` with two changes, and reuses that module's
helpers and per-demon row block: the trace ratio row (``RHO``) holds κ_t / λ (π(a_t|s_t) or
min(1, ρ_t)), so e_t = φ_t + γ_t λ (κ_t/λ) e_{t−1}; and θ first receives the pending part
p_{t−1} κ_t φ_t of the previous correction (θ'_t = θ_t + p_{t−1} κ_t φ_t, the θ of Touati et
al. that δ_t uses), then

.. code-block:: text

    Δθ_t = p_{t−1} κ_t φ_t + (α δ_t e_t − p_t φ̄_{t+1}),   p_t = α γ_{t+1} (w_tᵀ e_t)

(GQ(λ) has γ_{t+1} (1 − λ) in p_t's place and no pending part). No ``fastmath``: sums run in
loop order, so the bits do not depend on the CPU.

**Transactions** as in gq_step, with the carried bounds T ≥ Σ|θ|, W ≥ Σ|w|, E ≥ ‖e_{t−1}‖_1,
X = ‖φ_t‖_1, B = ‖φ̄_{t+1}‖_1, c = γ_t κ_t and P = |p_{t−1} κ_t|:

.. code-block:: text

    Σ|θ'_t|        ≤ T + P X                                =: T'
    ‖e_t‖_1        ≤ X + |c| E                              =: Ê
    |δ_t|          ≤ |r| + |1 − γ| |z| + γ T' B + T' X      =: δ̂
    |w_tᵀe_t|      ≤ W Ê,     |p_t| ≤ α γ W Ê
    Σ|θ_{t+1}|     ≤ T' + α (δ̂ Ê + γ W Ê B)
    Σ|w_{t+1}|     ≤ W + α η (δ̂ Ê + W X · X)

A row whose bounds pass the limit is computed exactly first, without stores; with
``on_divergence="raise"`` nothing (θ, w, e, p, γ_t) is written when any row diverges.
"""

from __future__ import annotations

import numba as nb

from horde.learners import _gq_kernels as gk
from horde.learners._gq_kernels import (
    ALPHA,
    CHECKED,
    DIVERGED,
    ETA,
    FAST,
    GAMMA_TP1,
    OK,
    RESET_DIVERGED,
    SUM_E,
    SUM_THETA,
    SUM_W,
    SUMS_UNKNOWN,
    R,
    Z,
)


@nb.njit(cache=True, inline="always")
def _row_safe(guard, params, d, x1, b1, c, pk, limit):
    """True when the module docstring's bounds prove demon d's step finite and ≤ limit."""
    t1 = guard[SUM_THETA, d] + abs(pk) * x1
    w1 = guard[SUM_W, d]
    en1 = x1 + abs(c) * guard[SUM_E, d]
    g = params[GAMMA_TP1, d]
    a = params[ALPHA, d]
    delta_hat = abs(params[R, d]) + abs(1.0 - g) * abs(params[Z, d]) + g * t1 * b1 + t1 * x1
    w_e_hat = w1 * en1
    th1 = t1 + a * (delta_hat * en1 + g * w_e_hat * b1)
    wn1 = w1 + a * params[ETA, d] * (delta_hat * en1 + w1 * x1 * x1)
    return (
        t1 <= limit
        and en1 <= limit
        and delta_hat <= limit
        and w_e_hat <= limit
        and a * g * w_e_hat <= limit
        and th1 <= limit
        and wn1 <= limit
    )


@nb.njit(cache=True, boundscheck=False, inline="always")
def _dots(th, wd, ed, x, xb, c, pk, n):
    """Pass 1: θ'ᵀφ_t, θ'ᵀφ̄_{t+1}, wᵀφ_t, wᵀe_t with θ' = θ + pk φ_t and e_t = φ_t + c e_{t−1}
    formed on the fly, not stored."""
    th_phi = 0.0
    th_pbar = 0.0
    w_phi = 0.0
    w_e = 0.0
    for j in range(n):
        xj = x[j]
        wj = wd[j]
        tj = th[j] + pk * xj
        th_phi += tj * xj
        th_pbar += tj * xb[j]
        w_phi += wj * xj
        w_e += wj * (xj + c * ed[j])
    return th_phi, th_pbar, w_phi, w_e


@nb.njit(cache=True, boundscheck=False, inline="always")
def _row_finite(th, wd, ed, x, xb, c, pk, n, a_delta, p_new, ae_delta, ae_wphi, limit):
    """Pass 2 without stores: True when the row's e_t, θ_{t+1}, w_{t+1} are all ≤ limit."""
    for j in range(n):
        xj = x[j]
        en = xj + c * ed[j]
        tn = th[j] + (pk * xj + (a_delta * en - p_new * xb[j]))
        wn = wd[j] + (ae_delta * en - ae_wphi * xj)
        if not (abs(en) <= limit and abs(tn) <= limit and abs(wn) <= limit):
            return False
    return True


@nb.njit(cache=True, boundscheck=False, inline="always")
def _write_row(th, wd, ed, x, xb, c, pk, n, a_delta, p_new, ae_delta, ae_wphi, dth_row):
    """Pass 2: write e_t, θ_{t+1}, w_{t+1}, and Δθ into dth_row."""
    for j in range(n):
        xj = x[j]
        en = xj + c * ed[j]
        ed[j] = en
        dth = pk * xj + (a_delta * en - p_new * xb[j])
        th[j] = th[j] + dth
        wd[j] = wd[j] + (ae_delta * en - ae_wphi * xj)
        dth_row[j] = dth


@nb.njit(cache=True, inline="always")
def _coefs(params, d, th_phi, th_pbar, w_phi, w_e):
    """δ_t, α δ_t, p_t = α γ_{t+1} (w_tᵀe_t), α η δ_t and α η (w_tᵀφ_t) of demon d."""
    g = params[GAMMA_TP1, d]
    delta = params[R, d] + (1.0 - g) * params[Z, d] + g * th_pbar - th_phi
    a = params[ALPHA, d]
    ae = a * params[ETA, d]
    return delta, a * delta, a * g * w_e, ae * delta, ae * w_phi


@nb.njit(cache=True, boundscheck=False)
def bounded_step(state, phi, phi_idx, pbar, pbar_idx, mode, scratch, rows, pending, limit, deltas):
    """One step of every demon, transactional; arguments as gq_step's, and ``pending`` (D,):
    p_{t−1} on entry, p_t on return (0 for a reset demon). Returns as gq_step."""
    not_finite = gk._feature_l1(phi, phi_idx, pbar, pbar_idx, mode, scratch)
    if not_finite != OK:
        return not_finite
    theta, w, e = state[0], state[1], state[2]
    n_demons, n = theta.shape
    phi_sparse, phi_has_val, pbar_sparse, pbar_has_val, _ = gk._mode_bits(mode)
    params, guard, status, norms_out = gk._row_blocks(rows)
    ratio, _, _, g_tp1, gamma_t, alpha, eta, lam = gk._param_rows(params)
    sp_phi, sp_pbar, dth_row, phi_l1, pbar_l1 = gk._scratch_rows(scratch, n)
    phi_rows = phi_idx.shape[0] if phi_sparse else phi.shape[0]
    pbar_rows = pbar_idx.shape[0] if pbar_sparse else pbar.shape[0]
    gk._shared_row(sp_phi, phi_idx, phi, phi_has_val, phi_sparse, phi_rows, 1)
    gk._shared_row(sp_pbar, pbar_idx, pbar, pbar_has_val, pbar_sparse, pbar_rows, 1)
    if (mode & SUMS_UNKNOWN) != 0:
        for d in range(n_demons):
            guard[SUM_THETA, d] = gk._sum_abs(theta[d])
            guard[SUM_W, d] = gk._sum_abs(w[d])
            guard[SUM_E, d] = gk._sum_abs(e[d])
    # Phase 1, nothing written: bound every row; compute the unbounded ones exactly.
    first_bad = -1
    for d in range(n_demons):
        rp = 0 if phi_rows == 1 else d
        rb = 0 if pbar_rows == 1 else d
        c = gamma_t[d] * lam[d] * ratio[d]
        pk = pending[d] * (lam[d] * ratio[d])
        if _row_safe(guard, params, d, phi_l1[rp], pbar_l1[rb], c, pk, limit):
            status[d] = FAST
            continue
        x = gk._demon_row(phi, sp_phi, phi_idx, phi_has_val, phi_sparse, phi_rows, d)
        xb = gk._demon_row(pbar, sp_pbar, pbar_idx, pbar_has_val, pbar_sparse, pbar_rows, d)
        th, wd, ed = theta[d], w[d], e[d]
        th_phi, th_pbar, w_phi, w_e = _dots(th, wd, ed, x, xb, c, pk, n)
        delta, a_delta, p_new, ae_delta, ae_wphi = _coefs(params, d, th_phi, th_pbar, w_phi, w_e)
        ok = abs(delta) <= limit and abs(w_e) <= limit and abs(p_new) <= limit
        ok = ok and _row_finite(
            th, wd, ed, x, xb, c, pk, n, a_delta, p_new, ae_delta, ae_wphi, limit
        )
        first_bad = gk._record_check(guard, d, ok, th_phi, th_pbar, w_phi, w_e, first_bad)
        if phi_sparse:
            gk._scatter_row(sp_phi, phi_idx, phi, phi_has_val, phi_rows, d, 0)
        if pbar_sparse:
            gk._scatter_row(sp_pbar, pbar_idx, pbar, pbar_has_val, pbar_rows, d, 0)
    if first_bad >= 0 and (mode & RESET_DIVERGED) == 0:
        gk._shared_row(sp_phi, phi_idx, phi, phi_has_val, phi_sparse, phi_rows, 0)
        gk._shared_row(sp_pbar, pbar_idx, pbar, pbar_has_val, pbar_sparse, pbar_rows, 0)
        return first_bad
    # Phase 2: write every row.
    broken = False
    for d in range(n_demons):
        th, wd, ed = theta[d], w[d], e[d]
        if status[d] == DIVERGED:
            th[:] = 0.0
            wd[:] = 0.0
            ed[:] = 0.0
            pending[d] = 0.0
            gk._reset_outputs(guard, norms_out, deltas, d, True)
            continue
        rp = 0 if phi_rows == 1 else d
        rb = 0 if pbar_rows == 1 else d
        x = gk._demon_row(phi, sp_phi, phi_idx, phi_has_val, phi_sparse, phi_rows, d)
        xb = gk._demon_row(pbar, sp_pbar, pbar_idx, pbar_has_val, pbar_sparse, pbar_rows, d)
        c = gamma_t[d] * lam[d] * ratio[d]
        pk = pending[d] * (lam[d] * ratio[d])
        if status[d] == CHECKED:
            th_phi, th_pbar, w_phi, w_e = gk._kept_dots(guard, d)
        else:
            th_phi, th_pbar, w_phi, w_e = _dots(th, wd, ed, x, xb, c, pk, n)
        delta, a_delta, p_new, ae_delta, ae_wphi = _coefs(params, d, th_phi, th_pbar, w_phi, w_e)
        _write_row(th, wd, ed, x, xb, c, pk, n, a_delta, p_new, ae_delta, ae_wphi, dth_row)
        n1, n2, ninf = gk._norms(dth_row)
        deltas[d] = delta
        pending[d] = p_new
        norms_out[0, d] = n1
        norms_out[1, d] = n2
        norms_out[2, d] = ninf
        if status[d] == FAST:  # bounds carried forward at O(1), as in gq_step
            x1 = phi_l1[rp]
            en1 = x1 + abs(c) * guard[SUM_E, d]
            guard[SUM_THETA, d] += n1
            guard[SUM_E, d] = en1
            guard[SUM_W, d] += abs(alpha[d] * eta[d]) * (abs(delta) * en1 + abs(w_phi) * x1)
            broken = broken or not (n1 <= limit and abs(delta) <= limit)
        else:
            guard[SUM_THETA, d] = gk._sum_abs(th)
            guard[SUM_W, d] = gk._sum_abs(wd)
            guard[SUM_E, d] = gk._sum_abs(ed)
        if phi_sparse:
            gk._scatter_row(sp_phi, phi_idx, phi, phi_has_val, phi_rows, rp, 0)
        if pbar_sparse:
            gk._scatter_row(sp_pbar, pbar_idx, pbar, pbar_has_val, pbar_rows, rb, 0)
    gk._shared_row(sp_phi, phi_idx, phi, phi_has_val, phi_sparse, phi_rows, 0)
    gk._shared_row(sp_pbar, pbar_idx, pbar, pbar_has_val, pbar_sparse, pbar_rows, 0)
    for d in range(n_demons):
        gamma_t[d] = 0.0 if status[d] == DIVERGED else g_tp1[d]
    if broken:
        return gk.BOUND_BROKEN
    return first_bad
