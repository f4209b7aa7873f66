"""The adaptation study's summaries: α selection, the per-learner table and the tests.

A robot not converged by a phase's end is censored: ``*_steps_mean`` averages the converged
robots, ``restricted_mean_*`` counts a censored one at the phase's length (a lower bound that
uses every robot). The speed-up against GQ(λ) is the ratio of restricted means; the log-rank
test compares the two samples with censoring.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from experiments.adaptation.settings import BASELINE, AdaptationSettings
from experiments.common.convergence import convergence_stats
from experiments.common.stats import logrank, mean_ci


def _steps(rows: pd.DataFrame) -> list[int | None]:
    return [int(s) if s >= 0 else None for s in rows["convergence_step"]]


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def cell_summary(rows: pd.DataFrame, horizon: int, period_steps: int = 100) -> dict[str, Any]:
    """One learner at one α in one phase of ``horizon`` steps: convergence, first entry, final
    error, and why it leaves the band."""
    conv = convergence_stats(_steps(rows), horizon)
    entered = rows.loc[rows["first_entry_step"] >= 0, "first_entry_step"]
    final = rows["final_error"].to_numpy(np.float64)
    final_mean, final_ci = mean_ci(list(np.minimum(final, 1e9)))
    return {
        **conv,
        "first_entry_steps_mean": _finite(float(entered.mean())) if len(entered) else None,
        "n_entered": len(entered),
        "outside_share_after_entry_mean": _finite(float(rows["outside_share_after_entry"].mean())),
        "final_relative_error": _finite(final_mean),
        "final_relative_error_ci95": final_ci,
        "signed_final_error_mean": _finite(float(rows["signed_final_error"].mean())),
        "truth_mean": _finite(float(rows["truth"].mean())),
        "band_exits_per_robot": float(rows["band_exits"].mean()),
        "band_exits_at_live_cut_share": _finite(
            float(rows["band_exits_at_live_cut"].sum() / max(int(rows["band_exits"].sum()), 1))
        )
        if rows["band_exits"].sum() > 0
        else None,
        "steps_at_live_cut_share": float(rows["steps_at_live_cut_share"].mean()),
        "swing_relative": _finite(float((rows["swing_steps"] / rows["truth"]).mean())),
        "visits_per_period": float(rows["visits"].mean()) * period_steps / horizon,
    }


def select_alphas(selection: pd.DataFrame, settings: AdaptationSettings) -> dict[str, Any]:
    """Each learner's best α on the selection run: among the α that converge from scratch on
    ``eligible_share`` of the robots (all, if none does), the least restricted mean steps after
    the change; ties go to more converged robots, the smaller final error, the smaller α."""
    chosen: dict[str, float] = {}
    table: dict[str, dict[str, Any]] = {}
    period = settings.task().period_steps
    for name in settings.learners:
        mine = selection[selection["learner"] == name]
        cells: dict[float, dict[str, Any]] = {}
        scratch: dict[float, dict[str, Any]] = {}
        for alpha in sorted(float(a) for a in mine["alpha"].unique()):
            rows = mine[mine["alpha"] == alpha]
            after = rows[rows["phase"] == "after_change"]
            cells[alpha] = cell_summary(after, settings.suspended_steps, period)
            from_scratch = rows[rows["phase"] == "from_scratch"]
            scratch[alpha] = cell_summary(from_scratch, settings.wood_steps, period)
        share = settings.eligible_share
        eligible = [a for a in cells if scratch[a]["n_converged"] >= share * scratch[a]["n_seeds"]]
        eligible = eligible or list(cells)
        chosen[name] = min(eligible, key=lambda a: (
            cells[a]["restricted_mean_steps"], -cells[a]["n_converged"],
            cells[a]["final_relative_error"], a))  # fmt: skip
        table[name] = {
            f"{a:g}": {
                **{k: c[k] for k in ("restricted_mean_steps", "n_converged", "n_seeds",
                                     "final_relative_error")},
                "from_scratch_n_converged": scratch[a]["n_converged"],
                "eligible": a in eligible,
            }
            for a, c in cells.items()
        }  # fmt: skip
    return {"chosen": chosen, "table": table}


def learner_results(report: pd.DataFrame, settings: AdaptationSettings) -> dict[str, Any]:
    """The reported run's entry per learner (at its chosen α), with the log-rank tests and
    speed-ups against GQ(λ), and whether the issue's bar is met."""
    horizons = {"from_scratch": settings.wood_steps, "after_change": settings.suspended_steps}
    phase_rows = {
        (name, p): report[(report["learner"] == name) & (report["phase"] == p)]
        for name in settings.learners
        for p in horizons
    }
    cells = {key: cell_summary(rows, horizons[key[1]], settings.task().period_steps)
             for key, rows in phase_rows.items()}  # fmt: skip
    learners: dict[str, Any] = {}
    for name in settings.learners:
        after, scratch = cells[name, "after_change"], cells[name, "from_scratch"]
        alpha = float(report.loc[report["learner"] == name, "alpha"].iloc[0])
        entry: dict[str, Any] = {
            "alpha": alpha,
            "convergence_after_change_steps_mean": after["convergence_steps_mean"],
            "convergence_after_change_ci95": after["convergence_steps_ci95"],
            "n_converged": after["n_converged"],
            "n_seeds": after["n_seeds"],
            "convergence_from_scratch_steps_mean": scratch["convergence_steps_mean"],
            "final_relative_error": after["final_relative_error"],
            "after_change": after,
            "from_scratch": scratch,
            "speedup_after_change": _ratio(cells[BASELINE, "after_change"], after),
            "speedup_from_scratch": _ratio(cells[BASELINE, "from_scratch"], scratch),
            # a λ = 1 demon of an aliased state visited n times in a row moves within a run by
            # about α n²/2 steps (its interim targets bootstrap from the state itself)
            "swing_predicted_relative": alpha * after["visits_per_period"] ** 2 / 2
            / after["truth_mean"],
            "first_entry_speedup_after_change": _ratio(
                cells[BASELINE, "after_change"], after, "first_entry_steps_mean"
            ),
        }  # fmt: skip
        if name != BASELINE:
            for p, h in horizons.items():
                mine, base = (_steps(phase_rows[n, p]) for n in (name, BASELINE))
                entry[f"logrank_vs_gq_{p}"] = logrank(mine, base, h)
        learners[name] = entry
    return {"learners": learners, **_verdict(learners, settings)}


