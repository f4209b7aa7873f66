"""When does a demon know the answer? Fig. 1's window criterion (:func:`converged_at`, no
truth) and the per-robot band against the truth (:func:`convergence_step`, the curiosity and
adaptation studies'). A robot's truth is the mean over its STOP-visits to s of the true steps to
stop from the wheel's state at each visit (:func:`stop_truths`, reduced by
:func:`horde.robot.truth.visit_means`), the every-visit Monte-Carlo target of a λ = 1 demon."""

from collections.abc import Sequence
from typing import Any

import numpy as np

from experiments.common.stats import mean_ci
from experiments.common.stream import WheelSettings
from horde._types import FloatArray, IntArray
from horde.robot.truth import stopping_steps
from horde.robot.wheel import WheelBatch, WheelState


def converged_at(mean_prediction: FloatArray, window: int, tolerance: float) -> int | None:
    """Fig. 1's criterion: the seed-mean prediction of one phase is cut into windows (a leading
    remainder of fewer than ``window`` steps left out), and the phase has converged at the end
    of the first window from which on each window mean is within ``tolerance`` (relative) of
    the one before, twice in a row at least. Returns that step (in the phase) or None."""
    x = np.asarray(mean_prediction, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"mean_prediction must be 1-D; got shape {x.shape}")
    n = x.shape[0] // window
    if n < 3:
        raise ValueError(f"need at least 3 windows of {window} steps; got {x.shape[0]} steps")
    offset = x.shape[0] - n * window
    means = x[offset:].reshape(n, window).mean(axis=1)
    # small[k]: window k + 1 is within tolerance of window k
    small = np.abs(np.diff(means)) <= tolerance * np.abs(means[1:])
    first = 1 if small.all() else int(np.flatnonzero(~small)[-1]) + 2
    if first > n - 2:  # needs two consecutive small changes to count
        return None
    return offset + (first + 1) * window


def convergence_step(error: FloatArray, band: float, min_hold: int) -> IntArray:
    """Per column of ``error`` (T, B), the relative error |Q_t(s, STOP) − truth| / truth: the
    first t with error ≤ band at every step from t on, or −1 (censored) if there is none or it
    held for fewer than ``min_hold`` steps."""
    error = np.asarray(error, dtype=np.float64)
    if error.ndim != 2:
        raise ValueError(f"error must have shape (T, B); got {error.shape}")
    n = error.shape[0]
    outside = ~(error <= band)  # NaN and inf are outside
    last_out = np.where(outside.any(axis=0), n - 1 - np.argmax(outside[::-1], axis=0), -1)
    return np.where(n - (last_out + 1) >= min_hold, last_out + 1, -1).astype(np.int64)


def relative_error(q: FloatArray, truth: FloatArray) -> FloatArray:
    """|Q − truth| / truth, broadcast; infinite where the truth is unknown (NaN: a state the
    robot never STOP-visited has no evidence, so no demon can be said to know it)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.abs(q - truth) / truth
    return np.where(np.isnan(rel), np.inf, rel)


def stop_truths(
    surface: str, start: WheelState, wheel: WheelSettings, rng: np.random.Generator
) -> IntArray:
    """The true stopping steps from each visit's wheel state (fields (n,)) with STOP held; with
    encoder noise each visit gets one noisy draw."""
    n = int(start.wheel_speed.shape[0])
    if n == 0:
        return np.zeros(0, np.int64)
    return stopping_steps(WheelBatch(surface, n, rng=rng, **vars(wheel)), start, max_steps=2000)


def convergence_stats(steps: Sequence[int | None], horizon: int) -> dict[str, Any]:
    """Mean and 95 % CI over converged robots, with censored robots counted, not averaged;
    ``restricted_mean_steps`` counts a censored robot as ``horizon`` (the phase's length), a
    lower bound on the true mean that uses every robot."""
    done = [s for s in steps if s is not None]
    mean, ci = mean_ci(done)
    rmean, rci = mean_ci([s if s is not None else horizon for s in steps])
    return {
        "convergence_steps_mean": mean,
        "convergence_steps_ci95": ci,
        "n_seeds": len(steps),
        "n_converged": len(done),
        "n_censored": len(steps) - len(done),
        "restricted_mean_steps": rmean,
        "restricted_mean_ci95": rci,
        "horizon_steps": horizon,
    }
