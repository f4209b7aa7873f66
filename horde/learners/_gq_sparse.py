"""The O(k) GQ(λ) kernel for λ ≡ 0 and sparse features (private; see :mod:`horde.learners.gq`
and, for the transaction, :mod:`horde.learners._gq_kernels`)."""

from __future__ import annotations

import numba as nb
import numpy as np

from horde.learners._gq_kernels import (
    CHECKED,
    DIVERGED,
    E_SUPPORT_KNOWN,
    FAST,
    RESET_DIVERGED,
    SUM_E,
    SUM_THETA,
    SUM_W,
    SUMS_UNKNOWN,
    _mode_bits,
    _param_rows,
    _reset_outputs,
    _row_blocks,
    _row_safe_en,
    _sum_abs,
    _values_l1,
)


@nb.njit(cache=True, boundscheck=False)
def gq_step_sparse_lam0(
    state, phi, phi_idx, pbar, pbar_idx, mode, prev_idx, scratch, rows, limit, deltas
):
    """The O(k) step when every λ = 0 and φ_t, φ̄_{t+1} are sparse: then e_t = φ_t, so

        θ_{t+1} = θ_t + α [δ_t φ_t − γ_{t+1} (w_tᵀφ_t) φ̄_{t+1}]
        w_{t+1} = w_t + α η (δ_t − w_tᵀφ_t) φ_t

    touch only the active indices. e is cleared on the previous support prev_idx (wholly
    without E_SUPPORT_KNOWN) and φ_t written into it. Δθ is gathered in scratch row 3 so that
    repeated and shared indices count once in the norms. The transaction is gq_step's (a row
    the bounds do not cover is checked on its touched entries; w conservatively, |w_j| +
    |αη(δ − wᵀφ)| ‖φ‖_1). Arguments as in gq_step (phi, pbar: the sparse values).
    """
    theta, w, e = state[0], state[1], state[2]
    n_demons = theta.shape[0]
    params, guard, status, norms_out = _row_blocks(rows)
    _, phi_has_val, _, pbar_has_val, _ = _mode_bits(mode)
    _, r, z, g_tp1, gamma_t, alpha, eta, _ = _param_rows(params)
    dtheta_acc, phi_l1, pbar_l1 = scratch[3], scratch[4], scratch[5]
    _values_l1(phi_idx, phi, phi_has_val, phi_l1)
    _values_l1(pbar_idx, pbar, pbar_has_val, pbar_l1)
    k_phi = phi_idx.shape[1]
    k_pbar = pbar_idx.shape[1]
    if (mode & SUMS_UNKNOWN) != 0:
        for d in range(n_demons):
            guard[SUM_THETA, d] = _sum_abs(theta[d])
            guard[SUM_W, d] = _sum_abs(w[d])
    first_bad = -1
    for pass_ in range(2):  # 0: bound and check, nothing written; 1: write
        if pass_ == 1 and first_bad >= 0 and (mode & RESET_DIVERGED) == 0:
            return first_bad
        for d in range(n_demons):
            rp = 0 if phi_idx.shape[0] == 1 else d
            rb = 0 if pbar_idx.shape[0] == 1 else d
            th = theta[d]
            wd = w[d]
            x1 = phi_l1[rp]
            if pass_ == 0:
                if _row_safe_en(guard, params, d, x1, x1, pbar_l1[rb], limit):  # e_t = φ_t
                    status[d] = FAST
                    continue
            elif status[d] == DIVERGED:
                th[:] = 0.0
                wd[:] = 0.0
                _reset_outputs(guard, norms_out, deltas, d, False)
                continue
            th_phi = 0.0
            w_phi = 0.0
            for i in range(k_phi):
                j = phi_idx[rp, i]
                v = phi[rp, i] if phi_has_val else 1.0
                th_phi += th[j] * v
                w_phi += wd[j] * v
            th_pbar = 0.0
            for i in range(k_pbar):
                v = pbar[rb, i] if pbar_has_val else 1.0
                th_pbar += th[pbar_idx[rb, i]] * v
            g = g_tp1[d]
            delta = r[d] + (1.0 - g) * z[d] + g * th_pbar - th_phi
            a = alpha[d]
            a_delta = a * delta
            k_corr = a * g * w_phi
            w_step = a * eta[d] * (delta - w_phi)
            for i in range(k_phi):
                v = phi[rp, i] if phi_has_val else 1.0
                j = phi_idx[rp, i]
                dtheta_acc[j] += a_delta * v
                if pass_ == 1:
                    wd[j] += w_step * v
            for i in range(k_pbar):
                v = pbar[rb, i] if pbar_has_val else 1.0
                dtheta_acc[pbar_idx[rb, i]] -= k_corr * v
            # Apply Δθ once per index: a repeat finds dtheta_acc[j] already cleared and adds 0.
            n1 = 0.0
            n2 = 0.0
            ninf = 0.0
            ok = abs(delta) <= limit and abs(w_phi) <= limit
            w_reach = abs(w_step) * x1
            for i in range(k_phi + k_pbar):
                j = phi_idx[rp, i] if i < k_phi else pbar_idx[rb, i - k_phi]
                dth = dtheta_acc[j]
                dtheta_acc[j] = 0.0
                tn = th[j] + dth
                if pass_ == 0:
                    ok = ok and abs(tn) <= limit and abs(wd[j]) + w_reach <= limit
                    continue
                th[j] = tn
                adth = abs(dth)
                n1 += adth
                n2 += dth * dth
                ninf = max(ninf, adth)
            if pass_ == 0:
                if ok:
                    status[d] = CHECKED
                else:
                    status[d] = DIVERGED
                    if first_bad < 0:
                        first_bad = d
                continue
            deltas[d] = delta
            norms_out[0, d] = n1
            norms_out[1, d] = np.sqrt(n2)
            norms_out[2, d] = ninf
            guard[SUM_THETA, d] += n1
            guard[SUM_W, d] += w_reach
    # e_t = φ_t: clear the old support, then scatter (repeats summed).
    if (mode & E_SUPPORT_KNOWN) == 0:
        e[:, :] = 0.0
    else:
        for d in range(n_demons):
            rq = 0 if prev_idx.shape[0] == 1 else d
            for i in range(prev_idx.shape[1]):
                e[d, prev_idx[rq, i]] = 0.0
    for d in range(n_demons):
        if status[d] == DIVERGED:  # reset: e stays 0 (it was cleared on the support)
            guard[SUM_E, d] = 0.0
            continue
        rp = 0 if phi_idx.shape[0] == 1 else d
        guard[SUM_E, d] = phi_l1[rp]
        for i in range(k_phi):
            e[d, phi_idx[rp, i]] += phi[rp, i] if phi_has_val else 1.0
    for d in range(n_demons):
        gamma_t[d] = 0.0 if status[d] == DIVERGED else g_tp1[d]
    return first_bad
