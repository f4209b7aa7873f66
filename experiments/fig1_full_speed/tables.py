"""Report tables of the full-speed Fig. 1 and the stopping curve, from data/results.json alone."""

from __future__ import annotations

from typing import Any

from experiments.fig1.tables import ERROR, PREDICTED, SEEDS, SURFACE, agreement_column
from experiments.table_columns import Column, Record, keyed_records, records_table
from experiments.tables import table
from horde.robot.wheel import SURFACES

__all__ = ["curve_points_table", "curve_summary_table", "surfaces_table", "top_level_table"]


@table("fig1_full_speed_surfaces")
def surfaces_table(results: dict[str, Any]) -> str:
    """The full-speed state's converged prediction against the time from steady full speed."""
    out = results["fig1_full_speed"]
    seed = results.get("fig1", {})
    columns = (
        SURFACE,
        PREDICTED,
        Column("from steady full speed", "{empirical_steps:.2f}"),
        ERROR,
        agreement_column(out["agreement"]),
        Column("seed state (Fig. 1)", "{seed_state_predicted_steps:.2f}", missing="—"),
        Column("empirical at the visits", "{visit_empirical_steps:.2f}"),
        Column("converged after (steps)", "{converged_after_steps}", missing="not met"),
        SEEDS,
    )
    records = [
        {**r, "seed_state_predicted_steps": seed.get(r["surface"], {}).get("predicted_steps")}
        for r in keyed_records(out, "surface", SURFACES)
    ]
    return records_table(columns, records)


TOP_LEVEL_COLUMNS = (
    SURFACE,
    Column("free-running speed [rad/s]", "{free_speed_rad_s:.1f}"),
    Column("reading at full speed [ticks]", "{steady_ticks}"),
    Column("reading after one STOP step [ticks]", "{after_one_stop_ticks}"),
    Column("steps of the stop that read level 7", "{level7_steps_after_stop}"),
)


@table("fig1_full_speed_top_level")
def top_level_table(results: dict[str, Any]) -> str:
    """Why one more top level cannot do it: the readings it would have to separate."""
    check = results["fig1_full_speed"]["top_level"]
    return records_table(TOP_LEVEL_COLUMNS, keyed_records(check, "surface", SURFACES))


def _coast_starts(m: Record) -> str:
    """The speeds that the coasts start from: full speed, then after bursts of 1, 2, … steps."""
    return ", ".join(f"{v:.1f}" for v in [m["top_speed_rad_s"], *m["burst_end_speeds_rad_s"]])


@table("stopping_curve_summary")
def curve_summary_table(results: dict[str, Any]) -> str:
    """Per surface: grid points, the judged ones and how many agree, and the speeds covered."""
    out = results["stopping_curve"]
    columns = (
        SURFACE,
        Column("speeds visited in the STOP half [rad/s]", "0–{top_speed_rad_s:.1f}"),
        Column("coasts start from (full speed, bursts of 1, 2, … steps) [rad/s]", _coast_starts),
        Column("fewest visits of a bin above rest", "{fewest_stop_mode_visits_moving}"),
        Column("grid points with visits", "{n_points} of {n_grid}"),
        Column(f"points with ≥ {out['min_visits']} visits", "{judged_points}"),
        Column(f"of those within {100 * out['agreement']:.0f}%", "{points_within_agreement}"),
        Column("share", "{share_within_agreement:.0%}", missing="—"),
        Column("STOP-half visits in the window", "{stop_mode_visits}"),
    )
    summaries = {s: out[f"{s}_summary"] for s in SURFACES}
    return records_table(columns, keyed_records(summaries, "surface"))


POINT_COLUMNS = (
    SURFACE,
    Column("speed [rad/s]", "{speed_rad_s:.1f}"),
    Column("predicted steps (95% t-interval)", PREDICTED.cell),
    Column("simulator steps", "{empirical_steps:.2f}"),
    Column("error", lambda p: f"{p['predicted_steps'] / p['empirical_steps'] - 1:+.1%}"),
    Column("visits", "{visits}"),
)


@table("stopping_curve_points")
def curve_points_table(results: dict[str, Any]) -> str:
    """Every point of every curve: speed, prediction, truth, error and visits."""
    out = results["stopping_curve"]
    points = [{"surface": s, **p} for s in SURFACES for p in out[s]]
    return records_table(POINT_COLUMNS, points)
