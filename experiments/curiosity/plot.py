"""The curiosity study's figures, drawn from data/curiosity/ alone.

    python -m experiments.curiosity.plot [--help]

* ``figures/curiosity_headline.{pdf,png}``, the seed's question at a glance: for the Fig. 1
  state, the share of robots whose demon has converged by each step, from scratch (wood) and
  after the change (suspended), under the square wave, the best alternation and the best
  curiosity behaviour of that phase. A curve that ends below 1 at the phase's end is the
  censored share: those robots never converged.
* ``figures/curiosity_convergence.{pdf,png}``, the supplementary detail: every clean behaviour's
  restricted mean convergence time (censored robots count as the phase length) and its
  phase-mean error, each with a 95 % t-interval, for the Fig. 1 state and the worst reachable
  state.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

from experiments.common.cli import cli

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from experiments.paths import DATA_DIR, FIGURES_DIR
from experiments.plotting import save_figure
from horde.robot.encoding import FIG1_LEVEL

__all__ = ["PlotSettings", "draw_detail", "draw_headline", "main"]

PHASES = {"from_scratch": "from scratch (wood)", "after_change": "after the change (suspended)"}
MEASURES = {
    "fig1_state": f"Fig. 1 state (level {FIG1_LEVEL}, STOP)",
    "all_states": "worst reachable state",
}
ROLES = {  # role → (colour, line style)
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


def _converged_share(steps: np.ndarray, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """The share of robots converged by each step: a step function from 0 to the horizon."""
    done = np.sort(steps[~np.isnan(steps)])
    t = np.concatenate([[0.0], done, [float(horizon)]])
    share = np.concatenate([[0.0], np.arange(1, done.size + 1), [done.size]]) / steps.size
    return t, share


def _contenders(study: dict[str, Any], phase: str) -> dict[str, str]:
    t = study["tests"]["fig1_state"][phase]
    out = {"square wave": "square_wave_task"}
    for role, key in (
        ("best alternation", "best_alternation"),
        ("best curiosity", "best_curiosity"),
    ):
        if t[key] is not None:
            out[role] = t[key]
    return out


def draw_headline(results: dict[str, Any], per_seed: pd.DataFrame) -> plt.Figure:
    """Share of robots converged against steps, per phase, for the three contenders."""
    study = results["curiosity_study"]
    rows = per_seed[(per_seed.condition == "clean") & (per_seed.measure == "fig1_state")]
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.0), sharey=True, constrained_layout=True)
    for ax, (phase, title) in zip(axes, PHASES.items(), strict=True):
        horizon = int(results["curiosity"]["square_wave_task"]["fig1_state"]["horizon_steps"])
        for role, name in _contenders(study, phase).items():
            steps = rows[(rows.behaviour == name) & (rows.phase == phase)]["convergence_step"]
            t, share = _converged_share(steps.to_numpy(dtype=float), horizon)
            colour, ls = ROLES[role]
            censored = int(np.isnan(steps.to_numpy(dtype=float)).sum())
            ax.step(
                t,
                share,
                where="post",
                color=colour,
                ls=ls,
                lw=2,
                label=f"{role}: {name} ({censored}/{len(steps)} never converged)",
            )
            ax.plot([horizon], [share[-1]], marker="o", color=colour, ms=5, clip_on=False)
        test = study["tests"]["fig1_state"][phase]["curiosity_vs_alternation"]
        if test["p_holm"] is not None:
            note = f"log-rank, curiosity vs alternation:\nHolm-adjusted p = {test['p_holm']:.2g}"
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
          keys: tuple[str, str]) -> None:  # fmt: skip
    """One row per behaviour: a dot with its 95 % interval for each phase."""
    y = np.arange(len(names))
    for k, (phase, label) in enumerate(PHASES.items()):
        cells = [results["curiosity"][n][measure] for n in names]
        cells = [c if phase == "after_change" else c["from_scratch"] for c in cells]
        values = np.array([_interval(c, *keys) for c in cells])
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
        _dots(ax, results, names, measure, ("restricted_mean_steps", "restricted_mean_ci95"))
        ax.axvline(horizon, color="0.6", lw=0.8)
        ax.set_xlim(0, horizon * 1.05)
        ax.set_xlabel(f"restricted mean convergence step (censored = {horizon})")
        ax.set_title(
            f"{title}:\nconvergence time (a dot at {horizon}: never converged)", fontsize=10
        )
        ax = axes[1][col]
        _dots(ax, results, names, measure, ("mean_error_mean", "mean_error_ci95"))
        ax.set_xlim(0, 1.05)
        ax.set_xlabel("phase-mean relative error (each step clipped at 1)")
        ax.set_title(f"{title}:\nphase-mean error (no censoring)", fontsize=10)
    axes[0][0].legend(loc="lower left", fontsize=8)
    fig.suptitle("Every behaviour, 95 % t-intervals over the robots (alternate_50 is the square "
                 "wave's own period, so it matches square_wave_task)", fontsize=10)  # fmt: skip
    return fig


def main(settings: PlotSettings) -> list[Path]:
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
    for p in main(cli(PlotSettings, "experiments.curiosity.plot")):
        print(f"wrote {p}")
