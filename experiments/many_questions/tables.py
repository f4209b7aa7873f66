"""The report's table of the many-questions horde, from data/results.json alone."""

from __future__ import annotations

from typing import Any

from experiments.table_columns import Column, keyed_records, records_table
from experiments.tables import table

__all__ = ["family_table"]

NOT_WITHIN = "not within at the end"


def _family(name: str) -> str:
    """A family's name for a Markdown cell: "speed|STOP" → "speed, π = STOP" (no bar)."""
    signal, _, policy = name.partition("|")
    return f"{signal}, π = {policy}" if policy else name.replace("_", " ")


def _within(phase: str) -> Column:
    """The share of the questions within 10% of their truth at the end of ``phase``."""
    return Column(
        f"within 10%, end of {phase}",
        lambda f: f"{f['by_phase'][phase]['fraction_within_10pct']:.0%}",
    )


@table("many_questions_families")
def family_table(results: dict[str, Any]) -> str:
    """One row per family and one for all questions: size, the fraction within 10% at the end
    of each phase, the median error, and the (re-)convergence steps."""
    r = results["many_questions"]
    phases = list(r["by_phase"])
    columns = (
        Column("family", lambda f: _family(f["family"])),
        Column("questions", "{n}"),
        Column("off-policy", "{n_off_policy}"),
        *[_within(p) for p in phases],
        Column("median error (worse phase)", "{median_relative_error:.1%}", missing="∞"),
        Column(f"steps to converge ({phases[0]})", "{convergence_steps:.0f}", missing=NOT_WITHIN),
        Column(
            f"steps to re-converge ({phases[-1]})", "{reconvergence_steps:.0f}", missing=NOT_WITHIN
        ),
    )
    everything = {**r, "n": r["n_questions"], "family": "**all**"}
    families = [*keyed_records(r["families"], "family"), everything]
    # a family without off-policy questions may leave the count out
    return records_table(columns, [{"n_off_policy": 0, **f} for f in families])
