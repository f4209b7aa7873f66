"""Scoring the horde's answers against their truths, per window, phase and family.

A question's error over a window (the visits in ``window_steps`` consecutive steps) is

    e = sqrt(mean_v (V̂_v − G_v)²) / mean_v |G_v|,

visit-weighted; a window whose truths are all 0 scores 0 if the answers are 0 too (to 1e-12),
∞ otherwise. A question is *within* when e ≤ ``tolerance``. Reported (:func:`summarise`), per
family and overall: ``fraction_within_10pct`` at the end of a phase (its last window; the
smaller of the two phases'), ``median_relative_error`` there (the larger), and
``(re)convergence_steps``: the median over questions of the end of the first window from which
on a question is within to the phase's end (None when more than half never are).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from experiments.common.stream import Phase
from experiments.many_questions.questions import QuestionSpec
from experiments.many_questions.settings import ManyQuestionsSettings
from horde._types import FloatArray, IntArray

#: an answer this close to an all-zero truth counts as exact
ZERO = 1e-12


def relative_error(
    prediction: FloatArray, truth: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(e, RMSE, mean |truth|) per column of (V, D) answers and truths (see the module)."""
    if prediction.shape != truth.shape or prediction.ndim != 2 or prediction.shape[0] < 1:
        raise ValueError(
            f"prediction and truth must be (V, D) of one shape with V >= 1; got "
            f"{prediction.shape}, {truth.shape}"
        )
    rmse = np.sqrt(np.mean((prediction - truth) ** 2, axis=0))
    scale = np.mean(np.abs(truth), axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = rmse / scale
    exact_zero = np.where(rmse <= ZERO, 0.0, np.inf)
    return np.where(scale > 0, ratio, exact_zero), rmse, scale


@dataclass
class Scores:
    """Every question's error in every window; arrays (W, D) unless noted."""

    relative: FloatArray
    rmse: FloatArray
    scale: FloatArray  # mean |truth| over the window's visits
    truth_error: FloatArray  # the truth's Monte-Carlo standard error (RMS) / mean |truth|
    window_end: IntArray  # (W,): the step at which each window ends
    phase: IntArray  # (W,): the phase each window belongs to

    def frame(self) -> pd.DataFrame:
        """Tidy: one row per (window, question)."""
        n_windows, n_questions = self.relative.shape
        return pd.DataFrame(
            {
                "window_end": np.repeat(self.window_end, n_questions),
                "phase": np.repeat(self.phase, n_questions),
                "question": np.tile(np.arange(n_questions), n_windows),
                "relative_error": self.relative.ravel(),
                "rmse": self.rmse.ravel(),
                "mean_abs_truth": self.scale.ravel(),
                "truth_standard_error": self.truth_error.ravel(),
            }
        )


def score(
    t: IntArray,
    prediction: FloatArray,
    truth: FloatArray,
    standard_error: FloatArray,
    phases: Sequence[Phase],
    settings: ManyQuestionsSettings,
) -> Scores:
    """The errors of every window of ``settings.window_steps`` steps (phases hold whole ones)."""
    width = settings.window_steps
    total = sum(p.steps for p in phases)
    n_windows = total // width
    window = t // width
    phase_of = np.repeat(np.arange(len(phases)), [p.steps // width for p in phases])
    out = [np.zeros((n_windows, truth.shape[1])) for _ in range(4)]
    for w in range(n_windows):
        rows = window == w
        if not rows.any():
            raise ValueError(f"window {w} holds no visit; lower truth_every")
        rel, rmse, scale = relative_error(prediction[rows], truth[rows])
        with np.errstate(divide="ignore", invalid="ignore"):
            se = np.sqrt(np.mean(standard_error[rows] ** 2, axis=0)) / scale
        out[0][w], out[1][w], out[2][w] = rel, rmse, scale
        out[3][w] = np.where(scale > 0, se, 0.0)
    ends = (np.arange(n_windows, dtype=np.int64) + 1) * width
    return Scores(out[0], out[1], out[2], out[3], ends, phase_of.astype(np.int64))


def steps_to_within(relative: FloatArray, tolerance: float, width: int) -> FloatArray:
    """Per question: steps from the start of these (W, D) windows to the end of the first
    window from which on every window is within ``tolerance`` (∞ if the last is not)."""
    within = relative <= tolerance
    # stays[j] is True when windows j.. are all within: a reversed cumulative AND
    stays = np.flip(np.cumprod(np.flip(within, axis=0), axis=0), axis=0).astype(bool)
    first = np.argmax(stays, axis=0)
    steps = (first + 1).astype(np.float64) * width
    return np.where(stays.any(axis=0), steps, np.inf)


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def summarise(
    scores: Scores,
    specs: Sequence[QuestionSpec],
    phases: Sequence[Phase],
    settings: ManyQuestionsSettings,
) -> dict[str, Any]:
    """The results for ``results.json`` (see the module for each figure's definition)."""
    tol = settings.tolerance
    last = [int(np.flatnonzero(scores.phase == i)[-1]) for i in range(len(phases))]
    end_errors = np.stack([scores.relative[j] for j in last])  # (phases, D)
    phase_names = [p.surface for p in phases]

    def block(columns: NDArray[np.intp]) -> dict[str, Any]:
        errors = end_errors[:, columns]
        by_phase = {
            name: {
                "fraction_within_10pct": float(np.mean(errors[i] <= tol)),
                "median_relative_error": _finite(np.median(errors[i])),
                "max_truth_standard_error": float(np.max(scores.truth_error[last[i], columns])),
            }
            for i, name in enumerate(phase_names)
        }
        width = settings.window_steps
        convergence = steps_to_within(scores.relative[scores.phase == 0][:, columns], tol, width)
        later = scores.relative[scores.phase == len(phases) - 1][:, columns]
        reconvergence = steps_to_within(later, tol, width)
        return {
            "n": int(columns.size),
            "n_off_policy": int(sum(specs[int(d)].off_policy for d in columns)),
            "fraction_within_10pct": float(np.min(np.mean(errors <= tol, axis=1))),
            "median_relative_error": _finite(np.max(np.median(errors, axis=1))),
            "convergence_steps": _finite(np.median(convergence)),
            "reconvergence_steps": _finite(np.median(reconvergence)),
            "fraction_reconverged": float(np.mean(np.isfinite(reconvergence))),
            "by_phase": by_phase,
        }

    overall = block(np.arange(len(specs)))
    families = {
        family: block(np.array([d for d, s in enumerate(specs) if s.family == family]))
        for family in dict.fromkeys(s.family for s in specs)
    }
    # Questions whose truth is 0 at every scored visit (the current under π = STOP, when the
    # H-bridge coasts): they are scored exactly, but say nothing; report the rest alone too.
    trivial = np.all(scores.scale == 0, axis=0)
    missed = end_errors[-1] > tol  # not within at the end of the last phase
    missed_families = [specs[int(d)].family for d in np.flatnonzero(missed)]
    nontrivial = block(np.flatnonzero(~trivial))
    overall_keys = ("fraction_within_10pct", "median_relative_error", "reconvergence_steps")
    return {
        "n_questions": overall["n"],
        "n_off_policy": overall["n_off_policy"],
        **{key: overall[key] for key in (*overall_keys, "convergence_steps", "by_phase")},
        "n_trivial": int(trivial.sum()),
        "misses_at_end": int(missed.sum()),
        "misses_at_end_current": sum(f.startswith("current|") for f in missed_families),
        "nontrivial": {
            key: nontrivial[key] for key in ("n", "fraction_within_10pct", "median_relative_error")
        },
        "families": families,
        "tolerance": tol,
        **{k: getattr(settings, k) for k in ("window_steps", "truth_every", "truth_rollouts")},
        "phases": {p.surface: p.steps for p in phases},
        "gammas": list(settings.gammas),
        "epsilon": settings.epsilon,
        "lam": settings.lam,
        "alpha_total": settings.alpha_total,
    }
