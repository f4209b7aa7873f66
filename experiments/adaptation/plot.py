"""figures/adaptation.{pdf,png} from data/adaptation alone (``python -m
experiments.adaptation.plot``): each learner's median relative error (95% band of the median)
from scratch and after the change, and below, the share of robots outside the band."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import tyro

from experiments import plotting
from experiments.paths import DATA_DIR, FIGURES_DIR

LABELS = {
    "gq": "GQ(λ)",
    "true_online": "true online GQ(λ)",
    "autostep": "Autostep true online GQ(λ)",
    "autostep_capped": "Autostep, μ = 0.1, every αᵢ ≤ 0.05",
}
_STYLE = {
    "gq": ("C0", "-"),
    "true_online": ("C1", "--"),
    "autostep": ("C2", "-."),
    "autostep_capped": ("C3", ":"),
}
_PANELS = (
    ("from_scratch", "from scratch, on wood"),
    ("after_change", "after the change, suspended"),
)


@dataclass(frozen=True)
class PlotSettings(plotting.FigureSettings):
    """Draw figures/adaptation.{pdf,png} from data/adaptation (error_curves.csv, results.json)."""

    data_dir: Path = DATA_DIR / "adaptation"
    output: Path = FIGURES_DIR / "adaptation.pdf"


def main(settings: PlotSettings) -> None:
    curves = pd.read_csv(settings.data_dir / "error_curves.csv")
    results = plotting.read_results(settings.data_dir, "adaptation")
    minutes = results["control_period_s"] / 60.0
    band = 100 * results["band"]
    fig, axes = plt.subplots(
        2, 2, figsize=(8.0, 5.2), sharex="col", sharey="row", constrained_layout=True,
        gridspec_kw={"height_ratios": (2, 1)},
    )  # fmt: skip
    for col, (phase, title) in enumerate(_PANELS):
        top, bottom = axes[0, col], axes[1, col]
        for name, r in results["learners"].items():
            c = curves[(curves["learner"] == name) & (curves["phase"] == phase)]
            t = c["t"].to_numpy() * minutes
            color, ls = _STYLE.get(name, ("k", ":"))
            symbol = "α₀" if name.startswith("autostep") else "α"  # Autostep's initial α
            label = f"{LABELS.get(name, name)}, {symbol} = {r['alpha']:g}"
            top.fill_between(t, 100 * c["lo"], 100 * c["hi"], color=color, alpha=0.2, lw=0)
            top.plot(t, 100 * c["median"], color=color, ls=ls, lw=1.2, label=label)
            bottom.plot(t, 100 * c["outside_share"], color=color, ls=ls, lw=1.0)
        top.axhline(band, color="0.4", lw=0.8, ls=(0, (1, 3)), label=f"{band:g}% band")
        top.set_yscale("log")
        top.set_ylim(0.1, 150)
        top.set_title(title, fontsize=10)
        bottom.set_ylim(-3, 103)
        bottom.set_xlabel("time in the phase [min]")
        bottom.set_xlim(0, float(curves["t"].max()) * minutes)
    n = results["learners"]["gq"]["n_seeds"]
    axes[0, 0].set_ylabel(f"relative error [%]\n(median of {n} robots, 95% band)")
    axes[1, 0].set_ylabel("robots outside\nthe band [%]")
    axes[0, 1].legend(loc="upper right", fontsize=7, frameon=False)
    plotting.write_figure(fig, settings.output)


if __name__ == "__main__":
    main(tyro.cli(PlotSettings, prog="python -m experiments.adaptation.plot"))
