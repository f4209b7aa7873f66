"""The replay's velocity levels made visible (:mod:`horde.logs.replay`): the edges in the log's
own unit, how many steps fell in each level, and warnings when the levels cannot be what the
user meant (a log in rad/s read as counts/s, a desired mode the log does not have).

Level 0 is standing still (|velocity| ≤ ``stopped_below``); level k = 1..7 is |velocity| at or
above edge k − 1 and below edge k (no edge 0; level 7: at or above the top edge). By default the
edges are the simulated wheel's 1000, ..., 6000 encoder counts per second divided by
``velocity_scale``; level 7, at or above 6000 counts/s, is the wheel at full speed.
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np
from numpy.typing import ArrayLike

from horde.logs.demon import velocity_levels
from horde.logs.format import RobotLog
from horde.robot.wheel import LEVEL_EDGES_COUNTS_PER_S

__all__ = ["check_edges", "level_counts", "level_edges", "level_line", "level_warnings"]

N_LEVELS = len(LEVEL_EDGES_COUNTS_PER_S) + 2


def check_edges(edges: object) -> bool:
    """True for None or 6 finite positive increasing numbers."""
    if edges is None:
        return True
    try:
        e = np.asarray(edges, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    shape_ok = e.shape == LEVEL_EDGES_COUNTS_PER_S.shape
    return bool(shape_ok and np.all(np.isfinite(e)) and e[0] > 0 and np.all(np.diff(e) > 0))


def parse_edges(text: str) -> tuple[float, ...]:
    """``--level-edges`` from the command line: 6 comma-separated increasing speeds."""
    try:
        edges = tuple(float(x) for x in text.split(","))
    except ValueError:
        edges = ()
    if not check_edges(edges):
        raise argparse.ArgumentTypeError(
            f"expected 6 comma-separated positive increasing speeds in the log's unit, e.g. "
            f"1000,2000,3000,4000,5000,6000; got {text!r}"
        )
    return edges


def level_edges(velocity_scale: float, edges: ArrayLike | None = None) -> np.ndarray:
    """The level edges in the log's unit: ``edges`` if given, else the simulated wheel's
    counts/s divided by ``velocity_scale``."""
    if edges is not None:
        return np.asarray(edges, dtype=np.float64)
    return LEVEL_EDGES_COUNTS_PER_S / velocity_scale


def level_counts(log: RobotLog, edges: ArrayLike, stopped_below: float) -> list[int]:
    """The number of steps of ``log`` in each of the 8 levels."""
    levels = velocity_levels(log.velocity, edges, stopped_below)
    return [int(n) for n in np.bincount(levels, minlength=N_LEVELS)]


def level_line(edges: ArrayLike, counts: list[int], stopped_below: float) -> str:
    """One line: each level's range of |velocity| in the log's unit and its number of steps."""
    e = [f"{x:.4g}" for x in np.asarray(edges, dtype=np.float64)]
    ranges = [f"≤ {stopped_below:g}", f"< {e[0]}"]
    ranges += [f"{lo}–{hi}" for lo, hi in itertools.pairwise(e)] + [f"≥ {e[-1]}"]
    parts = [f"{k}: {r} ({n})" for k, (r, n) in enumerate(zip(ranges, counts, strict=True))]
    return "levels of |velocity| in the log's unit (steps): " + ", ".join(parts)


def level_warnings(
    log: RobotLog, edges: ArrayLike, level: int, mode: int, velocity_scale: float
) -> list[str]:
    """Warnings (one line each): the fastest reading below the top level's edge (the likely
    cause: a log in other units than counts/s without ``--velocity-scale``), and ``mode`` 1
    on a log without ``desired_mode``."""
    e = np.asarray(edges, dtype=np.float64)
    out = []
    fastest = float(np.max(np.abs(log.velocity)))
    if fastest < e[-1]:
        out.append(
            f"the fastest reading, |velocity| = {fastest:.4g}, is below the top level's edge "
            f"{e[-1]:.4g} (level 7, full speed{', the state reported' if level == 7 else ''}): "
            f"check --velocity-scale (now {velocity_scale:g}: encoder counts per second per "
            "unit of the log's velocity; a log in rad/s needs the counts per radian) or set "
            "--level-edges"
        )
    if mode == 1 and log.desired_mode is None:
        out.append(
            "--mode 1, but the log has no desired_mode column: every step has mode 0, so the "
            "state reported is never visited"
        )
    return out
