"""Report tables of the full-speed Fig. 1, from data/results.json alone."""

from __future__ import annotations

from typing import Any

import pandas as pd

from experiments.fig1.tables import predicted, yes
from horde.robot.wheel import SURFACES


def surfaces(results: dict[str, Any]) -> pd.DataFrame:
    """The full-speed state's converged prediction against the time from steady full speed."""
    out = results["fig1_full_speed"]
    return pd.DataFrame(
        {
            "surface": s,
            "predicted (95% t-interval)": predicted(r),
            "from steady full speed": f"{r['empirical_steps']:.2f}",
            "error": f"{r['relative_error']:+.1%}",
            f"within {100 * out['agreement']:.0f}%": yes(r["agrees"]),
            "seed state (Fig. 1)": f"{results['fig1'][s]['predicted_steps']:.2f}",
            "empirical at the visits": f"{r['visit_empirical_steps']:.2f}",
            "converged after (steps)": (
                "not met" if r["converged_after_steps"] is None else r["converged_after_steps"]
            ),
            "seeds": r["n_seeds"],
        }
        for s in SURFACES
        for r in [out[s]]
    )


def top_level(results: dict[str, Any]) -> pd.DataFrame:
    """Why one more top level cannot do it: the readings it would have to separate."""
    return pd.DataFrame(
        {
            "surface": s,
            "free-running speed [rad/s]": f"{r['free_speed_rad_s']:.1f}",
            "reading at full speed [ticks]": r["steady_ticks"],
            "reading after one STOP step [ticks]": r["after_one_stop_ticks"],
            "steps of the stop that read level 7": r["level7_steps_after_stop"],
        }
        for s in SURFACES
        for r in [results["fig1_full_speed"]["top_level"][s]]
    )
