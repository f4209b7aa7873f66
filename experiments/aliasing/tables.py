"""The aliasing study's report tables, from data/results.json alone."""

from __future__ import annotations

from typing import Any

import pandas as pd

__all__ = ["exploratory_stops", "fixed_points"]

SURFACES = ("wood", "suspended")
#: how the report names each demon's state
STATE_NAMES = {
    "seed_states": "the seed's 16 (level, desired mode)",
    "level_states": "the velocity level alone (8)",
}


def _steps(x: float | None) -> str:
    return "–" if x is None else f"{x:.1f}"


def exploratory_stops(results: dict[str, Any]) -> pd.DataFrame:
    """Per surface: the STOPs the behaviour took at full speed in ROTATE mode, how many left
    the wheel in that state, and the true steps to stop from them."""
    study = results["aliasing"]
    return pd.DataFrame(
        {
            "surface": surface,
            "STOPs at (level 7, ROTATE mode)": f"{r['focus_stops']:,}",
            "stayed there": f"{r['focus_stop_stays']:,} ({r['p_stay']:.1%})",
            "true steps to stop (mean, max)": (
                f"{_steps(r['true_steps_focus_mean'])}, {r['true_steps_focus_max']}"
            ),
        }
        for surface, r in ((s, study[s]) for s in SURFACES)
    )


def fixed_points(results: dict[str, Any]) -> pd.DataFrame:
    """Per surface and demon state: the fixed point of Q(·, STOP) at full speed (in ROTATE
    mode for the seed's states), against the truth, what the demon learned, and the largest
    fixed point over the states against the soak's bar."""
    study = results["aliasing"]
    steps = study["settings"]["steps_per_surface"]
    bar = study["twice_largest_true_answer"]
    return pd.DataFrame(
        {
            "surface": surface,
            "demon's state": STATE_NAMES[states],
            "fixed point at full speed [steps]": _steps(d["fixed_point_focus"]),
            "× the truth": "–"
            if d["fixed_point_over_truth"] is None
            else (f"{d['fixed_point_over_truth']:.2f}"),
            f"learned after {steps:,} steps": _steps(d["learned_focus"]),
            f"largest fixed point (bar: {bar:.0f})": _steps(d["fixed_point_largest"]),
        }
        for surface in SURFACES
        for states, d in study[surface].items()
        if states in STATE_NAMES
    )
