"""The behaviour regimes' report tables, from data/results.json alone."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pandas as pd

__all__ = ["by_policy", "longer", "off_path", "shares", "stability"]

#: the features' ceiling's row label in the shares table
CEILING_LABEL = "features' ceiling (a least-squares answer fit to the truths)"


def _share(cell: dict[str, Any]) -> str:
    mean, ci = cell["fraction_within_10pct_mean"], cell["fraction_within_10pct_ci95"]
    if mean is None:
        return "–"
    return f"{mean:.0%}" if ci is None else f"{mean:.0%} ({ci[0]:.0%}–{ci[1]:.0%})"


def _over(x: float | None) -> str:
    if x is None:
        return "–"
    return f"{x:.2f}" if x < 100 else f"{x:.1e}"


def _by_learner(
    study: dict[str, Any], text: Callable[[dict[str, Any]], str]
) -> list[dict[str, str]]:
    """One row per learner, one column per ε: ``text`` of that (learner, ε)'s cell."""
    return [
        {"learner": f"`{name}`", **{f"ε = {e}": text(cells[e]) for e in study["epsilons"]}}
        for name, cells in study["learners"].items()
    ]


def shares(results: dict[str, Any]) -> pd.DataFrame:
    """Per learner and ε: the share of questions within 10% at the end of the worse phase, mean
    over the seeds with its 95% interval, and the α_total the selection chose; below them, the
    features' ceiling's share (:mod:`.ceiling`)."""
    study = results["behaviour_regimes"]
    rows = _by_learner(study, lambda c: f"{_share(c)}, α {c['alpha_total']:g}")
    ceiling = study["feature_ceiling"]["epsilons"]
    rows.append(
        {"learner": CEILING_LABEL, **{f"ε = {e}": _share(ceiling[e]) for e in study["epsilons"]}}
    )
    return pd.DataFrame(rows)


def stability(results: dict[str, Any]) -> pd.DataFrame:
    """Per learner and ε: the seeds whose horde diverged, and the largest |answer| over its
    question's bound (over demons, phases and seeds)."""
    study = results["behaviour_regimes"]

    def text(c: dict[str, Any]) -> str:
        largest = _over(c["max_abs_theta_over_bound"])
        return f"{c['n_diverged']}/{c['n_seeds']} diverged, max {largest}"

    return pd.DataFrame(_by_learner(study, text))


def longer(results: dict[str, Any]) -> pd.DataFrame:
    """The longer arm: per learner, the share within 10% at the end of the worse phase with the
    study's phases and with the longer ones (same seeds, ε and α), and the features' ceiling."""
    study = results["behaviour_regimes"]
    arm = study["longer_phases"]
    key = arm["epsilon"]
    short, long = f"{study['phases']['wood']} steps a phase", f"{arm['steps']} steps a phase"
    rows = [
        {"learner": f"`{name}`", short: _share(study["learners"][name][key]), long: _share(cell)}
        for name, cell in arm["learners"].items()
    ]
    rows.append({"learner": CEILING_LABEL, short: _share(study["feature_ceiling"]["epsilons"][key]),
                 long: _share(arm["feature_ceiling"])})  # fmt: skip
    return pd.DataFrame(rows)


#: the target policies' names in the by-policy table
POLICY_LABELS = {
    "STOP": "π = STOP (always stop)",
    "ROTATE": "π = ROTATE (always rotate)",
    "task": "π = the task's square wave",
    "b": "π = b (the behaviour's own)",
}


def by_policy(results: dict[str, Any]) -> pd.DataFrame:
    """Per target policy: the best learner's share within 10% at the end of the worse phase at
    ε = 0.01 and 0.002 and in the longer arm, each beside the features' ceiling's (means over
    the seeds)."""
    study = results["behaviour_regimes"]
    arm = study["longer_phases"]
    columns = []
    for key in ("0.01", "0.002"):
        best = study["verdicts"][key]["best"]
        columns.append((f"`{best}`, ε = {key}", study["learners"][best][key]))
        columns.append((f"ceiling, ε = {key}", study["feature_ceiling"]["epsilons"][key]))
    best_longer = max(
        arm["learners"], key=lambda n: arm["learners"][n]["fraction_within_10pct_mean"]
    )
    steps = f"{arm['steps']}-step phases"
    columns.append(
        (f"`{best_longer}`, ε = {arm['epsilon']}, {steps}", arm["learners"][best_longer])
    )
    columns.append((f"ceiling, {steps}", arm["feature_ceiling"]))
    policies = columns[0][1]["fraction_within_10pct_by_policy"]
    rows = [
        {"target policy": POLICY_LABELS.get(p, p),
         **{name: f"{cell['fraction_within_10pct_by_policy'][p]:.0%}" for name, cell in columns}}
        for p in policies
    ]  # fmt: skip
    return pd.DataFrame(rows)


def off_path(results: dict[str, Any]) -> pd.DataFrame:
    """Per ε (and the longer arm): the scored visits that lie off the task's path (an off-task
    action in the last ``off_task_steps`` steps), mean per phase over the seeds, and the
    features' ceiling's share within 10% at the end of the worse phase on every scored visit
    and on the task's path alone."""
    study = results["behaviour_regimes"]
    ceiling = study["feature_ceiling"]
    arm = study["longer_phases"]
    cells = [(f"{e}", ceiling["epsilons"][e]) for e in study["epsilons"]]
    cells.append((f"{arm['epsilon']}, {arm['steps']}-step phases", arm["feature_ceiling"]))
    rows = []
    for label, cell in cells:
        off = cell["scored_off_task_path_mean"]
        scored = cell["scored_per_phase"]
        path = cell["on_task_path"]
        rows.append({
            "ε": label,
            "scored visits off the path: wood, suspended": ", ".join(
                f"{off[p]:.1f} of {scored[p]}" for p in off
            ),
            "ceiling, every scored visit": _share(cell),
            "ceiling, on the task's path": "–" if path is None else _share(path),
        })  # fmt: skip
    return pd.DataFrame(rows)
