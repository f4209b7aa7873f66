r"""The replay's default step size, chosen from the log itself (``--alpha auto``).

With one-hot features (the seed's 16 states × 2 actions) GQ(λ)'s trace is
e_t = φ_t + γ_t λ κ_t e_{t−1}, e_{−1} = 0, with κ_t = ρ_t (importance sampling, GQ(λ);
Maei & Sutton 2010) or κ_t = min(1, ρ_t) (Retrace; Munos et al. 2016). For the time-to-stop
question π = STOP is deterministic, so Retrace's κ_t = 1{a_t = STOP} whatever b is.

While a STOP run lasts with the wheel moving (γ = 1) and λ = 1, e_t(s) counts the visits to s
since the run began: a state repeated through a long run (the Critterbot's wheel keeps turning
under STOP while the other wheels drive the robot) reaches e in the hundreds. At a step that
leaves s (s_{t+1} ≠ s, or the reading reaches 0), δ_t = 1 + γ_{t+1} θ(s_{t+1}) − θ(s), so

    θ(s) ← (1 − α e_t(s)) θ(s) + α e_t(s) (1 + γ_{t+1} θ(s_{t+1}))

(θ(s) cancels from δ on the steps that stay in s). With α e_t(s) ≤ 1 this is a convex
combination of the old value and its target: no overshoot. With α e_t(s) > 2, |1 − α e| > 1 and
every such step multiplies θ(s)'s error by more than 1 in size: the divergence seen on
``data/critterbot/wheel0.csv.gz`` (e = 979 in state 14, α = 0.005: α e = 4.9). Hence the rule

    α_auto = min(α_0, round_down(1 / E)),   E = max_t max_i e_t(i)

over the log's T − 1 updates (α_0 = :data:`DEFAULT_ALPHA`, the Fig. 1 step size; E computed
exactly with the κ the replay uses, :func:`largest_trace`), so that α · e_t(i) ≤ 1 on every
step and every feature.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from typing import Any

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from horde.logs.advice import divergence_advice, round_down
from horde.logs.demon import behaviour_probabilities, seed_states, velocity_levels
from horde.logs.format import RobotLog
from horde.robot.encoding import N_SEED_STATES, STOP, state_action_index

__all__ = [
    "ALPHA_RULE",
    "DEFAULT_ALPHA",
    "auto_alpha",
    "divergence_cause",
    "largest_trace",
    "resolve_alpha",
]

DEFAULT_ALPHA = 0.005
"""α_0: the Fig. 1 step size, used whenever the log's largest trace allows it"""
ALPHA_RULE = (
    "min(0.005, 1/E rounded down to 4 significant digits), E the largest accumulating trace "
    "e_t(i) of any feature over the log's updates (e_t = phi_t + gamma_t lambda kappa_t "
    "e_{t-1}), so that alpha * e <= 1 and no update overshoots its target"
)


@nb.njit(cache=True)
def _largest_trace(
    index: NDArray[np.int64], decay: NDArray[np.float64], n_features: int
) -> float:  # pragma: no cover - compiled
    e = np.zeros(n_features)
    largest = 0.0
    for t in range(index.shape[0]):
        c = decay[t]
        for i in range(n_features):
            e[i] *= c
        e[index[t]] += 1.0
        for i in range(n_features):
            if e[i] > largest:
                largest = e[i]
    return largest


def largest_trace(
    states: ArrayLike, action: ArrayLike, kappa: ArrayLike, gamma: ArrayLike, lam: float
) -> float:
    """E = max_t max_i e_t(i) for e_t = φ_t + γ_t λ κ_t e_{t−1} (e_{−1} = 0) over the (T,)
    arrays of s_t, a_t, κ_t and γ_t = 1{reading_t ≠ 0} (the γ of s_t), one-hot φ_t = φ(s_t, a_t)
    (:func:`horde.robot.encoding.state_action_index`); see the module docstring."""
    s = np.asarray(states, dtype=np.int64)
    a = np.asarray(action, dtype=np.int64)
    k = np.asarray(kappa, dtype=np.float64)
    g = np.asarray(gamma, dtype=np.float64)
    if not (s.shape == a.shape == k.shape == g.shape and s.ndim == 1):
        raise ValueError(
            f"states, action, kappa and gamma must be 1-D of one shape; got {s.shape}, "
            f"{a.shape}, {k.shape}, {g.shape}"
        )
    if not (np.isfinite(lam) and 0.0 <= lam <= 1.0):
        raise ValueError(f"lam must be in [0, 1]; got {lam!r}")
    index = state_action_index(s, a)
    return float(_largest_trace(index, g * lam * k, 2 * N_SEED_STATES)) if s.size else 0.0


