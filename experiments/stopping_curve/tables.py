"""Report tables of the stopping curve T(v), from data/results.json alone."""

from __future__ import annotations

from typing import Any

import pandas as pd

from experiments.fig1.tables import predicted
from horde.robot.wheel import SURFACES


def summary(results: dict[str, Any]) -> pd.DataFrame:
    """Per surface: grid points, the judged ones and how many agree, and the speeds covered."""
    out = results["stopping_curve"]
    rows = []
    for s in SURFACES:
        m = out[f"{s}_summary"]
        # the speeds that the coasts start from: full speed, then after bursts of 1, 2, … steps
        starts = [m["top_speed_rad_s"], *m["burst_end_speeds_rad_s"]]
        share = m["share_within_agreement"]
        rows.append(
            {
                "surface": s,
                "speeds visited in the STOP half [rad/s]": f"0–{m['top_speed_rad_s']:.1f}",
                "coasts start from (full speed, bursts of 1, 2, … steps) [rad/s]": ", ".join(
                    f"{v:.1f}" for v in starts
                ),
                "fewest visits of a bin above rest": m["fewest_stop_mode_visits_moving"],
                "grid points with visits": f"{m['n_points']} of {m['n_grid']}",
                f"points with ≥ {out['min_visits']} visits": m["judged_points"],
                f"of those within {100 * out['agreement']:.0f}%": m["points_within_agreement"],
                "share": "—" if share is None else f"{share:.0%}",
                "STOP-half visits in the window": m["stop_mode_visits"],
            }
        )
    return pd.DataFrame(rows)


def points(results: dict[str, Any]) -> pd.DataFrame:
    """Every point of every curve: speed, prediction, truth, error and visits."""
    return pd.DataFrame(
        {
            "surface": s,
            "speed [rad/s]": f"{p['speed_rad_s']:.1f}",
            "predicted steps (95% t-interval)": predicted(p),
            "simulator steps": f"{p['empirical_steps']:.2f}",
            "error": f"{p['predicted_steps'] / p['empirical_steps'] - 1:+.1%}",
            "visits": p["visits"],
        }
        for s in SURFACES
        for p in results["stopping_curve"][s]
    )
