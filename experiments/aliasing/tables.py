"""The aliasing study's report table, from data/results.json alone."""

from __future__ import annotations

from typing import Any

import pandas as pd

__all__ = ["fixed_points"]


def _steps(x: float | None) -> str:
    return "–" if x is None else f"{x:.1f}"


def fixed_points(results: dict[str, Any]) -> pd.DataFrame:
    """Per surface: the exploratory STOPs at full speed in ROTATE mode, how many stayed in that
    state, the bounded-trace demon's fixed point there against the truth, and what it learned."""
    study = results["aliasing"]
    steps = study["settings"]["steps_per_surface"]
    return pd.DataFrame(
        {
            "surface": surface,
            "STOPs at (level 7, ROTATE mode)": f"{r['focus_stops']:,}",
            "stayed there": f"{r['focus_stop_stays']:,} ({r['p_stay']:.1%})",
            "fixed point of Q(·, STOP) there [steps]": _steps(r["fixed_point_focus"]),
            "true steps to stop (mean, max)": (
                f"{_steps(r['true_steps_focus_mean'])}, {r['true_steps_focus_max']}"
            ),
            f"learned after {steps:,} steps": _steps(r["learned_focus"]),
            "fixed point at Fig. 1's (level 7, STOP mode)": _steps(r["fixed_point_fig1_state"]),
        }
        for surface, r in ((s, study[s]) for s in ("wood", "suspended"))
    )
