"""What every figure script shares: writing a figure as PDF and PNG, atomically and reproducibly,
its settings' base class, and the Fig. 1-style figure of ``experiments.fig1.plot`` and
``experiments.fig1_full_speed.plot``.
"""

import functools
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from scipy import stats

from horde.provenance import atomic_write


def save_figure(fig: Figure, stem: Path, dpi: int = 150) -> list[Path]:
    """Write ``stem.pdf`` and ``stem.png``, each atomically; the PDF carries no creation date,
    so the same data gives the same bytes."""
    paths = []
    for fmt in ("pdf", "png"):
        metadata = {"CreationDate": None} if fmt == "pdf" else None
        save = functools.partial(fig.savefig, format=fmt, dpi=dpi, metadata=metadata)
        paths.append(atomic_write(stem.with_suffix("." + fmt), save))
    return paths


def write_figure(fig: Figure, output: Path, dpi: int = 150) -> list[Path]:
    """Save ``fig`` as ``output`` (a PDF) and a PNG beside it, say so, and close it."""
    paths = save_figure(fig, output.with_suffix(""), dpi=dpi)
    for path in paths:
        print(f"wrote {path}")
    plt.close(fig)
    return paths


@dataclass(frozen=True)
class FigureSettings:
    """Draw one figure from an experiment's data folder (a subclass sets both defaults)."""

    data_dir: Path
    """the experiment's data folder, with its results.json"""
    output: Path
    """the PDF; a PNG is written beside it"""


def read_results(data_dir: Path, key: str) -> Any:
    """The experiment's own results: ``data_dir/results.json``'s ``key``."""
    return json.loads((data_dir / "results.json").read_text())[key]


@dataclass(frozen=True)
class PredictionBand:
    """The seed-mean prediction of predictions.csv (step, time_s, surface, robot,
    predicted_steps) at each recorded step, with the half-width of its 95% Student-t interval,
    mean ± t_{0.975, n−1} s/√n over the robots."""

    time_s: np.ndarray
    mean: np.ndarray
    half: np.ndarray
    n_robots: int
    change_s: float
    """the time of the first row on another surface than the first: the surface change"""

    @classmethod
    def read(cls, path: Path) -> "PredictionBand":
        frame = pd.read_csv(path)
        grouped = frame.groupby("step")
        count = grouped["predicted_steps"].count().to_numpy()
        sem = grouped["predicted_steps"].std(ddof=1).to_numpy() / np.sqrt(count)
        change_s = float(frame.loc[frame["surface"] != frame["surface"].iloc[0], "time_s"].min())
        return cls(
            time_s=grouped["time_s"].first().to_numpy(),
            mean=grouped["predicted_steps"].mean().to_numpy(),
            half=stats.t.ppf(0.975, count - 1) * sem,
            n_robots=int(frame["robot"].nunique()),
            change_s=change_s,
        )

    def spans(self) -> dict[str, tuple[float, float]]:
        """Each phase's time span: wood until the change, suspended after it."""
        return {"wood": (0.0, self.change_s), "suspended": (self.change_s, float(self.time_s[-1]))}


def phase_prediction_figure(
    band: PredictionBand,
    references: Callable[[Axes, str, tuple[float, float], bool], None],
    *,
    band_label: str,
    line_label: str,
    line_width: float,
    xlabel: str,
    ylabel: str,
    ymax: float,
    height: float = 3.6,
) -> Figure:
    """The prediction's mean and band against time, the surface change marked, and each
    phase's ``references(axes, surface, its time span, whether it is the first surface, which
    labels the lines in the legend)``; the y axis from 0 to ``ymax``."""
    fig, ax = plt.subplots(figsize=(6.4, height), constrained_layout=True)
    t = band.time_s
    ax.fill_between(t, band.mean - band.half, band.mean + band.half, color="C0", alpha=0.3, lw=0,
                    label=band_label)  # fmt: skip
    ax.plot(t, band.mean, color="C0", lw=line_width, label=line_label)
    for i, (surface, span) in enumerate(band.spans().items()):
        references(ax, surface, span, i == 0)
    ax.axvline(band.change_s, color="C3", lw=1, label="robot suspended")
    ax.set(xlabel=xlabel, ylabel=ylabel, xlim=(0, float(t[-1])), ylim=(0, ymax))
    ax.legend(loc="upper left", fontsize=7, frameon=False)
    return fig
