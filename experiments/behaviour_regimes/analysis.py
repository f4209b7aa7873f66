"""The behaviour regimes' figures over seeds, from their run files alone: the shares within 10%
(at the end of the worse phase, of each phase and per target policy), the learners' stability,
and the verdict against issue 19's bars."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from experiments.many_questions.analysis import interval

#: the issue's bars: at ε = 0.01 at least 90% within 10% (no seed diverged and
#: max_abs_theta_over_bound ≤ 2), at ε = 0.002 at least 80%
BARS = {"0.01": {"fraction": 0.9, "max_over_bound": 2.0}, "0.002": {"fraction": 0.8}}


def policy_shares(
    end_nrmse: dict[str, Sequence[float | None]], policies: Sequence[str], tolerance: float
) -> dict[str, float]:
    """Per target policy: the share of its questions within ``tolerance`` at the end of the
    worse phase (the smaller of the phases' shares), from one run's per-question NRMSEs at each
    phase's end (None where not finite, which counts as not within)."""
    out = {}
    for policy in dict.fromkeys(policies):
        cols = [d for d, p in enumerate(policies) if p == policy]
        shares = []
        for errors in end_nrmse.values():
            within = [errors[d] for d in cols]
            shares.append(sum(e is not None and e <= tolerance for e in within) / len(cols))
        out[policy] = min(shares)
    return out


def _shares(
    rows: Sequence[dict[str, Any]], policies: Sequence[str], tolerance: float
) -> dict[str, Any]:
    """The shares within 10% over the seeds' ``rows`` (learners' or ceilings'): at the end of
    the worse phase, of each phase, and per target policy (:func:`policy_shares`, within
    ``tolerance``, the runs' own)."""
    worse = interval([c["fraction_within_10pct"] for c in rows], share=True)
    phases = {
        p: interval([c["by_phase"][p] for c in rows], share=True) for p in rows[0]["by_phase"]
    }
    by_policy = [policy_shares(c["end_nrmse"], policies, tolerance) for c in rows]
    return {
        "fraction_within_10pct_mean": worse["mean"],
        "fraction_within_10pct_ci95": worse["ci95"],
        "fraction_within_10pct_by_seed": worse["by_seed"],
        "by_phase": {p: {"mean": v["mean"], "ci95": v["ci95"]} for p, v in phases.items()},
        "fraction_within_10pct_by_policy": {
            p: interval([b[p] for b in by_policy], share=True)["mean"] for p in by_policy[0]
        },
        "n_seeds": len(rows),
    }


def aggregate(
    runs: Sequence[dict[str, Any]], name: str, policies: Sequence[str], tolerance: float
) -> dict[str, Any]:
    """One (learner, ε)'s figures over its reported runs; ``policies`` is each question's π,
    ``tolerance`` the runs' NRMSE tolerance."""
    rows = [next(c for c in r["candidates"] if c["learner"] == name) for r in runs]
    over = [c["max_abs_prediction_over_bound"] for c in rows]
    return {
        "alpha_total": rows[0]["alpha_total"],
        **_shares(rows, policies, tolerance),
        "n_diverged": sum(c["diverged_at"] is not None for c in rows),
        "max_abs_theta_over_bound": None if None in over else max(over),
    }


def aggregate_ceiling(
    runs: Sequence[dict[str, Any]], policies: Sequence[str], tolerance: float
) -> dict[str, Any]:
    """One ε's features' ceiling (:mod:`.ceiling`) over its reported streams, on every scored
    visit and on the task's path alone, with the scored visits off that path per phase."""
    off_path = {
        p: interval([r["visits"][p]["scored_off_task_path"] for r in runs])["mean"]
        for p in runs[0]["visits"]
    }
    return {
        **_shares(runs, policies, tolerance),
        # None when a stream has a phase with no scored visit on the path (a large ε)
        "on_task_path": None
        if any(r["on_task_path"] is None for r in runs)
        else _shares([r["on_task_path"] for r in runs], policies, tolerance),
        "scored_off_task_path_mean": off_path,
        "scored_per_phase": {p: runs[0]["visits"][p]["scored"] for p in runs[0]["visits"]},
    }


def verdicts(learners: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The best learner per ε (highest mean share) and whether it meets the issue's bars."""
    out: dict[str, Any] = {}
    for key in next(iter(learners.values())):
        best = max(learners, key=lambda n: (learners[n][key]["fraction_within_10pct_mean"], n))
        cell = learners[best][key]
        bar = BARS.get(key)
        met = None
        if bar is not None:
            met = cell["fraction_within_10pct_mean"] >= bar["fraction"]
            if "max_over_bound" in bar:
                over = cell["max_abs_theta_over_bound"]
                met = met and cell["n_diverged"] == 0 and over is not None
                met = met and over <= bar["max_over_bound"]
        out[key] = {"best": best, "bar": bar, "bar_met": met}
    return out
