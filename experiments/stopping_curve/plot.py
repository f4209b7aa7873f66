"""T(v) from data/stopping_curve alone (``python -m experiments.stopping_curve.plot``): the
demon's prediction (line, 95% t-band over the robots) and the simulator's truth (dots) per
surface; points with fewer than ``min_visits`` visits are hollow dots and crosses."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import tyro

from experiments import plotting
from horde.provenance import REPO_ROOT
from horde.robot.wheel import SURFACES


@dataclass(frozen=True)
class PlotSettings(plotting.FigureSettings):
    """Draw figures/stopping_curve.{pdf,png} from data/stopping_curve (curve.csv, results.json)."""

    data_dir: Path = REPO_ROOT / "data" / "stopping_curve"
    output: Path = REPO_ROOT / "figures" / "stopping_curve.pdf"


def main(settings: PlotSettings) -> None:
    curve = pd.read_csv(settings.data_dir / "curve.csv")
    result = plotting.read_results(settings.data_dir, "stopping_curve")
    period = float(result["control_period_s"])
    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    for i, surface in enumerate(s for s in SURFACES if s in set(curve["surface"])):
        c = curve[curve["surface"] == surface].sort_values("speed_rad_s")
        color = f"C{i}"
        judged = c[c["visits"] >= result["min_visits"]]
        sparse = c[c["visits"] < result["min_visits"]]
        v = judged["speed_rad_s"].to_numpy()
        p = judged["predicted_steps"].to_numpy()
        h = judged["predicted_ci95"].fillna(0.0).to_numpy()
        ax.fill_between(v, p - h, p + h, color=color, alpha=0.25, lw=0)
        ax.plot(v, p, color=color, lw=1.3, label=surface)
        ax.plot(v, judged["empirical_steps"], "o", color=color, ms=4)
        ax.plot(sparse["speed_rad_s"], sparse["empirical_steps"], "o", mfc="none", color=color,
                ms=4)  # fmt: skip
        ax.plot(sparse["speed_rad_s"], sparse["predicted_steps"], "x", color=color, ms=4)
    ax.plot([], [], "-", color="k", lw=1.3, label="demon (band: 95% over robots)")
    ax.plot([], [], "o", color="k", ms=4, label="simulator, restored visits")
    ax.plot([], [], "o", mfc="none", color="k", ms=4,
            label=f"fewer than {result['min_visits']} visits: simulator")  # fmt: skip
    ax.plot([], [], "x", color="k", ms=4, label="… and demon")
    ax.set_xlabel("wheel speed when STOP is taken [rad/s]")
    ax.set_ylabel("steps under STOP to a zero reading")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)

    def to_seconds(steps: Any) -> Any:
        return np.asarray(steps) * period

    def to_steps(seconds: Any) -> Any:
        return np.asarray(seconds) / period

    right = ax.secondary_yaxis("right", functions=(to_seconds, to_steps))
    right.set_ylabel("time to a zero reading [s]")
    ax.legend(loc="upper left", fontsize=7, frameon=False, ncol=2)
    plotting.write_figure(fig, settings.output)


if __name__ == "__main__":
    main(tyro.cli(PlotSettings, prog="python -m experiments.stopping_curve.plot"))
