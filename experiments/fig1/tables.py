"""Fig. 1's report tables, built from data/results.json alone (``{{ table:fig1_… }}``).

Its estimate-against-truth columns are shared with the full-speed Fig. 1's tables.
"""

from __future__ import annotations

from typing import Any

from experiments.table_columns import Column, keyed_records, records_table
from experiments.tables import table
from horde.robot.wheel import SURFACES

__all__ = [
    "EMPIRICAL",
    "ERROR",
    "PREDICTED",
    "SEEDS",
    "SURFACE",
    "ablation_table",
    "agreement_column",
    "settings_table",
    "surfaces_table",
    "visits_table",
]

SURFACE = Column("surface", "{surface}")
PREDICTED = Column("predicted (95% t-interval)", "{predicted_steps:.2f} ± {predicted_ci95:.2f}")
EMPIRICAL = Column("empirical at the visits", "{empirical_steps:.2f}")
ERROR = Column("error", "{relative_error:+.1%}")
SEEDS = Column("seeds", "{n_seeds}")


def agreement_column(agreement: float) -> Column:
    """Whether the prediction is within ``agreement`` (a fraction) of the truth; a miss in bold."""
    return Column(f"within {100 * agreement:.0f}%", lambda r: "yes" if r["agrees"] else "**no**")


@table("fig1_surfaces")
def surfaces_table(results: dict[str, Any]) -> str:
    """Predicted vs empirical stopping time of (level 7, STOP), every surface."""
    fig1 = results["fig1"]
    columns = (
        SURFACE,
        PREDICTED,
        EMPIRICAL,
        ERROR,
        agreement_column(fig1["agreement"]),
        Column("from steady full speed", "{full_speed_steps:.1f}"),
        Column("visits per seed in the last window", "{visits_per_seed:.0f}"),
        Column(
            "converged after (steps)",
            lambda r: f"{r['converged_after_steps']}" if r["converged"] else "not converged",
        ),
        SEEDS,
    )
    return records_table(columns, keyed_records(fig1, "surface", SURFACES))


ABLATION_COLUMNS = (
    Column("α", "{alpha:g}"),
    Column("λ", "{lam:g}"),
    Column("ε", "{epsilon:g}"),
    PREDICTED,
    EMPIRICAL,
    ERROR,
    Column("criterion met", lambda r: "yes" if r["converged"] else "no"),
    SEEDS,
)


@table("fig1_ablation")
def ablation_table(results: dict[str, Any]) -> str:
    """Suspended alone under other (α, λ, ε): what each choice does to the estimate."""
    return records_table(ABLATION_COLUMNS, results["fig1"]["ablation"])


def _steps_left(share: dict[str, float]) -> str:
    """The share of the visits with each number of steps left, most first: "3: 40%, 2: 60%"."""
    ordered = sorted(share.items(), key=lambda kv: -int(kv[0]))
    return ", ".join(f"{k}: {100 * v:.0f}%" if v >= 0.005 else f"{k}: <1%" for k, v in ordered)


VISITS_COLUMNS = (
    SURFACE,
    Column("steps from steady full speed", "{full_speed_steps:.0f}"),
    Column("steps left at the visits (share)", lambda r: _steps_left(r["visit_steps_share"])),
)


@table("fig1_visits")
def visits_table(results: dict[str, Any]) -> str:
    """How many steps were left at the visits to (level 7, STOP): the aliasing, per surface."""
    return records_table(VISITS_COLUMNS, keyed_records(results["fig1"], "surface", SURFACES))


#: a setting may be None, and the table says so
SETTINGS_COLUMNS = (Column("setting", "`{setting}`"), Column("value", lambda r: str(r["value"])))


@table("fig1_settings")
def settings_table(results: dict[str, Any]) -> str:
    """The settings of the Fig. 1 run."""
    settings = results["fig1"]["settings"]
    records = [{"setting": k, "value": v} for k, v in settings.items()]
    return records_table(SETTINGS_COLUMNS, records)