def auto_alpha(trace_bound: float, alpha_0: float = DEFAULT_ALPHA) -> float:
    """min(α_0, 1/E rounded down) for E = ``trace_bound`` ≥ 1 (:data:`ALPHA_RULE`)."""
    if not (np.isfinite(trace_bound) and trace_bound >= 0):
        raise ValueError(f"trace_bound must be finite and >= 0; got {trace_bound!r}")
    return alpha_0 if trace_bound <= 1.0 else min(alpha_0, round_down(1.0 / trace_bound))


def resolve_alpha(log: RobotLog, settings: Any) -> tuple[Any, dict[str, Any]]:
    """``settings`` (a :class:`horde.logs.replay.ReplaySettings`) with ``alpha = auto``
    replaced by :func:`auto_alpha` of ``log``'s :func:`largest_trace` (with the replay's κ,
    γ and λ over its T − 1 updates), and what the choice was made from (for the JSON)."""
    edges, below = settings.edges, settings.stopped_below
    states = seed_states(log, edges, below)
    b, _ = behaviour_probabilities(log, states, settings.probabilities)
    action = np.asarray(log.action, dtype=np.int64)
    kappa = (action == STOP) / (b if settings.trace == "importance" else 1.0)
    gamma = (velocity_levels(log.velocity, edges, below) != 0).astype(np.float64)
    n = max(len(log) - 1, 0)  # the updates: rows 0 .. T - 2
    bound = largest_trace(states[:n], action[:n], kappa[:n], gamma[:n], settings.lam)
    given = settings.alpha
    if not math.isfinite(bound):  # ρ > 1 compounded over a long STOP run
        if given == "auto":
            raise ValueError(
                "alpha 'auto': the importance trace (λ·ρ per step) grows beyond any float over "
                "a STOP run, so no α keeps α times it ≤ 1; use --trace retrace (b not needed) or "
                "--probabilities estimate_given_previous"
            )
        bound = sys.float_info.max
    if given == "auto":
        settings = dataclasses.replace(settings, alpha=auto_alpha(bound))
    alpha = float(settings.alpha)
    info = {
        "value": alpha,
        "given": given,
        "trace": settings.trace,
        "largest_trace": round(bound, 4),
        "alpha_times_largest_trace": round(alpha * bound, 4),
        "rule": ALPHA_RULE if given == "auto" else "given",
    }
    return settings, info


def divergence_cause(log: RobotLog, b: np.ndarray, source: str, alpha_info: dict[str, Any]) -> str:
    """The likely cause of a divergence and its fix: ρ for the importance trace
    (:func:`horde.logs.advice.divergence_advice`), else α times the retrace trace."""
    if alpha_info["trace"] == "importance":
        return divergence_advice(log.action, b, source, alpha_info["value"])
    largest, product = alpha_info["largest_trace"], alpha_info["alpha_times_largest_trace"]
    if product > 1.0:
        return (
            f"likely cause: the retrace trace (λ·1{{a = STOP}}, whatever b is) grows to "
            f"{largest:g} over a STOP run, and α times it is {product:g} > 1, so updates "
            f"overshoot their targets: --alpha auto (here {auto_alpha(largest):g}, α ≤ 1 / the "
            "largest trace) fixes that; else try a smaller --alpha"
        )
    return (
        f"α times the largest trace ({largest:g}) is {product:g} ≤ 1, so no single update "
        "overshoots; the log's rewards or readings may be inconsistent with the question"
    )
