"""Scoring the horde's answers against their truths, per window, phase and family.

The primary score of a question over a window (the visits in ``window_steps`` consecutive
steps) is its NRMSE, the RMSE over the truth's standard deviation over the phase's visits,

    e = sqrt(mean_{v ∈ window} (V̂_v − G_v)²) / σ_phase(G),   σ² = mean_v (G_v − Ḡ)²,

as nexting scores (1 = no better than the phase's mean truth, 0 = exact); beside it the older
figure sqrt(mean (V̂ − G)²) / mean_{v ∈ window} |G_v|, which is lenient for answers with a
large constant offset. A truth with no spread over the phase (σ ≤ ``ZERO`` · max(1, mean |G|),
e.g. the current under π = STOP, 0 throughout) has no NRMSE: it is scored by the older figure
instead, and where that has nothing to divide by either (mean |G| = 0 over the window), 0 when
the answers are exact (RMSE ≤ ``ZERO`` · max(1, mean |G|)) and ∞ otherwise, never NaN.
``Scores.constant`` marks those windows; ``n_constant_truth`` counts them at a phase's end.

A question is *within* p when e ≤ p. Reported (:func:`summarise`), per family and overall: the
fractions within 10% (``tolerance``) and 5% (``tight_tolerance``) at the end of a phase (its
last window; the smaller of the two phases'), the median error there (the larger), the same for
the mean-|truth| figure (``mean_abs_truth``), and ``(re)convergence_steps``: the median over
questions of the end of the first window from which on a question's NRMSE is within 10% to the
phase's end (None when more than half never are).

Over the reported seeds (:func:`across_seeds`), each its own stream scored against its own
truths, each figure f is given per seed, with the mean f̄ and the 95% Student-t interval
f̄ ± t_{0.975, n−1} · s / √n, s the seeds' standard deviation (ddof = 1); a share's interval is
clipped to [0, 1].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from experiments.common.stats import mean_ci
from experiments.common.stream import Phase
from experiments.many_questions.questions import QuestionSpec
from experiments.many_questions.settings import ManyQuestionsSettings
from horde._types import FloatArray, IntArray

#: a spread or an error this small against max(1, mean |truth|) counts as 0
ZERO = 1e-12
#: decimals of the means and intervals over seeds in results.json (the same bits on every CPU)
DECIMALS = 10


def normalised(rmse: FloatArray, scale: FloatArray, size: FloatArray) -> FloatArray:
    """rmse / scale elementwise; where scale ≤ ZERO · max(1, size) (no spread to measure
    against), 0 if rmse ≤ ZERO · max(1, size) and ∞ otherwise."""
    tiny = ZERO * np.maximum(1.0, size)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = rmse / scale
    return np.where(scale > tiny, ratio, np.where(rmse <= tiny, 0.0, np.inf))


def truth_spread(truth: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(σ, mean |truth|) per column of (V, D) truths, σ with ddof = 0."""
    if truth.ndim != 2 or truth.shape[0] < 1:
        raise ValueError(f"truth must be (V, D) with V >= 1; got shape {truth.shape}")
    return truth.std(axis=0), np.mean(np.abs(truth), axis=0)


