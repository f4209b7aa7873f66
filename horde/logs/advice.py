"""What the replay (:mod:`horde.logs.replay`) advises: why a demon diverged and what fixes it,
and the step size α that a short stretch of log calls for, and whether a stretch's prediction
agrees with its measured time (:func:`agreement`).

A robot's behaviour mostly holds its command: it repeats its last action for tens of steps. Its
b(STOP|s) estimated from plain counts of (s, a) is then the share of STOP in s, and ρ = π/b > 1
on every STOP step; at λ = 1 GQ(λ)'s trace is multiplied by the ρ of each step of a STOP run,
so over a run of L steps it grows like ρ^L and θ overshoots and diverges. Counting
(s, previous action, a) instead (``--probabilities estimate_given_previous``) puts b(STOP|s)
near 1 inside a STOP run: a large ρ is left only where STOP begins, once per run.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from horde.logs.demon import ReplayResult
from horde.robot.wheel import STOP

__all__ = [
    "INITIAL_WEIGHT",
    "DivergedError",
    "check_divergence",
    "divergence_advice",
    "smaller_alpha",
    "suggested_alpha",
]

INITIAL_WEIGHT = 0.05
"""the weight (1 − α)ⁿ of the initial guess at which the α rule aims"""
LARGE_RHO = 20.0
"""a largest ρ = π/b at or above this, or :data:`REPEATED` of the steps repeating the previous
action, is taken for a near-deterministic behaviour"""
REPEATED = 0.9
DIGITS = 4
"""significant digits of a suggested α"""


class DivergedError(ValueError):
    """The demon's prediction became non-finite or exceeded the log's length in steps."""


def _step(x: float) -> float:
    """The unit in the last of :data:`DIGITS` significant digits of x > 0."""
    return 10.0 ** (math.floor(math.log10(x)) - DIGITS + 1)


def round_up(x: float) -> float:
    """x > 0 rounded up to :data:`DIGITS` significant digits (never below x)."""
    y = float(f"{x:.{DIGITS}g}")  # the nearest
    return y if y >= x else float(f"{y + _step(y):.{DIGITS}g}")


def round_down(x: float) -> float:
    """x > 0 rounded down to :data:`DIGITS` significant digits (never above x)."""
    y = float(f"{x:.{DIGITS}g}")  # the nearest
    return y if y <= x else float(f"{y - _step(x):.{DIGITS}g}")


def smaller_alpha(alpha: float) -> float:
    """A tenth of ``alpha``, rounded down to :data:`DIGITS` significant digits."""
    return round_down(alpha / 10.0)


def suggested_alpha(alpha: float, visits: int, longest_run: int) -> float | None:
    """The α for a stretch where (1 − α)ⁿ > w = :data:`INITIAL_WEIGHT` after its n STOP visits
    to the state: min(1 − w^(1/n), 1/L), L its longest run of consecutive STOP steps, rounded
    to :data:`DIGITS` significant digits in the safe direction (the first up, so that it meets
    (1 − α)ⁿ ≤ w; the cap 1/L down). None when the stretch is long enough for ``alpha``, or
    when the cap leaves nothing larger than ``alpha``: no α ≤ 1/L reaches w, and the stretch
    needs more visits rather than another α."""
    if visits < 1 or (1.0 - alpha) ** visits <= INITIAL_WEIGHT:
        return None
    enough = round_up(1.0 - INITIAL_WEIGHT ** (1.0 / visits))
    while (1.0 - enough) ** visits > INITIAL_WEIGHT:  # float rounding of the power
        enough = round_up(enough * (1.0 + 10.0**-DIGITS))
    alpha_new = min(enough, round_down(1.0 / max(longest_run, 1)))
    return alpha_new if alpha_new > alpha else None


def divergence_advice(
    action: ArrayLike, behaviour_probability: ArrayLike, source: str, alpha: float
) -> str:
    """The likely cause of a divergence and the option that fixes it, from the log's actions,
    the b(a_t|s_t) the demon used and where b came from: a near-deterministic behaviour (the
    largest ρ ≥ :data:`LARGE_RHO`, or ≥ :data:`REPEATED` of the steps repeat the previous
    action) names ``--probabilities estimate_given_previous`` unless b came from there; a
    smaller ``--alpha`` otherwise, or besides."""
    a = np.asarray(action, dtype=np.int64)
    b = np.asarray(behaviour_probability, dtype=np.float64)[: len(a)]
    stop = a[: len(b)] == STOP
    rho = np.where(stop, 1.0 / b, 0.0)
    largest = float(rho.max()) if rho.size else 0.0
    t = int(np.argmax(rho)) if rho.size else 0
    switch = stop[t] and (t == 0 or a[t - 1] != STOP)
    at = " (largest where STOP begins after ROTATE)" if switch else ""
    repeated = float(np.mean(a[1:] == a[:-1])) if len(a) > 1 else 0.0
    smaller = f"try a smaller --alpha (e.g. {smaller_alpha(alpha):g})"
    facts = (
        f"{repeated:.0%} of the steps repeat the previous action, and with b(a|s) from {source} "
        f"ρ = π/b is up to {largest:.3g} on STOP steps{at}"
    )
    if source != "estimate_given_previous" and (largest >= LARGE_RHO or repeated >= REPEATED):
        return (
            f"likely cause: a near-deterministic behaviour: {facts}; the trace is multiplied by "
            "the ρ of each step of a STOP run, so it explodes; --probabilities "
            "estimate_given_previous (b given the previous action, near 1 inside a STOP run) "
            f"fixes that; else {smaller}"
        )
    return f"{facts}; α times the trace over a STOP run overshoots: {smaller}"


def check_divergence(
    result: ReplayResult, n_rows: int, advice: str = "try a smaller --alpha (e.g. a tenth)"
) -> None:
    """Raise :class:`DivergedError` if any Q(s, STOP) is non-finite or exceeds ``n_rows``; its
    message ends with ``advice`` (:func:`divergence_advice`)."""
    if result.extreme_value is not None and result.extreme_state is not None:
        # the largest |Q(s, STOP)| after each update stands for all 16 states
        values, names = result.extreme_value[:, None], result.extreme_state[:, None]
    else:
        values = result.stop_values
        names = np.broadcast_to(np.asarray(result.recorded_states)[None, :], values.shape)
    bad = ~np.isfinite(values) | (np.abs(values) > n_rows)
    if bad.any():
        t, j = (int(i[0]) for i in np.nonzero(bad))
        s = int(names[t, j])
        raise DivergedError(
            f"the demon diverged: Q(state {s}, STOP) = {float(values[t, j]):.6g} after update "
            f"{t} (non-finite, or beyond the log's {n_rows} steps, which no stop in it can "
            f"take); {advice}"
        )


def agreement(
    out: dict[str, Any], recent: np.ndarray, longest: float | None, tolerance: float
) -> dict[str, Any]:
    """Whether a stretch's prediction agrees with its measured time, and if not, why: the first
    criterion that fails, in this order: a measured time to compare with (at least one stop),
    a prediction inside what the log can produce (every prediction of the last window in
    [0, ``longest``], the longest stop measured in the log), then |p − m| ≤ ``tolerance`` × m
    (the replay's ``--agreement``), this last one followed by what may explain it: a
    prediction not converged, or too few STOP visits (``out``'s ``converged`` and
    ``too_few_visits``)."""
    predicted, measured = out["predicted_steps"], out["empirical_steps"]
    difference = None
    if predicted is not None and measured is not None and measured > 0:
        difference = round((predicted - measured) / measured, 6)
    low, high = (float(recent.min()), float(recent.max())) if recent.size else (None, None)
    reason = None
    if predicted is None:
        reason = "no prediction: the stretch has no update"
    elif measured is None or out["empirical_visits"] == 0:
        reason = "no measured stop in the stretch's last half to compare with"
    elif low is not None and low < 0:
        reason = f"the prediction goes to {low:.3g} steps, below 0, in the last window"
    elif longest is not None and high is not None and high > longest:
        reason = (
            f"the prediction reaches {high:.4g} steps in the last window, beyond the longest "
            f"stop in the log ({longest:.0f} steps)"
        )
    elif difference is not None and abs(difference) > tolerance:
        reason = (
            f"{100 * difference:+.3g}% from the measured time "
            f"(agreement: within {100 * tolerance:.3g}%)"
        )
        if out.get("converged") is False:  # the likely why, when the warnings name it
            reason += "; the prediction has not converged"
        if out.get("too_few_visits"):
            reason += f"; only {out['stop_visits']} STOP steps in the state"
    return {
        "relative_difference": difference,
        "agrees": reason is None,
        "disagrees_because": reason,
        "last_window_range": None
        if low is None or high is None
        else [round(low, 4), round(high, 4)],
    }
