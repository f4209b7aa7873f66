"""The adaptation study's summaries: the selection, the per-learner table and the tests.

A robot not converged by a phase's end is censored: ``*_steps_mean`` averages the converged
robots, ``restricted_mean_*`` counts a censored one at the phase's length h (E[min(T, h)], a
lower bound that uses every robot; ``restricted_means`` at h/3, 2h/3 and h), and
``km_median_steps`` is the Kaplan–Meier median with its 95 % interval. The speed-up against
GQ(λ) is the ratio of restricted means at h, with a paired bootstrap interval over robots
(every learner runs on the same robots); the paired sign test and the log-rank test compare
the two learners' times with censoring.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from experiments.adaptation.panel import Member
from experiments.adaptation.settings import BASELINE, AdaptationSettings
from experiments.common.convergence import convergence_stats
from experiments.common.stats import (
    bootstrap_ratio_ci,
    km_median,
    logrank,
    mean_ci,
    paired_sign_test,
    restricted_means,
)


def _steps(rows: pd.DataFrame) -> list[int | None]:
    return [int(s) if s >= 0 else None for s in rows["convergence_step"]]


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def restricted_horizons(horizon: int) -> list[int]:
    """The three horizons of the restricted means, h/3, 2h/3 and h for a phase of h steps
    (10000, 20000 and 30000 for the 30000-step phases)."""
    return [horizon // 3, 2 * horizon // 3, horizon]


def censored_at(steps: list[int | None], horizon: int) -> list[float]:
    """min(T, h) per robot: a censored robot (None) counts as the phase's length h."""
    return [float(horizon if s is None else s) for s in steps]


def cell_summary(rows: pd.DataFrame, horizon: int, period_steps: int = 100) -> dict[str, Any]:
    """One learner at one α in one phase of ``horizon`` steps: convergence, first entry, final
    error, and why it leaves the band."""
    steps = _steps(rows.sort_values("robot"))
    conv = convergence_stats(steps, horizon)
    entered = rows.loc[rows["first_entry_step"] >= 0, "first_entry_step"]
    final = rows["final_error"].to_numpy(np.float64)
    final_mean, final_ci = mean_ci(list(np.minimum(final, 1e9)))
    return {
        **conv,
        "km_median_steps": km_median(steps, horizon),
        "restricted_means": restricted_means(steps, horizon, restricted_horizons(horizon)),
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


SELECTION_CRITERION = (
    "per learner, the setting of its grid with the least restricted mean steps to converge "
    "after the change on the selection robots (a robot not converged counts as the phase's "
    "length); ties go to more converged robots, then the smaller final error, then the "
    "smaller α (α₀), μ and ceiling; the same rule and the same α grid for every learner"
)


def member_key(m: Member) -> str:
    """A member's row label in the tables, e.g. ``autostep α=0.005 μ=0.1 α_max=0.05``."""
    if m.kind != "autostep":
        return f"{m.kind} α={m.alpha:g}"
    truncated = "" if m.rho_max is None or m.rho_max == math.inf else f" ρ_max={m.rho_max:g}"
    return f"autostep α={m.alpha:g} μ={m.mu:g} α_max={m.alpha_max:g}{truncated}"


def member_record(m: Member) -> dict[str, Any]:
    """A member's settings as JSON: α (α₀), and μ, α_max and ρ_max (None: none) for
    Autostep."""
    out: dict[str, Any] = {"alpha": m.alpha}
    if m.kind == "autostep":
        ceiling, rho_max = m.alpha_max, m.rho_max
        out |= {"mu": m.mu, "alpha_max": None if ceiling == math.inf else ceiling,
                "rho_max": None if rho_max is None or rho_max == math.inf else rho_max}  # fmt: skip
    return out


def select_settings(selection: pd.DataFrame, settings: AdaptationSettings) -> dict[str, Any]:
    """Each learner's setting on the selection run by :data:`SELECTION_CRITERION`: ``chosen``
    maps each learner to its :class:`Member`, ``table`` holds every member's cells."""
    period = settings.task().period_steps
    cells: dict[str, dict[str, Any]] = {}
    for key, rows in selection.groupby("member", sort=False):
        after = cell_summary(rows[rows["phase"] == "after_change"], settings.suspended_steps,
                             period)  # fmt: skip
        scratch = cell_summary(rows[rows["phase"] == "from_scratch"], settings.wood_steps, period)
        cells[str(key)] = {
            **{k: after[k] for k in ("restricted_mean_steps", "n_converged", "n_seeds",
                                     "final_relative_error")},
            "from_scratch_restricted_mean_steps": scratch["restricted_mean_steps"],
            "from_scratch_n_converged": scratch["n_converged"],
        }  # fmt: skip
    chosen: dict[str, Member] = {}
    for name in settings.learners:
        grid = settings.grid(name)
        missing = [member_key(m) for m in grid if member_key(m) not in cells]
        if missing:
            raise ValueError(f"the selection run lacks {name}'s settings {missing}")

        def rank(m: Member) -> tuple[float, ...]:
            c = cells[member_key(m)]
            error = c["final_relative_error"]
            return (c["restricted_mean_steps"], -c["n_converged"],
                    math.inf if error is None else error, m.alpha, m.mu or 0.0,
                    m.alpha_max or 0.0)  # fmt: skip

        chosen[name] = min(grid, key=rank)
    return {"chosen": chosen, "table": cells}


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
        first = report.loc[report["learner"] == name].iloc[0]
        alpha = float(first["alpha"])
        is_autostep = bool(np.isfinite(first["mu"]))
        entry: dict[str, Any] = {
            "member": str(first["member"]),
            "alpha": alpha,
            "mu": float(first["mu"]) if is_autostep else None,
            "alpha_max": _finite(float(first["alpha_max"])) if is_autostep else None,
            "rho_max": _finite(float(first["rho_max"])) if is_autostep else None,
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
                # the same robots, in the same order: a paired comparison
                mine, base = (_steps(phase_rows[n, p].sort_values("robot"))
                              for n in (name, BASELINE))  # fmt: skip
                entry[f"logrank_vs_gq_{p}"] = logrank(mine, base, h)
                entry[f"sign_test_vs_gq_{p}"] = paired_sign_test(mine, base)
                entry[f"speedup_{p}_ci95"] = bootstrap_ratio_ci(
                    censored_at(base, h), censored_at(mine, h), settings.seed, paired=True
                )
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
    ci = b["speedup_after_change_ci95"]
    checks = {
        "converged_share_at_least_80pct": b["n_converged"] >= 0.8 * b["n_seeds"],
        "speedup_at_least_5": (b["speedup_after_change"] or 0.0) >= 5.0,
        "final_error_within_bound": errors_ok[best],
    }
    return out | {
        "best_new_learner": best,
        "best_speedup_after_change": b["speedup_after_change"],
        "best_speedup_after_change_ci95": ci,
        "speedup_ci_above_5": ci[0] >= 5.0,
        "checks": checks,
        "meets_bar": all(checks.values()),
        "final_error_within_bound": errors_ok,
    }
