"""The adaptation study's report tables, from data/results.json alone
(``{{ table("adaptation.learners") }}``, ``{{ table("adaptation.selection") }}``)."""

from __future__ import annotations

from typing import Any

import pandas as pd

from experiments.adaptation.plot import LABELS


def _mean_steps(phase: dict[str, Any]) -> str:
    """A phase's mean convergence steps over the converged seeds, with its 95% CI if it has one."""
    mean, ci = phase["convergence_steps_mean"], phase["convergence_steps_ci95"]
    if mean is None:
        return "—"
    return f"{mean:.0f}" + (f" [{ci[0]:.0f}, {ci[1]:.0f}]" if ci else "")


def _logrank_p(test: dict[str, Any] | None) -> str:
    if test is None:
        return "(baseline)"
    return "—" if test["p_value"] is None else f"{test['p_value']:.2g}"


def _converged(phase: dict[str, Any]) -> str:
    return f"{phase['n_converged']}/{phase['n_seeds']}"


def learners(results: dict[str, Any]) -> pd.DataFrame:
    """Each learner at its chosen α on the reported run: after the change and from scratch."""
    columns = [
        "learner",
        "α",
        "after change: converged",
        "steps, mean of converged [95% CI]",
        "restricted mean steps",
        "speed-up vs GQ(λ)",
        "log-rank p vs GQ(λ)",
        "first entry into the band, mean steps",
        "steps outside the band after entry",
        "final error",
        "from scratch: converged",
        "steps, mean [95% CI]",
        "speed-up vs GQ(λ)",
        "log-rank p",
    ]
    rows = []
    for name, r in results["adaptation"]["learners"].items():
        after, scratch = r["after_change"], r["from_scratch"]
        entry = after["first_entry_steps_mean"]
        rows.append(
            [
                LABELS.get(name, name),
                f"{r['alpha']:g}",
                _converged(after),
                _mean_steps(after),
                f"{after['restricted_mean_steps']:.0f}",
                f"{r['speedup_after_change']:.2f}×",
                _logrank_p(r.get("logrank_vs_gq_after_change")),
                "—" if entry is None else f"{entry:.0f}",
                f"{after['outside_share_after_entry_mean']:.1%}",
                f"{r['final_relative_error']:.2%}",
                _converged(scratch),
                _mean_steps(scratch),
                f"{r['speedup_from_scratch']:.2f}×",
                _logrank_p(r.get("logrank_vs_gq_from_scratch")),
            ]
        )
    return pd.DataFrame(rows, columns=columns)


def _selection_cell(cell: dict[str, Any], chosen: bool) -> str:
    """Restricted mean steps (converged/n, final error), as "26283 (5/10, 3.7%)"; in bold where
    it is the learner's chosen α, with † where the α is not eligible."""
    mark = "**" if chosen else ""
    dagger = "" if cell["eligible"] else " †"
    return (
        f"{mark}{cell['restricted_mean_steps']:.0f} ({cell['n_converged']}/{cell['n_seeds']}, "
        f"{100 * cell['final_relative_error']:.1f}%){mark}{dagger}"
    )


def selection(results: dict[str, Any]) -> pd.DataFrame:
    """The α grid on the selection run: restricted mean steps after the change (converged/n)."""
    sel = results["adaptation"]["selection"]
    alphas = [f"{a:g}" for a in sel["alphas"]]
    return pd.DataFrame(
        {
            "learner": LABELS.get(name, name),
            **{
                f"α = {a}": _selection_cell(by_alpha[a], float(a) == sel["chosen"][name])
                for a in alphas
            },
        }
        for name, by_alpha in sel["table"].items()
    )
