"""The adaptation study's report tables, from data/results.json alone
(``{{ table:adaptation_learners }}``, ``{{ table:adaptation_selection }}``)."""

from __future__ import annotations

from typing import Any

from experiments.adaptation.plot import LABELS
from experiments.table_columns import Column, Record, keyed_records, records_table
from experiments.tables import table

__all__ = ["learners_table", "selection_table"]


def _mean_steps(phase: Record) -> str:
    """A phase's mean convergence steps over the converged seeds, with its 95% CI if it has one."""
    mean, ci = phase["convergence_steps_mean"], phase["convergence_steps_ci95"]
    if mean is None:
        return "—"
    return f"{mean:.0f}" + (f" [{ci[0]:.0f}, {ci[1]:.0f}]" if ci else "")


def _logrank_p(test: Record | None) -> str:
    if test is None:
        return "(baseline)"
    p = test["p_value"]
    return "—" if p is None else f"{p:.2g}"


def _label(r: Record) -> str:
    name: str = r["learner"]
    return LABELS.get(name, name)


LEARNER = Column("learner", _label)

LEARNER_COLUMNS = (
    LEARNER,
    Column("α", "{alpha:g}"),
    Column("after change: converged", "{after_change.n_converged}/{after_change.n_seeds}"),
    Column("steps, mean of converged [95% CI]", lambda r: _mean_steps(r["after_change"])),
    Column("restricted mean steps", "{after_change.restricted_mean_steps:.0f}"),
    Column("speed-up vs GQ(λ)", "{speedup_after_change:.2f}×"),
    Column("log-rank p vs GQ(λ)", lambda r: _logrank_p(r.get("logrank_vs_gq_after_change"))),
    Column(
        "first entry into the band, mean steps",
        "{after_change.first_entry_steps_mean:.0f}",
        missing="—",
    ),
    Column(
        "steps outside the band after entry", "{after_change.outside_share_after_entry_mean:.1%}"
    ),
    Column("final error", "{final_relative_error:.2%}"),
    Column("from scratch: converged", "{from_scratch.n_converged}/{from_scratch.n_seeds}"),
    Column("steps, mean [95% CI]", lambda r: _mean_steps(r["from_scratch"])),
    Column("speed-up vs GQ(λ)", "{speedup_from_scratch:.2f}×"),
    Column("log-rank p", lambda r: _logrank_p(r.get("logrank_vs_gq_from_scratch"))),
)


@table("adaptation_learners")
def learners_table(results: dict[str, Any]) -> str:
    """Each learner at its chosen α on the reported run: after the change and from scratch."""
    learners = results["adaptation"]["learners"]
    return records_table(LEARNER_COLUMNS, keyed_records(learners, "learner"))


def _selection_column(alpha: str, chosen: dict[str, float]) -> Column:
    """One α of the grid, per learner: restricted mean steps (converged/n, final error), as
    "26283 (5/10, 3.7%)"; in bold where it is the learner's chosen α, with † where the α is not
    eligible."""
    return Column(
        f"α = {alpha}", lambda r: _selection_cell(r[alpha], float(alpha) == chosen[r["learner"]])
    )


def _selection_cell(cell: Record, chosen: bool) -> str:
    mark = "**" if chosen else ""
    dagger = "" if cell["eligible"] else " †"
    return (
        f"{mark}{cell['restricted_mean_steps']:.0f} ({cell['n_converged']}/{cell['n_seeds']}, "
        f"{100 * cell['final_relative_error']:.1f}%){mark}{dagger}"
    )


@table("adaptation_selection")
def selection_table(results: dict[str, Any]) -> str:
    """The α grid on the selection run: restricted mean steps after the change (converged/n)."""
    sel = results["adaptation"]["selection"]
    alphas = [f"{a:g}" for a in sel["alphas"]]
    columns = [LEARNER, *[_selection_column(a, sel["chosen"]) for a in alphas]]
    return records_table(columns, keyed_records(sel["table"], "learner"))
