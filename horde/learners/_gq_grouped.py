"""Fused numba kernel for GQ(λ) demons that share eligibility traces (private; see
:mod:`horde.learners.gq`, ``trace_groups``).

Demons with equal λ that receive equal ρ_t and γ_t over one shared φ_t have equal traces, so a
group keeps one trace: ê_t(g) = φ_t + c_g ê_{t−1}(g) (c_g = γ_t λ ρ_t, once per group), then
each demon d of group g takes exactly GQ(λ)'s step with e_t = ê_t(g). The traces are computed
into scratch, checked, and copied over the old ones only when the step commits; per demon the
passes are those of :func:`horde.learners._gq_kernels.gq_step` without e (16·D·n bytes per step
in float64, 32·D·n with w, against 48·D·n). The transaction is gq_step's with ‖ê_t‖_1 exact: a
group whose trace passes the limit makes all its demons diverge (and is reset with them); a
demon that diverges on its own is reset to θ = w = 0 and keeps its group's trace.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from horde.learners._gq_kernels import (
    BOUND_BROKEN,
    CHECKED,
    DIVERGED,
    FAST,
    OK,
    RESET_DIVERGED,
    SUM_THETA,
    SUM_W,
    SUMS_UNKNOWN,
    _check_exactly,
    _demon_row,
    _dots,
    _feature_l1,
    _kept_dots,
    _mode_bits,
    _norms,
    _param_rows,
    _reset_outputs,
    _row_blocks,
    _row_safe_en,
    _scatter_row,
    _scratch_rows,
    _shared_row,
    _sum_abs,
)


@nb.njit(cache=True, boundscheck=False, inline="always")
def _grouped_write(th, wd, x, xb, eg, n, a_delta, pbar_coef, ae_delta, ae_wphi, dth_row, use_w):
    if use_w:
        for j in range(n):
            egj = eg[j]
            dth = a_delta * egj - pbar_coef * xb[j]
            th[j] = th[j] + dth
            wd[j] = wd[j] + (ae_delta * egj - ae_wphi * x[j])
            dth_row[j] = dth
    else:  # w ≡ 0, so wᵀê = 0 and Δθ = α δ ê: an axpy (its norms are |α δ| ‖ê‖)
        for j in range(n):
            th[j] = th[j] + a_delta * eg[j]


@nb.njit(cache=True, boundscheck=False)
def gq_step_grouped(
    state, traces, group, leader, phi, phi_idx, pbar, pbar_idx, mode, scratch, rows, limit, deltas
):
    """One GQ(λ) step for all demons with shared traces, transactional; returns as gq_step.

    state: (2, D, n), θ, w. traces: (2, G, n): ê_{t−1} (ê_t once the step commits) and
    scratch. group: (D,) each demon's group; leader: (G,) a member of each group (whose ρ, γ,
    λ stand for the group's). phi, phi_idx: the shared φ_t. Others as in gq_step.
    """
    not_finite = _feature_l1(phi, phi_idx, pbar, pbar_idx, mode, scratch)
    if not_finite != OK:
        return not_finite
    theta = state[0]
    w = state[1]
    e_old = traces[0]
    e_new = traces[1]
    n_demons, n = theta.shape
    n_groups = e_old.shape[0]
    phi_sparse, phi_has_val, pbar_sparse, pbar_has_val, use_w = _mode_bits(mode)
    params, guard, status, norms_out = _row_blocks(rows)
    rho, r, z, g_tp1, gamma_t, alpha, eta, lam = _param_rows(params)
    sp_phi, sp_pbar, dth_row, phi_l1, pbar_l1 = _scratch_rows(scratch, n)
    group_l1 = scratch[3]  # ‖ê_t(g)‖_1 per group
    trace_ok = np.ones(n_groups, dtype=np.bool_)  # every |ê_t(g)_j| within the limit
    pbar_rows = pbar_idx.shape[0] if pbar_sparse else pbar.shape[0]
    _shared_row(sp_phi, phi_idx, phi, phi_has_val, phi_sparse, 1, 1)  # φ_t is shared
    _shared_row(sp_pbar, pbar_idx, pbar, pbar_has_val, pbar_sparse, pbar_rows, 1)
    x = sp_phi if phi_sparse else phi[0]
    # The new traces, into scratch, their ‖·‖_1 and whether any entry passes the limit;
    # trace_norms[:, g] = ‖ê_t(g)‖_1, _2, _∞ (without w, ‖Δθ‖ = |α δ| ‖ê‖).
    trace_norms = np.zeros((3, n_groups))
    for g in range(n_groups):
        lead = leader[g]
        c = gamma_t[lead] * lam[lead] * rho[lead]
        eo = e_old[g]
        en = e_new[g]
        s = 0.0
        for j in range(n):
            v = x[j] + c * eo[j]
            en[j] = v
            s += abs(v)
        group_l1[g] = s
        if not s <= limit:  # only then can an entry pass the limit
            for j in range(n):
                trace_ok[g] = trace_ok[g] and abs(en[j]) <= limit
        if not use_w:
            dth_row[:] = en
            n1, n2, ninf = _norms(dth_row)
            trace_norms[0, g] = n1
            trace_norms[1, g] = n2
            trace_norms[2, g] = ninf
    if (mode & SUMS_UNKNOWN) != 0:
        for d in range(n_demons):
            guard[SUM_THETA, d] = _sum_abs(theta[d])
            guard[SUM_W, d] = _sum_abs(w[d]) if use_w else 0.0
    x1 = phi_l1[0]
    first_bad = -1
    for d in range(n_demons):
        rb = 0 if pbar_rows == 1 else d
        g = group[d]
        en1 = group_l1[g]
        if not trace_ok[g]:
            status[d] = DIVERGED
            if first_bad < 0:
                first_bad = d
            continue
        if _row_safe_en(guard, params, d, en1, x1, pbar_l1[rb], limit):
            status[d] = FAST
            continue
        xb = _demon_row(pbar, sp_pbar, pbar_idx, pbar_has_val, pbar_sparse, pbar_rows, d)
        eg = e_new[g]
        first_bad = _check_exactly(
            guard, params, d, theta[d], w[d], eg, x, xb, 0.0, n, use_w, True, limit, first_bad
        )
        if pbar_sparse:
            _scatter_row(sp_pbar, pbar_idx, pbar, pbar_has_val, pbar_rows, d, 0)
    if first_bad >= 0 and (mode & RESET_DIVERGED) == 0:
        for g in range(n_groups):
            group_l1[g] = 0.0
        _shared_row(sp_phi, phi_idx, phi, phi_has_val, phi_sparse, 1, 0)
        _shared_row(sp_pbar, pbar_idx, pbar, pbar_has_val, pbar_sparse, pbar_rows, 0)
        return first_bad
    broken = False
    for d in range(n_demons):
        th = theta[d]
        wd = w[d]
        if status[d] == DIVERGED:
            th[:] = 0.0
            wd[:] = 0.0
            _reset_outputs(guard, norms_out, deltas, d, False)
            continue
        rb = 0 if pbar_rows == 1 else d
        xb = _demon_row(pbar, sp_pbar, pbar_idx, pbar_has_val, pbar_sparse, pbar_rows, d)
        g = group[d]
        eg = e_new[g]
        lam_d = lam[d]
        if status[d] == CHECKED:
            th_phi, th_pbar, w_phi, w_e = _kept_dots(guard, d)
        else:
            th_phi, th_pbar, w_phi, w_e = _dots(th, wd, eg, x, xb, 0.0, n, use_w, True)
        gd = g_tp1[d]
        delta = r[d] + (1.0 - gd) * z[d] + gd * th_pbar - th_phi
        a = alpha[d]
        a_delta = a * delta
        pbar_coef = a * gd * (1.0 - lam_d) * w_e
        ae = a * eta[d]
        ae_delta = ae * delta
        ae_wphi = ae * w_phi
        _grouped_write(th, wd, x, xb, eg, n, a_delta, pbar_coef, ae_delta, ae_wphi, dth_row, use_w)
        if use_w:
            n1, n2, ninf = _norms(dth_row)
        else:
            scale = abs(a_delta)
            n1 = scale * trace_norms[0, g]
            n2 = scale * trace_norms[1, g]
            ninf = scale * trace_norms[2, g]
        deltas[d] = delta
        norms_out[0, d] = n1
        norms_out[1, d] = n2
        norms_out[2, d] = ninf
        if status[d] == FAST:
            guard[SUM_THETA, d] += n1
            if use_w:
                guard[SUM_W, d] += abs(ae) * (abs(delta) * group_l1[g] + abs(w_phi) * x1)
            broken = broken or not (n1 <= limit and abs(delta) <= limit)
        else:
            guard[SUM_THETA, d] = _sum_abs(th)
            guard[SUM_W, d] = _sum_abs(wd) if use_w else 0.0
        if pbar_sparse:
            _scatter_row(sp_pbar, pbar_idx, pbar, pbar_has_val, pbar_rows, d, 0)
    _shared_row(sp_phi, phi_idx, phi, phi_has_val, phi_sparse, 1, 0)
    _shared_row(sp_pbar, pbar_idx, pbar, pbar_has_val, pbar_sparse, pbar_rows, 0)
    # Commit the traces (a group whose trace diverged restarts from 0) and γ_t (0 for the
    # demons of such a group, which restart as new).
    for d in range(n_demons):
        gamma_t[d] = g_tp1[d] if trace_ok[group[d]] else 0.0
    for g in range(n_groups):
        if trace_ok[g]:
            e_old[g, :] = e_new[g]
        else:
            e_old[g, :] = 0.0
        group_l1[g] = 0.0
    if broken:
        return BOUND_BROKEN
    return first_bad