def _ratio(base: dict[str, Any], other: dict[str, Any], key: str = "restricted_mean_steps"
           ) -> float | None:  # fmt: skip
    b, o = base[key], other[key]
    return None if b is None or o is None or o <= 0 else float(b) / float(o)


def _verdict(learners: dict[str, Any], settings: AdaptationSettings) -> dict[str, Any]:
    """The issue's bar for the best new learner (the largest speed-up after the change)."""
    base_error = learners[BASELINE]["final_relative_error"]
    error_bound = max(base_error if base_error is not None else 0.0, settings.band)
    new = [n for n in learners if n != BASELINE]
    out: dict[str, Any] = {"baseline": BASELINE, "final_error_bound": error_bound}
    if not new:
        return out
    errors_ok = {n: learners[n]["final_relative_error"] is not None
                 and learners[n]["final_relative_error"] <= error_bound for n in new}  # fmt: skip
    best = max(new, key=lambda n: (learners[n]["speedup_after_change"] or 0.0, n))
    b = learners[best]
    checks = {
        "converged_share_at_least_80pct": b["n_converged"] >= 0.8 * b["n_seeds"],
        "speedup_at_least_5": (b["speedup_after_change"] or 0.0) >= 5.0,
        "final_error_within_bound": errors_ok[best],
    }
    return out | {
        "best_new_learner": best,
        "best_speedup_after_change": b["speedup_after_change"],
        "checks": checks,
        "meets_bar": all(checks.values()),
        "final_error_within_bound": errors_ok,
    }