def window_errors(
    prediction: FloatArray, truth: FloatArray, spread: FloatArray, phase_size: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(NRMSE, error over mean |truth|, RMSE, mean |truth|) per column of one window's (V, D)
    answers and truths, against the phase's σ ``spread`` and mean |truth| ``phase_size``; a
    column whose truth has no spread takes the error over mean |truth| as its NRMSE (see the
    module)."""
    if prediction.shape != truth.shape or prediction.ndim != 2 or prediction.shape[0] < 1:
        raise ValueError(
            f"prediction and truth must be (V, D) of one shape with V >= 1; got "
            f"{prediction.shape}, {truth.shape}"
        )
    rmse = np.sqrt(np.mean((prediction - truth) ** 2, axis=0))
    mean_abs = np.mean(np.abs(truth), axis=0)
    relative = normalised(rmse, mean_abs, mean_abs)
    constant = spread <= ZERO * np.maximum(1.0, phase_size)
    with np.errstate(divide="ignore", invalid="ignore"):
        nrmse = np.where(constant, relative, rmse / spread)
    return nrmse, relative, rmse, mean_abs


@dataclass
class Scores:
    """Every question's error in every window; arrays (W, D) unless noted."""

    nrmse: FloatArray  # RMSE / the phase's σ of the truth (the primary score)
    relative: FloatArray  # RMSE / the window's mean |truth| (beside it)
    rmse: FloatArray
    spread: FloatArray  # the truth's σ over the window's phase
    scale: FloatArray  # mean |truth| over the window's visits
    truth_error: FloatArray  # the truth's Monte-Carlo standard error (RMS) / the score's scale
    constant: NDArray[np.bool_]  # the truth has no spread over the window's phase
    window_end: IntArray  # (W,): the step at which each window ends
    phase: IntArray  # (W,): the phase each window belongs to

    def frame(self) -> pd.DataFrame:
        """Tidy: one row per (window, question)."""
        n_windows, n_questions = self.nrmse.shape
        return pd.DataFrame(
            {
                "window_end": np.repeat(self.window_end, n_questions),
                "phase": np.repeat(self.phase, n_questions),
                "question": np.tile(np.arange(n_questions), n_windows),
                "nrmse": self.nrmse.ravel(),
                "error_over_mean_abs_truth": self.relative.ravel(),
                "rmse": self.rmse.ravel(),
                "truth_sd_phase": self.spread.ravel(),
                "mean_abs_truth": self.scale.ravel(),
                "truth_standard_error": self.truth_error.ravel(),
                "truth_constant": self.constant.ravel(),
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
    out = [np.zeros((n_windows, truth.shape[1])) for _ in range(6)]
    constant = np.zeros((n_windows, truth.shape[1]), dtype=bool)
    for i in range(len(phases)):
        spread, size = truth_spread(truth[phase_of[window] == i])
        constant[phase_of == i] = spread <= ZERO * np.maximum(1.0, size)
        for w in np.flatnonzero(phase_of == i):
            rows = window == w
            if not rows.any():
                raise ValueError(f"window {w} holds no visit; lower truth_every")
            nrmse, relative, rmse, mean_abs = window_errors(
                prediction[rows], truth[rows], spread, size
            )
            se = np.sqrt(np.mean(standard_error[rows] ** 2, axis=0))
            out[0][w], out[1][w], out[2][w], out[3][w], out[4][w] = (
                nrmse, relative, rmse, spread, mean_abs
            )  # fmt: skip
            # against the score's own scale: σ, or mean |truth| where the truth has no spread
            scale = np.where(constant[w], mean_abs, spread)
            out[5][w] = normalised(se, scale, size)
    ends = (np.arange(n_windows, dtype=np.int64) + 1) * width
    nrmse, relative, rmse, spread, mean_abs, truth_error = out
    return Scores(
        nrmse, relative, rmse, spread, mean_abs, truth_error, constant, ends,
        phase_of.astype(np.int64),
    )  # fmt: skip


def steps_to_within(relative: FloatArray, tolerance: float, width: int) -> FloatArray:
    """Per question: steps from the start of these (W, D) windows to the end of the first
    window from which on every window is within ``tolerance`` (∞ if the last is not)."""
    within = relative <= tolerance
    # stays[j] is True when windows j.. are all within: a reversed cumulative AND
    stays = np.flip(np.cumprod(np.flip(within, axis=0), axis=0), axis=0).astype(bool)
    first = np.argmax(stays, axis=0)
    steps = (first + 1).astype(np.float64) * width
    return np.where(stays.any(axis=0), steps, np.inf)


def finite_or_none(value: float) -> float | None:
    """``value`` as a float, or None (JSON's null) where it is not finite."""
    return float(value) if np.isfinite(value) else None


def _within_key(tolerance: float) -> str:
    """ "fraction_within_10pct" for 0.1."""
    return f"fraction_within_{round(100 * tolerance)}pct"


def _phase_figures(errors: FloatArray, tolerances: Sequence[float]) -> dict[str, Any]:
    """The fractions within each tolerance and the median of one phase's end errors."""
    return {
        **{_within_key(p): float(np.mean(errors <= p)) for p in tolerances},
        "median_error": finite_or_none(np.median(errors)),
    }


def summarise(
    scores: Scores,
    specs: Sequence[QuestionSpec],
    phases: Sequence[Phase],
    settings: ManyQuestionsSettings,
) -> dict[str, Any]:
    """The results for ``results.json`` (see the module for each figure's definition)."""
    tol = settings.tolerance
    tolerances = (settings.tight_tolerance, tol)
    last = [int(np.flatnonzero(scores.phase == i)[-1]) for i in range(len(phases))]
    end_nrmse = np.stack([scores.nrmse[j] for j in last])  # (phases, D)
    end_relative = np.stack([scores.relative[j] for j in last])
    phase_names = [p.surface for p in phases]

    def worst(per_phase: list[dict[str, Any]]) -> dict[str, Any]:
        """The smaller fractions and the larger median of the phases'."""
        out: dict[str, Any] = {_within_key(p): min(f[_within_key(p)] for f in per_phase)
                               for p in tolerances}  # fmt: skip
        medians = [f["median_error"] for f in per_phase]
        out["median_error"] = None if None in medians else max(medians)
        return out

    def block(columns: NDArray[np.intp]) -> dict[str, Any]:
        primary = [_phase_figures(end_nrmse[i, columns], tolerances) for i in range(len(phases))]
        lenient = [_phase_figures(end_relative[i, columns], tolerances) for i in range(len(phases))]
        by_phase = {
            name: {
                **{k: v for k, v in primary[i].items() if k != "median_error"},
                "median_nrmse": primary[i]["median_error"],
                "n_constant_truth": int(scores.constant[last[i], columns].sum()),
                "max_truth_standard_error": finite_or_none(
                    np.max(scores.truth_error[last[i], columns])
                ),
                "mean_abs_truth": lenient[i],
            }
            for i, name in enumerate(phase_names)
        }
        width = settings.window_steps
        convergence = steps_to_within(scores.nrmse[scores.phase == 0][:, columns], tol, width)
        later = scores.nrmse[scores.phase == len(phases) - 1][:, columns]
        reconvergence = steps_to_within(later, tol, width)
        overall = worst(primary)
        return {
            "n": int(columns.size),
            "n_off_policy": int(sum(specs[int(d)].off_policy for d in columns)),
            **{_within_key(p): overall[_within_key(p)] for p in tolerances},
            "median_nrmse": overall["median_error"],
            "mean_abs_truth": worst(lenient),
            "convergence_steps": finite_or_none(np.median(convergence)),
            "reconvergence_steps": finite_or_none(np.median(reconvergence)),
            "fraction_reconverged": float(np.mean(np.isfinite(reconvergence))),
            "by_phase": by_phase,
        }

    overall = block(np.arange(len(specs)))
    families = {
        family: block(np.array([d for d, s in enumerate(specs) if s.family == family]))
        for family in dict.fromkeys(s.family for s in specs)
    }
    # Questions whose truth has no spread in any phase (the current under π = STOP, 0 while
    # the H-bridge coasts): scored exact or ∞ (see the module), they say little; report the
    # rest alone too.
    trivial = np.all(scores.constant, axis=0)
    missed = end_nrmse[-1] > tol  # not within at the end of the last phase
    missed_families = [specs[int(d)].family for d in np.flatnonzero(missed)]
    nontrivial = block(np.flatnonzero(~trivial))
    headline = ("fraction_within_10pct", "fraction_within_5pct", "median_nrmse", "mean_abs_truth")
    return {
        "n_questions": overall["n"],
        "n_off_policy": overall["n_off_policy"],
        **{key: overall[key] for key in headline},
        **{key: overall[key] for key in ("reconvergence_steps", "convergence_steps", "by_phase")},
        "n_trivial": int(trivial.sum()),
        "misses_at_end": int(missed.sum()),
        "misses_at_end_current": sum(f.startswith("current|") for f in missed_families),
        "nontrivial": {key: nontrivial[key] for key in ("n", *headline)},
        "families": families,
        "error": "NRMSE: RMSE over the truth's standard deviation over the phase's visits",
        "tolerance": tol,
        "tight_tolerance": settings.tight_tolerance,
        **{k: getattr(settings, k) for k in ("window_steps", "truth_every", "truth_rollouts")},
        "phases": {p.surface: p.steps for p in phases},
        "gammas": list(settings.gammas),
        "epsilon": settings.epsilon,
    }


def interval(values: Sequence[float | None], share: bool = False) -> dict[str, Any]:
    """One figure over the seeds: each seed's value, their mean and 95% t-interval
    (``mean_ci``), rounded to ``DECIMALS``; mean and interval None when a value is None (∞).
    A ``share`` (a fraction of questions) has its interval clipped to [0, 1], the values a
    share can take: with few seeds, or a family of one question whose share is 0 or 1, the
    t-interval reaches past them."""
    if not values:
        raise ValueError("interval needs at least one seed's value; got none")
    if any(v is None for v in values):
        mean, ci = None, None
    else:
        mean, ci = mean_ci([float(v) for v in values if v is not None])
        if share and ci is not None:
            ci = [min(max(c, 0.0), 1.0) for c in ci]
    return {
        "by_seed": list(values),
        "mean": None if mean is None else round(mean, DECIMALS),
        "ci95": None if ci is None else [round(c, DECIMALS) for c in ci],
    }


ACROSS_SEEDS_CRITERION = (
    "per reported seed, one stream (wood_steps on wood, then suspended_steps suspended) scored "
    "against its own truth rollouts: a question is within 10% (5%) when its NRMSE, the RMSE of "
    "its answers over the truth's standard deviation over the phase's visits, is at most 0.1 "
    "(0.05) in the last window (window_steps) of the phase; mean and 95% Student-t interval "
    "over the seeds, mean +- t_{0.975, n-1} s / sqrt(n), a share's clipped to [0, 1]"
)


def across_seeds(summaries: Sequence[dict[str, Any]], seeds: Sequence[int]) -> dict[str, Any]:
    """The headline figures of :func:`summarise` over the reported seeds (one summary per seed,
    in the order of ``seeds``): per phase and for the worse phase, the fractions within 10% and
    5% and the median NRMSE, and each family's fraction within 10% per phase."""
    if len(summaries) != len(seeds) or not seeds:
        raise ValueError(
            f"across_seeds needs one summary per seed; got {len(summaries)} summaries and "
            f"{len(seeds)} seeds"
        )
    keys = ("fraction_within_10pct", "fraction_within_5pct", "median_nrmse")
    phases = list(summaries[0]["by_phase"])
    ten = "fraction_within_10pct"

    def family(name: str, phase: str) -> dict[str, Any]:
        return interval(
            [s["families"][name]["by_phase"][phase][ten] for s in summaries], share=True
        )

    def share(key: str) -> bool:
        return key.startswith("fraction_")

    return {
        "seeds": [int(s) for s in seeds],
        "criterion": ACROSS_SEEDS_CRITERION,
        "by_phase": {
            p: {k: interval([s["by_phase"][p][k] for s in summaries], share(k)) for k in keys}
            for p in phases
        },
        "worse_phase": {k: interval([s[k] for s in summaries], share(k)) for k in keys},
        "families": {f: {p: family(f, p) for p in phases} for f in summaries[0]["families"]},
    }
