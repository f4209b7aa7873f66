"""The aliasing study's figure from its own data files alone (``python -m
experiments.aliasing.plot``): the bounded-trace demons' learned Q(full speed, STOP) over the
stream (wood, then suspended), the seed's at (level 7, ROTATE mode) and the level demon's at
level 7, each against its exact fixed point on each surface (dashed), with the true steps to
stop (dotted) and twice the stream's largest true answer (grey), the soak's bar."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import tyro

from experiments import plotting
from experiments.paths import FIGURES_DIR, RUNS_DIR

SURFACES = ("wood", "suspended")


@dataclass(frozen=True)
class PlotSettings(plotting.FigureSettings):
    """Draw figures/aliasing.{pdf,png} from data/aliasing (trajectory.csv, results.json)."""

    data_dir: Path = RUNS_DIR / "aliasing"
    output: Path = FIGURES_DIR / "aliasing.pdf"


def main(settings: PlotSettings) -> None:
    result = plotting.read_results(settings.data_dir, "aliasing")
    frame = pd.read_csv(settings.data_dir / "trajectory.csv")
    per_surface = result["settings"]["steps_per_surface"]
    fig, ax = plt.subplots(figsize=(8.0, 5.6))
    million = 1e6
    lines = {
        "seed_states": ("learned_focus", "C3", "seed's 16 states: Q((level 7, ROTATE mode), STOP)"),
        "level_states": ("level_learned_focus", "C0", "velocity level alone: Q(level 7, STOP)"),
    }
    for column, color, label in lines.values():
        ax.plot(frame["step"] / million, frame[column], color=color, lw=1.8,
                label=f"learned, {label}")  # fmt: skip
    for k, surface in enumerate(SURFACES):
        r = result[surface]
        span = (k * per_surface / million, (k + 1) * per_surface / million)
        first = k == 0
        for states, (_, color, label) in lines.items():
            name = label.split(":")[0]
            ax.hlines(r[states]["fixed_point_focus"], *span, colors=color, linestyles="--",
                      lw=1.6, label=f"exact fixed point, {name}" if first else "_")  # fmt: skip
        ax.hlines(r["true_steps_focus_mean"], *span, colors="k", linestyles=":", lw=1.8,
                  label="true steps to stop from full speed" if first else "_")  # fmt: skip
        ax.text(sum(span) / 2, 0.96, surface, transform=ax.get_xaxis_transform(), ha="center",
                va="top", fontsize=10)  # fmt: skip
        if k:
            ax.axvline(span[0], color="0.6", lw=0.8)
    bar = result["twice_largest_true_answer"]
    bar_label = f"twice the largest true answer ({bar:.0f} steps): the soak's bar"
    ax.axhline(bar, color="0.55", lw=1.2, label=bar_label)
    top = max(bar, *(result[s]["seed_states"]["fixed_point_focus"] for s in SURFACES))
    ax.set_ylim(0, 1.3 * top)
    ax.set_xlim(0, 2 * per_surface / million)
    ax.set_xlabel("control steps [millions] (0.1 s each)")
    ax.set_ylabel("steps to stop [steps of 0.1 s]")
    title = ("A STOP the behaviour takes only when it explores: on the seed's states the\n"
             "trace-cutting demon heads for a fixed point far above the truth")  # fmt: skip
    ax.set_title(title, fontsize=10)
    # below the axes, clear of every line
    fig.legend(loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    plotting.write_figure(fig, settings.output)


if __name__ == "__main__":
    main(tyro.cli(PlotSettings, prog="python -m experiments.aliasing.plot"))
