"""The figure from ``questions.csv`` and ``errors.csv``: every question's error over time, a
heatmap by family and γ, log colour scale centred on the 10% tolerance, a white line at the
surface change (``python -m experiments.many_questions.plot [--help]``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

from experiments.plotting import save_figure

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import tyro
from matplotlib.colors import LogNorm

from experiments.paths import DATA_DIR, FIGURES_DIR

#: the colour scale's range of relative errors (beyond it, the end colours)
ERROR_RANGE = (1e-2, 1.0)


def plot(data_dir: Path, stem: Path) -> None:
    """Draw ``<stem>.pdf`` and ``<stem>.png`` from the run's data in ``data_dir``."""
    questions = pd.read_csv(data_dir / "questions.csv")
    errors = pd.read_csv(data_dir / "errors.csv")
    families = list(dict.fromkeys(questions.family))
    order = questions.assign(rank=questions.family.map(families.index)).sort_values(
        ["rank", "level", "gamma"], kind="stable"
    )
    grid = errors.pivot(index="question", columns="window_end", values="relative_error")
    grid = grid.loc[order.question]
    ends = grid.columns.to_numpy()
    width = float(ends[0])
    phase = errors.drop_duplicates("window_end").set_index("window_end").phase.loc[ends]
    values = np.clip(grid.to_numpy(dtype=float), *ERROR_RANGE)

    fig, ax = plt.subplots(figsize=(7.5, 8.0), constrained_layout=True)
    x_edges = np.concatenate([[0.0], ends]) / 10.0 / 60.0  # minutes of robot time at 10 Hz
    y_edges = np.arange(values.shape[0] + 1)
    norm = LogNorm(*ERROR_RANGE)
    mesh = ax.pcolormesh(x_edges, y_edges, values, cmap="RdBu_r", norm=norm, shading="flat")
    change = float(ends[np.flatnonzero(phase.to_numpy() > 0)[0]] - width) / 600.0
    ax.axvline(change, color="white", lw=2.0)
    on_top = ax.get_xaxis_transform()
    for x, name in ((change / 2, "wood"), ((change + x_edges[-1]) / 2, "suspended")):
        ax.text(x, 1.005, name, ha="center", va="bottom", fontsize=9, transform=on_top)
    ranks = order["rank"].to_numpy()
    starts = np.flatnonzero(np.diff(np.concatenate([[-1], ranks])))
    for s in starts[1:]:
        ax.axhline(s, color="black", lw=0.6)
    # families of fewer than 3 questions next to each other share one label
    groups: list[tuple[int, int, str]] = []  # (first row, end row, label)
    for first, end in zip(starts, np.concatenate([starts[1:], [len(ranks)]]), strict=True):
        name = f"{families[ranks[first]]} ({end - first})"
        small = end - first < 3
        if groups and small and groups[-1][1] - groups[-1][0] < 3:
            groups[-1] = (groups[-1][0], int(end), f"{groups[-1][2]}, {name}")
        else:
            groups.append((int(first), int(end), name))
    ax.set_yticks([(first + end) / 2 for first, end, _ in groups])
    ax.set_yticklabels([label for _, _, label in groups], fontsize=7)
    ax.set_ylim(len(ranks), 0)
    ax.set_xlabel("robot time [min] (each cell: one window of the error)")
    ax.set_title(
        f"{len(ranks)} questions learned together: relative error against the truth", pad=16
    )
    bar = fig.colorbar(mesh, ax=ax, extend="both")
    bar.set_label("relative error (RMSE / mean |truth|)")
    bar.ax.axhline(0.1, color="black", lw=1.0)
    stem.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, stem)  # atomic, and the PDF carries no creation date
    plt.close(fig)


@dataclass(frozen=True)
class PlotSettings:
    """Redraw the many-questions figure from its data."""

    data_dir: Path = DATA_DIR / "many_questions"
    """the run's data folder"""
    stem: Path = FIGURES_DIR / "many_questions"
    """the figure, written as <stem>.pdf and <stem>.png"""


if __name__ == "__main__":
    settings = tyro.cli(PlotSettings, prog="python -m experiments.many_questions.plot")
    plot(settings.data_dir, settings.stem)
