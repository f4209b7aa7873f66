"""The numbers of the full-speed Fig. 1: convergence, intervals, and the representation check.

The convergence criterion and the interval are Fig. 1's (``paper/sections/fig1.md.in``):
consecutive windows of the seed-mean prediction, converged at the end of the first window from
which on each window mean is within ``tolerance`` (relative) of the one before
(:func:`experiments.common.convergence.converged_at`); intervals are
Student-t over the robots, mean ± t_{0.975, n−1} · s / √n
(:func:`experiments.common.stats.t_half_width`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from horde.robot.truth import Trajectory, hold, roll_out
from horde.robot.wheel import LEVEL_EDGES_COUNTS_PER_S, STOP, WheelBatch, make_params, steady_state

__all__ = ["top_level_check"]


def top_level_check(surfaces: list[str], control_period_s: float = 0.1) -> dict[str, Any]:
    """Could one more velocity level, placed at the free-running speed, tell the first step of
    a stop from full speed apart from the next ones on every surface?

    Per surface: the reading at steady full speed (the first STOP step's state) and the
    reading after one step of STOP (the second step's state). A top-level edge e separates
    them iff second < e ≤ steady; one edge serves every surface iff the intervals
    (second, steady] intersect. Also, per surface, how many steps of its stop from full
    speed still read level 7 (the seed's top level, which the previous-action bit splits).
    """
    out: dict[str, Any] = {}
    top_edge = float(LEVEL_EDGES_COUNTS_PER_S[-1]) * control_period_s
    for surface in surfaces:
        params = make_params(surface, control_period_s=control_period_s)
        wheel = WheelBatch(surface, 1, control_period_s=control_period_s)
        start = steady_state(params, 1)
        spin = Trajectory()
        roll_out(wheel, start, hold(1 - STOP, 1), max_steps=1, observe=spin)
        coast = Trajectory()
        roll_out(wheel, start, hold(STOP, 1), max_steps=2000,
                 terminal=lambda ticks: ticks == 0, observe=coast)  # fmt: skip
        ticks = coast.array("ticks")[:, 0]
        out[surface] = {
            "steady_ticks": int(spin.array("ticks")[0, 0]),
            "after_one_stop_ticks": int(ticks[0]),
            "free_speed_rad_s": round(params.free_speed_rad_s, 4),
            "level7_steps_after_stop": int(1 + np.sum(ticks >= top_edge)),
        }
    low = max(v["after_one_stop_ticks"] for v in out.values())
    high = min(v["steady_ticks"] for v in out.values())
    out["common_top_edge_exists"] = bool(low < high)
    out["highest_after_one_stop_ticks"] = low
    out["lowest_steady_ticks"] = high
    return out
