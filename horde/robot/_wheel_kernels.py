"""Numba kernel for the wheel (:mod:`horde.robot.wheel` documents the physics): one control
period, batched. Between regime changes x = (i, ω) obeys ẋ = A x + c, so
x(τ) = x_ss + e^{Aτ}(x₀ − x_ss) with x_ss = −A⁻¹c, and e^{Aτ} of a 2×2 A has a closed form
(Cayley–Hamilton). The layout of ``p`` (indices below) is ``horde.robot.wheel._param_vector``'s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Indices into the parameter vector p.
(P_V, P_R, P_L, P_KE, P_KT, P_N, P_J, P_B, P_TC, P_TS, P_CPR, P_T, P_BRAKE, P_NCHECK, P_NOISE) = (
    range(15)
)
N_PARAMS = 15

_ROOT_ITERS = 200
_ROOT_TOL_S = 1e-13  # event-time tolerance [s]; ω̇ δt ≲ 1e-10 rad/s
_MAX_SEGMENTS = 64


@njit(cache=True, inline="always")
def _expm2(a11, a12, a21, a22, t):
    """e^{At} for a 2×2 A, written as e^{st}[cosh(dt) I + sinh(dt)/d (A − sI)], s = tr A / 2."""
    s = 0.5 * (a11 + a22)
    m11 = a11 - s
    m22 = a22 - s
    d2 = m11 * m11 + a12 * a21
    if d2 > 0.0:
        d = math.sqrt(d2)
        dt = d * t
        if dt < 1.0:  # sinh(dt)/d keeps its precision where e^{dt} − e^{−dt} would cancel
            es = math.exp(s * t)
            c = es * math.cosh(dt)
            sh = es * math.sinh(dt) / d
        else:  # two exponentials; also avoids 0 · inf when e^{st} → 0 and cosh(dt) → inf
            ep = math.exp((s + d) * t)
            em = math.exp((s - d) * t)
            c = 0.5 * (ep + em)
            sh = 0.5 * (ep - em) / d
    elif d2 < 0.0:
        d = math.sqrt(-d2)
        es = math.exp(s * t)
        c = es * math.cos(d * t)
        sh = es * math.sin(d * t) / d
    else:
        es = math.exp(s * t)
        c = es
        sh = es * t
    return c + sh * m11, sh * a12, sh * a21, c + sh * m22


@njit(cache=True)
def _slip_eval(seg, tau):
    """State and wheel angle at τ of the affine LTI segment; di0, dw0 = x₀ − x_ss."""
    a11, a12, a21, a22, ia21, ia22, iss, wss, di0, dw0 = seg
    e11, e12, e21, e22 = _expm2(a11, a12, a21, a22, tau)
    i = iss + e11 * di0 + e12 * dw0
    w = wss + e21 * di0 + e22 * dw0
    # ∫₀^τ x = x_ss τ + A⁻¹ (e^{Aτ} − I)(x₀ − x_ss); only the ω row is needed.
    gi = (e11 - 1.0) * di0 + e12 * dw0
    gw = e21 * di0 + (e22 - 1.0) * dw0
    angle = wss * tau + ia21 * gi + ia22 * gw
    return i, w, angle


@njit(cache=True)
def _event_g(seg, tau, sgn, coast, i_sign0):
    """Event function: > 0 while slipping in direction sgn with (coast) current of sign i_sign0."""
    i, w, _ = _slip_eval(seg, tau)
    g = w * sgn
    if coast:
        g = min(g, i * i_sign0)
    return g


@njit(cache=True)
def _coulomb_viscous(w0, sgn, k, a, tau):
    """ω and angle at τ of J ω̇ = −b ω − sgn τ_c (k = b/J, a = τ_c/J), valid before ω = 0."""
    if k > 0.0:
        em1 = -math.expm1(-k * tau)  # 1 − e^{−kτ}
        w = w0 * (1.0 - em1) - sgn * (a / k) * em1
        angle = (w0 + sgn * a / k) * em1 / k - sgn * (a / k) * tau
    else:
        w = w0 - sgn * a * tau
        angle = w0 * tau - 0.5 * sgn * a * tau * tau
    return w, angle


@njit(cache=True)
def _advance(i, w, rotate, p):
    """Advance one wheel by one control period; returns (i, ω, wheel angle travelled in rad)."""
    vs, r, ell, n, kt, jj = p[P_V], p[P_R], p[P_L], p[P_N], p[P_KT], p[P_J]
    b, tc, ts, period = p[P_B], p[P_TC], p[P_TS], p[P_T]
    brake = p[P_BRAKE] > 0.5
    n_check = int(p[P_NCHECK])
    coast = (not rotate) and (not brake)
    # Linear part of ẋ = A x + c, x = (i, ω).
    a11 = -r / ell
    a12 = -n * p[P_KE] / ell
    a21 = n * kt / jj
    a22 = -b / jj
    det = a11 * a22 - a12 * a21
    ia11, ia12, ia21, ia22 = a22 / det, -a12 / det, -a21 / det, a11 / det
    i_break = ts / (n * kt)  # current whose torque equals the breakaway torque
    h = period / n_check

    t = 0.0
    angle = 0.0
    broke_away = False
    n_segments = 0
    while True:
        n_segments += 1
        if n_segments > _MAX_SEGMENTS:  # a few are normal; many means chattering, never seen
            raise RuntimeError("wheel: too many regime changes in one control period")
        rem = period - t
        if rem <= 0.0:
            break
        if coast and i == 0.0:
            # H-bridge off and no current: pure mechanics, J ω̇ = −b ω − τ_c sgn ω.
            if w == 0.0:
                break
            sgn = 1.0 if w > 0.0 else -1.0
            k = b / jj
            a = tc / jj
            if a == 0.0:
                t_stop = math.inf
            elif k > 0.0:
                t_stop = math.log1p(k * abs(w) / a) / k
            else:
                t_stop = abs(w) / a
            if t_stop >= rem:
                w, d_angle = _coulomb_viscous(w, sgn, k, a, rem)
                angle += d_angle
                break
            _, d_angle = _coulomb_viscous(w, sgn, k, a, t_stop)
            angle += d_angle
            w = 0.0
            t += t_stop
            continue

        if rotate:
            v = vs
        elif brake:
            v = 0.0
        else:  # coast with current flowing: the freewheel diodes clamp the terminals to ∓V_s
            v = -vs if i > 0.0 else vs

        if w == 0.0:
            if abs(i) <= i_break and not broke_away:
                # Stuck: ω = 0, L di/dt = V − R i, until breakaway or (coast) i = 0.
                i_inf = v / r
                t_evt = math.inf
                i_evt = 0.0
                if coast:
                    t_evt = (ell / r) * math.log1p(abs(i) * r / vs)
                elif abs(i_inf) > i_break:
                    i_tgt = i_break if i_inf > 0.0 else -i_break
                    t_evt = (ell / r) * math.log((i - i_inf) / (i_tgt - i_inf))
                    i_evt = i_tgt
                if t_evt >= rem:
                    i = i_inf + (i - i_inf) * math.exp(-rem * r / ell)
                    break
                i = i_evt
                t += t_evt
                broke_away = not coast
                continue
            sgn = 1.0 if i > 0.0 else -1.0
        else:
            sgn = 1.0 if w > 0.0 else -1.0
        broke_away = False

        # Slipping: x(τ) = x_ss + e^{Aτ}(x₀ − x_ss), c = (V/L, −sgn τ_c/J).
        c1 = v / ell
        c2 = -sgn * tc / jj
        iss = -(ia11 * c1 + ia12 * c2)
        wss = -(ia21 * c1 + ia22 * c2)
        seg = (a11, a12, a21, a22, ia21, ia22, iss, wss, i - iss, w - wss)
        i_sign0 = 1.0 if i > 0.0 else -1.0
        tau_lo = 0.0
        event = False
        while tau_lo < rem:
            tau_hi = min(tau_lo + h, rem)
            i1, w1, _ = _slip_eval(seg, tau_hi)
            w_evt = w1 * sgn <= 0.0
            i_evt = coast and i1 * i_sign0 <= 0.0
            if w_evt or i_evt:
                event = True
                break
            tau_lo = tau_hi
        if not event:
            i, w, d_angle = _slip_eval(seg, rem)
            angle += d_angle
            break
        # The earliest regime change in (tau_lo, tau_hi] is the first zero of
        # g(τ) = min(sgn ω(τ), sgn(i₀) i(τ) if coasting); g(lo) > 0 ≥ g(hi). Illinois
        # (regula falsi with halving) converges superlinearly; hi always keeps g ≤ 0.
        lo, hi = tau_lo, tau_hi
        g_lo = _event_g(seg, lo, sgn, coast, i_sign0)
        g_hi = _event_g(seg, hi, sgn, coast, i_sign0)
        side = 0
        for _k in range(_ROOT_ITERS):
            if hi - lo <= _ROOT_TOL_S or g_hi == 0.0:
                break
            mid = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
            if not lo < mid < hi:
                mid = 0.5 * (lo + hi)
            g_mid = _event_g(seg, mid, sgn, coast, i_sign0)
            if g_mid <= 0.0:
                hi, g_hi = mid, g_mid
                if side == -1:
                    g_lo *= 0.5
                side = -1
            else:
                lo, g_lo = mid, g_mid
                if side == 1:
                    g_hi *= 0.5
                side = 1
        i1, w1, d_angle = _slip_eval(seg, hi)
        angle += d_angle
        t += hi
        if w1 * sgn <= 0.0:
            w1 = 0.0
        if coast and i1 * i_sign0 <= 0.0:
            i1 = 0.0
        i, w = i1, w1
    return i, w, angle


@njit(cache=True)
def step_batch(i, w, residual, actions, eps, p, level_edges, ticks_out, level_out):
    """Advance B wheels one control period in place and write encoder ticks and levels.

    i, w, residual: (B,) float64, updated in place. actions: (B,) int64 (1 = ROTATE).
    eps: (B,) standard-normal draws for the relative encoder noise (zeros for none);
    p[P_NOISE] is its std. level_edges: (6,) speed edges in counts/s between levels 1..7.
    """
    cpr_per_rad = p[P_CPR] / (2.0 * math.pi)
    noise = p[P_NOISE]
    period = p[P_T]
    n_edges = level_edges.shape[0]
    for k in range(i.shape[0]):
        if actions[k] != 0 and actions[k] != 1:
            raise ValueError("action must be STOP=0 or ROTATE=1")
        ik, wk, angle = _advance(i[k], w[k], actions[k] == 1, p)
        i[k] = ik
        w[k] = wk
        pos = residual[k] + angle * cpr_per_rad * (1.0 + noise * eps[k])
        tk = math.floor(pos)
        residual[k] = pos - tk
        ticks_out[k] = np.int64(tk)
        if tk == 0.0:
            level_out[k] = 0
        else:
            speed = abs(tk) / period
            lev = 1
            for e in range(n_edges):
                if speed >= level_edges[e]:
                    lev += 1
            level_out[k] = lev
