"""The curiosity study's figures from data/curiosity/: ``python -m experiments.curiosity.plot``.

* ``curiosity_headline``: for the Fig. 1 state, the share of robots whose demon has converged
  by each step, per phase, under the square wave, the best alternation and the best curiosity
  behaviour of that phase (a curve ending below 1: the censored robots).
* ``curiosity_convergence``: every clean behaviour's restricted mean convergence time and
  phase-mean error, with 95 % t-intervals, for the Fig. 1 state and the worst reachable state.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import tyro

from experiments.paths import DATA_DIR, FIGURES_DIR
from experiments.plotting import save_figure
from horde.robot.encoding import FIG1_LEVEL

__all__ = ["PlotSettings", "main"]

PHASES = {"from_scratch": "from scratch (wood)", "after_change": "after the change (suspended)"}
MEASURES = {
    "fig1_state": f"Fig. 1 state (level {FIG1_LEVEL}, STOP)",
    "all_states": "worst reachable state",
}
ROLES = {
    "square wave": ("0.2", "-"),
    "best alternation": ("C0", "--"),
    "best curiosity": ("C3", "-"),
}


@dataclass(frozen=True)
class PlotSettings:
    """Draw the curiosity figures from the study's data files."""

    data_dir: Path = DATA_DIR / "curiosity"
    """folder with results.json and per_seed.csv (written by experiments.curiosity)"""
    figures_dir: Path = FIGURES_DIR
    """where curiosity_headline.* and curiosity_convergence.* are written"""


def draw_headline(results: dict[str, Any], per_seed: pd.DataFrame) -> plt.Figure:
    """Share of robots converged against steps, per phase, for the three contenders."""
    rows = per_seed[(per_seed.condition == "clean") & (per_seed.measure == "fig1_state")]
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.0), sharey=True, constrained_layout=True)
    horizon = int(results["curiosity"]["square_wave_task"]["fig1_state"]["horizon_steps"])
    for ax, (phase, title) in zip(axes, PHASES.items(), strict=True):
        t = results["curiosity_study"]["tests"]["fig1_state"][phase]
        contenders = ("square_wave_task", t["best_alternation"], t["best_curiosity"])
        for role, name in zip(ROLES, contenders, strict=True):
            if name is None:
                continue
            of_name = rows[(rows.behaviour == name) & (rows.phase == phase)]
            steps = of_name["convergence_step"].to_numpy(dtype=float)
            # the share converged by each step: a step function from 0 to the horizon
            done = np.sort(steps[~np.isnan(steps)])
            x = np.concatenate([[0.0], done, [float(horizon)]])
            share = np.concatenate([[0.0], np.arange(1, done.size + 1), [done.size]]) / steps.size
            colour, ls = ROLES[role]
            label = f"{role}: {name} ({steps.size - done.size}/{steps.size} never converged)"
            ax.step(x, share, where="post", color=colour, ls=ls, lw=2, label=label)
            ax.plot([horizon], [share[-1]], marker="o", color=colour, ms=5, clip_on=False)
        p_holm = t["curiosity_vs_alternation"]["p_holm"]
        if p_holm is not None:
            note = f"log-rank, curiosity vs alternation:\nHolm-adjusted p = {p_holm:.2g}"
            ax.text(0.02, 0.97, note, transform=ax.transAxes, va="top", fontsize=8)
        ax.axvline(horizon, color="0.6", lw=0.8)
        ax.set_xlim(0, horizon * 1.02)
        ax.set_ylim(0, 1.05)
        ax.set_title(title)
        ax.set_xlabel("control steps into the phase (10 Hz)")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, frameon=False)
    axes[0].set_ylabel("share of robots whose demon has converged\n(Fig. 1 state, within 5 %)")
    fig.suptitle(
        "Does curiosity find behaviour at least as efficient as the best alternation? "
        "(a dot at the phase's end: the share that ever converged)",
        fontsize=10,
    )
    return fig


def _interval(s: dict[str, Any], mean_key: str, ci_key: str) -> tuple[float, float, float]:
    mean = float(s[mean_key])
    lo, hi = s[ci_key] or (mean, mean)  # None: fewer than two values
    return mean, mean - lo, hi - mean


def _dots(ax: plt.Axes, results: dict[str, Any], names: list[str], measure: str,
          mean_key: str, ci_key: str) -> None:  # fmt: skip
    """One row per behaviour: a dot with its 95 % interval for each phase."""
    y = np.arange(len(names))
    for k, (phase, label) in enumerate(PHASES.items()):
        cells = [results["curiosity"][n][measure] for n in names]
        cells = [c if phase == "after_change" else c["from_scratch"] for c in cells]
        values = np.array([_interval(c, mean_key, ci_key) for c in cells])
        ax.errorbar(values[:, 0], y + (0.18 if k else -0.18), xerr=values[:, 1:].T, fmt="o",
                    ms=4, capsize=2, color=f"C{k}", label=label)  # fmt: skip
    ax.set_yticks(y, names, fontsize=8)
    ax.invert_yaxis()
    ax.grid(axis="x", color="0.9")


def draw_detail(results: dict[str, Any]) -> plt.Figure:
    """Every clean behaviour: restricted mean convergence time and phase-mean error."""
    names = [n for n in results["curiosity"] if "@" not in n]
    horizon = results["curiosity"][names[0]]["fig1_state"]["horizon_steps"]
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5), sharey=True, constrained_layout=True)
    for col, (measure, title) in enumerate(MEASURES.items()):
        ax = axes[0][col]
        _dots(ax, results, names, measure, "restricted_mean_steps", "restricted_mean_ci95")
        ax.axvline(horizon, color="0.6", lw=0.8)
        ax.set_xlim(0, horizon * 1.05)
        ax.set_xlabel(f"restricted mean convergence step (censored = {horizon})")
        ax.set_title(
            f"{title}:\nconvergence time (a dot at {horizon}: never converged)", fontsize=10
        )
        ax = axes[1][col]
        _dots(ax, results, names, measure, "mean_error_mean", "mean_error_ci95")
        ax.set_xlim(0, 1.05)
        ax.set_xlabel("phase-mean relative error (each step clipped at 1)")
        ax.set_title(f"{title}:\nphase-mean error (no censoring)", fontsize=10)
    axes[0][0].legend(loc="lower left", fontsize=8)
    fig.suptitle("Every behaviour, 95 % t-intervals over the robots (alternate_50 is the square "
                 "wave's own period, so it matches square_wave_task)", fontsize=10)  # fmt: skip
    return fig


def main(settings: PlotSettings) -> list[Path]:
    """Draw both figures; returns the files written."""
    results = json.loads((settings.data_dir / "results.json").read_text())
    per_seed = pd.read_csv(settings.data_dir / "per_seed.csv")
    paths = []
    for stem, fig in (
        ("curiosity_headline", draw_headline(results, per_seed)),
        ("curiosity_convergence", draw_detail(results)),
    ):
        paths += save_figure(fig, settings.figures_dir / stem, dpi=130)
        plt.close(fig)
    return paths


if __name__ == "__main__":
    for path in main(tyro.cli(PlotSettings, prog="python -m experiments.curiosity.plot")):
        print(f"wrote {path}")
