"""The Critterbot replay's report table, from data/results.json alone."""

from __future__ import annotations

from typing import Any

from experiments.table_columns import Column, keyed_records, records_table
from experiments.tables import table
from horde.robot.encoding import FIG1_LEVEL

__all__ = ["wheels_table"]

WHEEL_COLUMNS = (
    Column("wheel", "{wheel}"),
    Column("predicted (steps of 10 ms)", "{predicted_steps:.1f}", missing="–"),
    Column("log's time at the visits", "{empirical_steps:.1f}", missing="–"),
    Column("visits (censored)", "{visits} ({censored_visits})"),
    Column("log's time from STOP onsets", "{segment_start_steps:.1f}", missing="–"),
    Column(f"STOP onsets at level {FIG1_LEVEL}", "{segment_starts}"),
)


@table("critterbot_wheels")
def wheels_table(results: dict[str, Any]) -> str:
    """The demon on each wheel of the real Critterbot log, against the log's own stop times."""
    wheels = results["critterbot"]["wheels"]
    return records_table(WHEEL_COLUMNS, keyed_records(wheels, "wheel"))
