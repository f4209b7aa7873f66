"""Fig. 1 from data/fig1 alone (``python -m experiments.fig1.plot [--help]``): the predicted
steps to stop from (level 7, STOP), mean over the robots with a 95% t-band, against each
surface's empirical times at the visits (dashed) and from steady full speed (dotted)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tyro
from matplotlib.axes import Axes

from experiments import plotting
from experiments.paths import DATA_DIR, FIGURES_DIR


@dataclass(frozen=True)
class PlotSettings(plotting.FigureSettings):
    """Draw figures/fig1_stopping_time.{pdf,png} from data/fig1 (predictions.csv, results.json)."""

    data_dir: Path = DATA_DIR / "fig1"
    output: Path = FIGURES_DIR / "fig1_stopping_time.pdf"


def main(settings: PlotSettings) -> None:
    band = plotting.PredictionBand.read(settings.data_dir / "predictions.csv")
    fig1 = plotting.read_results(settings.data_dir, "fig1")

    def references(ax: Axes, surface: str, span: tuple[float, float], first: bool) -> None:
        r = fig1[surface]
        ax.hlines(r["empirical_steps"], *span, colors="k", linestyles="--", lw=1,
                  label="empirical, at the visits" if first else "_")  # fmt: skip
        ax.hlines(r["full_speed_steps"], *span, colors="0.5", linestyles=":", lw=1.2,
                  label="empirical, from steady full speed" if first else "_")  # fmt: skip
        ax.text(sum(span) / 2, r["full_speed_steps"] + 0.6, surface, ha="center", va="bottom")

    fig = plotting.phase_prediction_figure(
        band,
        references,
        band_label="95% t-interval",
        line_label=f"demon's prediction (mean of {band.n_robots} seeds)",
        line_width=1.2,
        xlabel=f"time [s] (control at {fig1['model']['control_rate_hz']:g} Hz)",
        ylabel=f"predicted steps to stop\nfrom level {fig1['model']['plotted_level']}, STOP",
        ymax=1.2 * max(fig1["suspended"]["full_speed_steps"], float(np.max(band.mean))),
    )
    plotting.write_figure(fig, settings.output)


if __name__ == "__main__":
    main(tyro.cli(PlotSettings, prog="python -m experiments.fig1.plot"))
