"""The GQ(λ) kernel as it was before the transactional check (commit 786b0b6), kept as the
benchmarks' baseline only: ``make bench`` times it against ``GQLambda.update`` on the same
state to measure what the check costs. Not used by the library.

Its original description follows.

Fused numba kernel for one GQ(λ) step of every demon (private; see :mod:`horde.learners.gq`).

One demon row at a time, two passes over its θ, w, e (a row of the three fits in L2 cache):
pass 1 reads them and forms θᵀφ_t, θᵀφ̄_{t+1}, wᵀφ_t and wᵀe_t (e_t built on the fly),
pass 2 writes e_t, θ_{t+1}, w_{t+1} and a finiteness flag, and puts Δθ in a scratch row
(in L1/L2) whose ‖·‖_1, ‖·‖_2, ‖·‖_∞ a vectorised helper takes. Main memory sees each
array read once and written once.

Sparse features are scattered into a dense scratch row (O(k)) and cleared afterwards, so the
inner loops are the dense ones; a shared sparse vector is scattered once per call. Scattering
with ``+=`` sums repeated indices, as :class:`horde.sparse.SparseFeatures` documents.
"""

from __future__ import annotations

import numba as nb
import numpy as np

# Rows of the (N_PARAMS, D) per-demon parameter block that gq.GQLambda packs for the kernels
# (one argument instead of eight: numba's dispatch costs ~0.1 µs per argument).
RHO = 0  # ρ_t, this call's importance-sampling ratio
R = 1  # r_{t+1}
Z = 2  # z_{t+1}
GAMMA_TP1 = 3  # γ_{t+1}, this call's continuation probability
GAMMA_T = 4  # γ_t, the previous call's γ_{t+1} (0 before the first call)
ALPHA = 5  # α
ETA = 6  # η
LAM = 7  # λ
N_PARAMS = 8


@nb.njit(cache=True, inline="always")
def _fill(buf, idx, val, has_val, row, sign):
    # sign = +1 scatters the row into buf; sign = 0 clears what it wrote.
    k = idx.shape[1]
    if sign == 0:
        for i in range(k):
            buf[idx[row, i]] = 0.0
    elif has_val:
        for i in range(k):
            buf[idx[row, i]] += val[row, i]
    else:
        for i in range(k):
            buf[idx[row, i]] += 1.0


# reassoc vectorises the sum; without nnan/ninf, x − x is not folded to 0.
@nb.njit(cache=True, fastmath={"reassoc"})
def _finite(x):
    """True when every entry of the 2-D array x is finite (one pass, no temporaries)."""
    acc = 0.0
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            acc += x[i, j] - x[i, j]
    return acc == 0.0


_ABS_MASK = np.int64(0x7FFFFFFFFFFFFFFF)


@nb.njit(cache=True, fastmath=True)
def _norms(dth):
    # ‖Δθ‖_1, ‖Δθ‖_2, ‖Δθ‖_∞ of one row. A float max reduction does not vectorise in numba,
    # but for non-negative doubles the IEEE bit patterns sort like the values, so the ∞-norm
    # is an integer max over the bits with the sign cleared (which does vectorise).
    # fastmath=True applies to this function only; a NaN here is caught by the caller.
    bits = dth.view(np.int64)
    n1 = 0.0
    n2 = 0.0
    top = np.int64(0)
    for j in range(dth.shape[0]):
        a = abs(dth[j])
        n1 += a
        n2 += a * a
        b = bits[j] & _ABS_MASK
        top = b if b > top else top
    bits[0] = top  # dth is scratch: reuse it to turn the bits back into a float
    return n1, np.sqrt(n2), dth[0]


