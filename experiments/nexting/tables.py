"""Nexting's report table, from data/results.json alone (``{{ table:nexting_by_gamma }}``)."""

from __future__ import annotations

from typing import Any

from experiments.table_columns import Column, keyed_records, records_table
from experiments.tables import table

__all__: list[str] = []

BY_GAMMA_COLUMNS = (
    Column("γ", "{gamma}"),
    Column("demons", "{n_demons}"),
    Column("median NRMSE, first window", "{nrmse_median_first_window:.3f}"),
    Column("median NRMSE, second half", "{nrmse_median_second_half:.3f}"),
    Column("90th percentile, second half", "{nrmse_q90_second_half:.3f}"),
    Column("persistence, median, second half", "{persistence_nrmse_median_second_half:.3f}"),
    Column(
        "demons beating persistence, second half",
        "{fraction_beating_persistence_second_half:.0%}",
    ),
)


@table("nexting_by_gamma")
def _nexting_table(results: dict[str, Any]) -> str:
    by_gamma = results["nexting"]["by_gamma"]
    return records_table(BY_GAMMA_COLUMNS, keyed_records(by_gamma, "gamma"))
