"""Fused numba kernel for one Autostep true online GQ(λ) step of every demon (private; see
:mod:`horde.learners.autostep`).

Three passes per demon row: pass 1 forms the dot products (θᵀφ_t, θᵀφ̄_{t+1}, Δθ_{t−1}ᵀφ_t,
e_{t−1}ᵀφ_t, e^w_{t−1}ᵀφ_t, wᵀφ_t, wᵀē_t); pass 2, which needs δ_t, adapts every step size and
sums the normaliser Σ α_i u_i; pass 3 divides by M and writes the traces, θ, w and h.
Sparse features are scattered into dense scratch rows and cleared afterwards (repeats summed).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from horde.learners._true_online_kernels import _begin, _demon_rows, _dots, _end, _finish_demon


@nb.njit(cache=True, boundscheck=False)
def autostep_step(state, phi, phi_idx, pbar, pbar_idx, mode, scratch, params, norms_out, delta_out):
    """One Autostep true online GQ(λ) step for all demons, in place; returns as
    true_online_step. state: (9, D, n), rows θ, w, e, ē, e^w, Δθ, α (step sizes), h, v.
    params: (11, D), rows ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}, γ_t, η, λ, μ, 1/τ, α_max, ρ_max
    (ρ is truncated at ρ_max in the traces)."""
    step_size, h_all, v_all = state[6], state[7], state[8]  # α, h, v
    n_demons, n = state.shape[1], state.shape[2]
    f_phi, f_pbar = _begin(phi, phi_idx, pbar, pbar_idx, mode, scratch)
    # ρ_t, r_{t+1}, z_{t+1}, γ_{t+1}, γ_t: the transition, rows 0 to 4 in both kernels
    rho, r, z, g_tp1, gamma_t = params[0], params[1], params[2], params[3], params[4]
    eta_all, lam, mu_all, inv_tau, alpha_max = params[5], params[6], params[7], params[8], params[9]
    rho_max = params[10]
    bad = -1
    for d in range(n_demons):
        x, xb, th, wd, ed, ebd, ewd, dth = _demon_rows(state, f_phi, f_pbar, d)
        al = step_size[d]
        hd = h_all[d]
        vd = v_all[d]
        lam_d = lam[d]
        c = gamma_t[d] * lam_d * min(rho[d], rho_max[d])
        g = g_tp1[d]
        # Pass 1: the dot products (ē_t formed but not stored).
        th_phi, th_pbar, dth_phi, e_phi, ew_phi, w_phi, w_ebar = _dots(
            x, xb, th, wd, ed, ewd, dth, ebd, c, n
        )
        delta = r[d] + (1.0 - g) * z[d] + g * th_pbar - th_phi
        # Pass 2: Autostep, with the old α in v's update, then the normaliser's sum.
        mu = mu_all[d]
        itau = inv_tau[d]
        m_sum = 0.0
        for j in range(n):
            xj = x[j]
            eb = xj + c * ebd[j]
            ebd[j] = eb
            u = eb * (xj - g * xb[j])
            grad = delta * eb * hd[j]
            ag = abs(grad)
            vn = max(ag, vd[j] + itau * al[j] * u * (ag - vd[j]))
            vd[j] = vn
            an = al[j]
            if vn > 0.0:
                an = an * np.exp(mu * grad / vn)
            al[j] = an
            m_sum += an * u
        inv_m = 1.0 / max(m_sum, 1.0)
        eta = eta_all[d]
        k_e = 1.0 - c * e_phi  # e_t = c e_{t−1} + k_e α∘φ_t
        k_ew = eta * (1.0 - c * ew_phi)  # e^w_t = c e^w_{t−1} + k_ew α∘φ_t
        k_delta = delta + dth_phi
        k_bar = g * (1.0 - lam_d) * w_ebar
        k_w = eta * w_phi
        a_max = alpha_max[d]
        # Pass 3: α ← min(α / M, α_max); write e, e^w, θ, w, h; ‖Δθ‖.
        n1 = n2 = ninf = flag = 0.0
        for j in range(n):
            xj = x[j]
            aj = min(al[j] * inv_m, a_max)
            al[j] = aj
            a_phi = aj * xj
            en = c * ed[j] + k_e * a_phi
            ed[j] = en
            ewn = c * ewd[j] + k_ew * a_phi
            ewd[j] = ewn
            step = k_delta * en - dth_phi * a_phi - k_bar * aj * xb[j]
            dth[j] = step
            tn = th[j] + step
            th[j] = tn
            wn = wd[j] + (delta * ewn - k_w * a_phi)
            wd[j] = wn
            eb = ebd[j]
            hd[j] = hd[j] * max(1.0 - aj * eb * xj, 0.0) + aj * delta * eb
            s_abs = abs(step)
            n1 += s_abs
            n2 += step * step
            ninf = max(ninf, s_abs)
            flag += (tn - tn) + (wn - wn) + (aj - aj)
        bad = _finish_demon(norms_out, delta_out, d, n1, n2, ninf, delta, flag, bad, f_phi, f_pbar)
    _end(f_phi, f_pbar, gamma_t, g_tp1)
    return bad
