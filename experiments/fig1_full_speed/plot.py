"""The full-speed Fig. 1 from data files alone (``python -m experiments.fig1_full_speed.plot``):
Q((level 7, STOP, after ROTATE), STOP), mean over the robots with a 95% t-band, against the time
from steady full speed (dotted) and, if data/fig1 is there, Fig. 1's converged seed-state
prediction (grey dashes)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import tyro
from matplotlib.axes import Axes

from experiments import plotting
from horde.provenance import REPO_ROOT


@dataclass(frozen=True)
class PlotSettings(plotting.FigureSettings):
    """Draw figures/fig1_full_speed.{pdf,png} from data/fig1_full_speed (predictions.csv,
    results.json)."""

    data_dir: Path = REPO_ROOT / "data" / "fig1_full_speed"
    output: Path = REPO_ROOT / "figures" / "fig1_full_speed.pdf"
    fig1_dir: Path = REPO_ROOT / "data" / "fig1"
    """Fig. 1's data folder, for the seed state's converged predictions (skipped if absent)"""


def main(settings: PlotSettings) -> None:
    band = plotting.PredictionBand.read(settings.data_dir / "predictions.csv")
    result = plotting.read_results(settings.data_dir, "fig1_full_speed")
    has_seed = (settings.fig1_dir / "results.json").exists()
    seed = plotting.read_results(settings.fig1_dir, "fig1") if has_seed else None

    def references(ax: Axes, surface: str, span: tuple[float, float], first: bool) -> None:
        full = result[surface]["empirical_steps"]
        ax.hlines(full, *span, colors="k", linestyles=":", lw=1.4,
                  label="time from steady full speed (simulator)" if first else "_")  # fmt: skip
        ax.text(sum(span) / 2, full + 0.8, f"{surface}: {full:.0f} steps", ha="center",
                va="bottom", fontsize=8)  # fmt: skip
        if seed is not None:
            seed_label = "seed's 16 states, converged (Fig. 1)" if first else "_"
            ax.hlines(seed[surface]["predicted_steps"], *span, colors="0.55", linestyles="--",
                      lw=1.0, label=seed_label)  # fmt: skip

    line_label = f"with the previous action: (level 7, STOP, after ROTATE), mean of {band.n_robots}"
    fig = plotting.phase_prediction_figure(
        band,
        references,
        band_label="95% t-interval (narrower than the line)",
        line_label=line_label,
        line_width=1.4,
        xlabel="time [s] (control at 10 Hz)",
        ylabel="predicted steps to stop\nfrom full speed",
        ymax=1.45 * result["suspended"]["empirical_steps"],
        height=3.8,
    )
    plotting.write_figure(fig, settings.output)


if __name__ == "__main__":
    main(tyro.cli(PlotSettings, prog="python -m experiments.fig1_full_speed.plot"))