# reassoc lets the dot products and the flag sum vectorise; no nnan/ninf, so the
# finiteness flag (x − x is NaN exactly when x is not finite) is kept as written.
@nb.njit(cache=True, fastmath={"reassoc", "contract"}, boundscheck=False)
def gq_step_unchecked(
    state,
    phi,
    phi_idx,
    phi_val,
    pbar,
    pbar_idx,
    pbar_val,
    mode,
    scratch,
    params,
    norms_out,
    delta_out,
):
    """One GQ(λ) step for all demons, in place (few arguments: numba's dispatch costs ~0.1 µs
    per argument, which matters at small sizes).

    state: (3, D, n), θ, w, e. phi / pbar: dense (1, n) or (D, n) unless sparse, else
    phi_idx/phi_val (1, k) or (D, k). mode bits: 1 phi sparse, 2 phi has values, 4 phi_bar
    sparse, 8 phi_bar has values. params: (N_PARAMS, D), rows named by RHO … LAM above; after
    the step row GAMMA_T holds γ_{t+1} (also when a demon turned non-finite: the learner is
    then invalid). scratch: (4, n), zeros; rows 0 and 1 receive sparse φ_t and φ̄_{t+1}
    scattered (and are cleared again), row 2 receives a demon's Δθ (row 3 is
    gq_step_sparse_lam0's Δθ accumulator). norms_out: (3, D) receives ‖Δθ‖_1, _2, _∞.

    Returns -1, or -2 / -3 when dense phi / phi_bar is not finite (nothing changed), or the
    first demon whose new weights (or δ) are not finite.
    """
    theta = state[0]
    w = state[1]
    e = state[2]
    n_demons, n = theta.shape
    phi_sparse = (mode & 1) != 0
    phi_has_val = (mode & 2) != 0
    pbar_sparse = (mode & 4) != 0
    pbar_has_val = (mode & 8) != 0
    if not phi_sparse and not _finite(phi):
        return -2
    if not pbar_sparse and not _finite(pbar):
        return -3
    rho = params[RHO]
    r = params[R]
    z = params[Z]
    g_tp1 = params[GAMMA_TP1]
    gamma_t = params[GAMMA_T]
    alpha = params[ALPHA]
    eta = params[ETA]
    lam = params[LAM]
    sp_phi = scratch[0]
    sp_pbar = scratch[1]
    phi_rows = phi_idx.shape[0] if phi_sparse else phi.shape[0]
    pbar_rows = pbar_idx.shape[0] if pbar_sparse else pbar.shape[0]
    if phi_sparse and phi_rows == 1:
        _fill(sp_phi, phi_idx, phi_val, phi_has_val, 0, 1)
    if pbar_sparse and pbar_rows == 1:
        _fill(sp_pbar, pbar_idx, pbar_val, pbar_has_val, 0, 1)
    bad = -1
    for d in range(n_demons):
        rp = 0 if phi_rows == 1 else d
        rb = 0 if pbar_rows == 1 else d
        if phi_sparse:
            if phi_rows != 1:
                _fill(sp_phi, phi_idx, phi_val, phi_has_val, rp, 1)
            x = sp_phi
        else:
            x = phi[rp]
        if pbar_sparse:
            if pbar_rows != 1:
                _fill(sp_pbar, pbar_idx, pbar_val, pbar_has_val, rb, 1)
            xb = sp_pbar
        else:
            xb = pbar[rb]
        th = theta[d]
        wd = w[d]
        ed = e[d]
        lam_d = lam[d]
        c = gamma_t[d] * lam_d * rho[d]
        # Pass 1: the four dot products, with e_t = φ_t + c e_{t−1} formed but not stored.
        th_phi = 0.0
        th_pbar = 0.0
        w_phi = 0.0
        w_e = 0.0
        for j in range(n):
            xj = x[j]
            wj = wd[j]
            th_phi += th[j] * xj
            th_pbar += th[j] * xb[j]
            w_phi += wj * xj
            w_e += wj * (xj + c * ed[j])
        g = g_tp1[d]
        delta = r[d] + (1.0 - g) * z[d] + g * th_pbar - th_phi
        a = alpha[d]
        a_delta = a * delta
        pbar_coef = a * g * (1.0 - lam_d) * w_e  # Δθ's coefficient of φ̄_{t+1}
        ae = a * eta[d]
        ae_delta = ae * delta
        ae_wphi = ae * w_phi
        # Pass 2: write e_t, θ_{t+1}, w_{t+1}; the flag stays 0 unless something is inf/NaN.
        dth_row = scratch[2]
        flag = 0.0
        for j in range(n):
            xj = x[j]
            en = xj + c * ed[j]
            ed[j] = en
            dth = a_delta * en - pbar_coef * xb[j]
            tn = th[j] + dth
            th[j] = tn
            wn = wd[j] + (ae_delta * en - ae_wphi * xj)
            wd[j] = wn
            dth_row[j] = dth
            flag += (tn - tn) + (wn - wn)
        n1, n2, ninf = _norms(dth_row)
        delta_out[d] = delta
        norms_out[0, d] = n1
        norms_out[1, d] = n2
        norms_out[2, d] = ninf
        if bad < 0 and not np.isfinite(flag + delta * 0.0):
            bad = d
        if phi_sparse and phi_rows != 1:
            _fill(sp_phi, phi_idx, phi_val, phi_has_val, rp, 0)
        if pbar_sparse and pbar_rows != 1:
            _fill(sp_pbar, pbar_idx, pbar_val, pbar_has_val, rb, 0)
    if phi_sparse and phi_rows == 1:
        _fill(sp_phi, phi_idx, phi_val, phi_has_val, 0, 0)
    if pbar_sparse and pbar_rows == 1:
        _fill(sp_pbar, pbar_idx, pbar_val, pbar_has_val, 0, 0)
    for d in range(n_demons):
        gamma_t[d] = g_tp1[d]
    return bad
