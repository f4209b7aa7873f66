"""``python -m experiments.nexting.plot``: ``figures/nexting_critterbot.{pdf,png}`` from
``data/nexting/``: every demon's error per window against persistence, per timescale (left),
and one sensor's demon against its ideal answer (right)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd
import tyro

from experiments.paths import DATA_DIR, FIGURES_DIR
from experiments.plotting import save_figure


@dataclass
class NextingPlotSettings:
    """Plot the nexting horde's error over time and one sensor's predictions."""

    data_dir: Path = DATA_DIR / "nexting"
    """folder with errors.csv and trace.csv"""
    out: Path = FIGURES_DIR / "nexting_critterbot"
    """figure path without suffix; .pdf and .png are written"""


def plot(settings: NextingPlotSettings) -> None:
    errors = pd.read_csv(settings.data_dir / "errors.csv")
    trace = pd.read_csv(settings.data_dir / "trace.csv")
    fig, (ax_err, ax_trace) = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    for gamma, group in errors.groupby("gamma"):
        by_window = group.groupby("window_start")
        mid = by_window.nrmse.median()
        (line,) = ax_err.plot(mid.index / 100.0, mid.values, label=f"γ = {gamma:g}, horde")
        ax_err.fill_between(
            mid.index / 100.0,
            by_window.nrmse.quantile(0.25).values,
            by_window.nrmse.quantile(0.75).values,
            color=line.get_color(),
            alpha=0.2,
        )
        ax_err.plot(
            mid.index / 100.0,
            by_window.nrmse_persistence.median().values,
            ls=":",
            color=line.get_color(),
            label=f"γ = {gamma:g}, persistence",
        )
    ax_err.set_xlabel("time in the log (s, at 100 Hz)")
    ax_err.set_ylabel("NRMSE over sensors (median, IQR)")
    ax_err.set_title(f"{errors.sensor.nunique()} sensors × {errors.gamma.nunique()} timescales")
    ax_err.legend(fontsize=7, ncols=2)
    gamma_cols = [c for c in trace.columns if c.startswith("prediction_gamma_")]
    gamma = gamma_cols[len(gamma_cols) // 2].removeprefix("prediction_gamma_")
    t = trace.step / 100.0
    ax_trace.plot(t, trace[f"prediction_gamma_{gamma}"], color="C1", lw=2.2, alpha=0.8,
                  label="demon's prediction")  # fmt: skip
    ax_trace.plot(t, trace[f"ideal_gamma_{gamma}"], color="k", lw=0.9, ls="--", zorder=3,
                  label="ideal answer (from the log)")  # fmt: skip
    ax_trace.set_xlabel("time in the log (s)")
    bound = 1.0 / (1.0 - float(gamma))
    ax_trace.set_ylabel(f"Σ_k γ^k x(t+k+1), γ = {gamma} (at most {bound:g})")
    ax_trace.set_title(f"{trace.sensor.iloc[0]}: x = reading scaled to [0, 1]")
    ax_trace.legend(fontsize=7, loc="upper left")
    for path in save_figure(fig, settings.out, dpi=150):
        print(f"wrote {path}")
    plt.close(fig)


if __name__ == "__main__":
    plot(tyro.cli(NextingPlotSettings, prog="python -m experiments.nexting.plot"))
