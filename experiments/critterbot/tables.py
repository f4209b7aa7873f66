"""The Critterbot replay's report table, from data/results.json alone."""

from __future__ import annotations

from typing import Any

import pandas as pd

from horde.encoding import FIG1_LEVEL

__all__ = ["wheels"]


def _steps(x: float | None) -> str:
    return "–" if x is None else f"{x:.1f}"


def wheels(results: dict[str, Any]) -> pd.DataFrame:
    """The demon on each wheel of the real Critterbot log, against the log's own stop times."""
    return pd.DataFrame(
        {
            "wheel": wheel,
            "predicted (steps of 10 ms)": _steps(r["predicted_steps"]),
            "log's time at the visits": _steps(r["empirical_steps"]),
            "visits (censored)": f"{r['visits']} ({r['censored_visits']})",
            "log's time from STOP onsets": _steps(r["segment_start_steps"]),
            f"STOP onsets at level {FIG1_LEVEL}": r["segment_starts"],
        }
        for wheel, r in results["critterbot"]["wheels"].items()
    )
