"""The behaviour regimes' report tables, from data/results.json alone."""

from __future__ import annotations

from typing import Any

import pandas as pd

__all__ = ["shares", "stability"]


def _share(cell: dict[str, Any]) -> str:
    mean, ci = cell["mean"], cell["ci95"]
    if mean is None:
        return "–"
    return f"{mean:.0%}" if ci is None else f"{mean:.0%} ({ci[0]:.0%}–{ci[1]:.0%})"


def shares(results: dict[str, Any]) -> pd.DataFrame:
    """Per learner and ε: the share of questions within 10% at the end of the worse phase, mean
    over the seeds with its 95% interval, and the α_total the selection chose."""
    study = results["behaviour_regimes"]
    rows = []
    for name, cells in study["learners"].items():
        row = {"learner": f"`{name}`"}
        for e in study["epsilons"]:
            c = cells[e]
            share = {
                "mean": c["fraction_within_10pct_mean"],
                "ci95": c["fraction_within_10pct_ci95"],
            }
            row[f"ε = {e}"] = f"{_share(share)}, α {c['alpha_total']:g}"
        rows.append(row)
    return pd.DataFrame(rows)


def _over(x: float | None) -> str:
    if x is None:
        return "–"
    return f"{x:.2f}" if x < 100 else f"{x:.1e}"


def stability(results: dict[str, Any]) -> pd.DataFrame:
    """Per learner and ε: the seeds whose horde diverged, and the largest |answer| over its
    question's bound (over demons, phases and seeds)."""
    study = results["behaviour_regimes"]
    rows = []
    for name, cells in study["learners"].items():
        row = {"learner": f"`{name}`"}
        for e in study["epsilons"]:
            c = cells[e]
            largest = _over(c["max_abs_theta_over_bound"])
            row[f"ε = {e}"] = f"{c['n_diverged']}/{c['n_seeds']} diverged, max {largest}"
        rows.append(row)
    return pd.DataFrame(rows)
