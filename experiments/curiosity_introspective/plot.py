"""The introspective-curiosity figure from data/curiosity_introspective/results.json:
``python -m experiments.curiosity_introspective.plot``.

``curiosity_introspective``: per phase (from scratch, after the change), each reward ×
behaviour's Kaplan–Meier median time for the judged demon's Fig. 1 state to converge, with its
95 % interval, in the single-demon setting (filled circle) and with distractors (open square),
beside the best alternation (its median and interval as a blue line and band) and the square
wave (a dashed line). A median beyond the phase's end is drawn at the end as a triangle; the
count of robots converged is written in a column at the right.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import tyro
from matplotlib.artist import Artist
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from experiments.paths import FIGURES_DIR, RUNS_DIR
from experiments.plotting import read_results, write_figure

__all__ = ["PlotSettings", "draw", "main"]

PHASES = {"from_scratch": "from scratch (wood)", "after_change": "after the change (suspended)"}
REWARD_WORDS = {
    "eq1_fixed": "Eq. 1, fixed α (seed)",
    "eq1_autostep": "Eq. 1, Autostep",
    "error_reduction": "error reduction",
    "unexpected_demon_error": "unexpected demon error",
    "step_size_change": "step-size change",
    "bayesian_surprise": "Bayesian surprise",
}
BEHAVIOUR_WORDS = {
    "curiosity_q": "Q-learner",
    "curiosity_bandit": "bandit",
    "blend_25": "¼ blend",
    "blend_50": "½ blend",
}
#: marker, face colour and offset of the two settings
SETTING_STYLE = {
    "single_demon": ("o", "#d62728", "#d62728", -0.17, "single demon"),
    "distractors": ("s", "white", "#ff7f0e", 0.17, "with distractors"),
}


@dataclass(frozen=True)
class PlotSettings:
    """Draw the introspective-curiosity figure from the study's results.json."""

    data_dir: Path = RUNS_DIR / "curiosity_introspective"
    """the study's data folder"""
    output: Path = FIGURES_DIR / "curiosity_introspective.pdf"
    """the PDF; a PNG is written beside it"""


def _label(key: str) -> str:
    reward, behaviour = key.split(".")
    return f"{REWARD_WORDS.get(reward, reward)} · {BEHAVIOUR_WORDS.get(behaviour, behaviour)}"


def draw(study: dict[str, Any]) -> Figure:
    """The figure of ``study`` (results.json's ``curiosity_introspective``)."""
    keys = list(study["cells"])
    fig, axes = plt.subplots(1, 2, figsize=(12, 0.42 * len(keys) + 2.4), sharey=True)
    for ax, (phase, title) in zip(axes, PHASES.items(), strict=True):
        base = study["baselines"][phase]
        alt = base["best_alternation_km_median_steps"]
        horizon = alt["horizon"]
        lo, hi = (horizon if x is None else x for x in alt["ci95"])
        if alt["median"] is not None:
            ax.axvspan(lo, hi, color="#9ecae1", alpha=0.45, lw=0)
            ax.axvline(alt["median"], color="#08519c", lw=1.6)
            if phase == study["moonshot"]["phase"]:  # the moonshot's bar
                bar = study["moonshot"]["max_ratio"] * alt["median"]
                ax.axvline(bar, color="#08519c", ls=":", lw=1.2)
        square = base["square_wave_km_median_steps"]["median"]
        ax.axvline(horizon if square is None else square, color="k", ls="--", lw=1.2)
        for row, key in enumerate(keys):
            for setting, (marker, face, edge, offset, _) in SETTING_STYLE.items():
                cell = study["cells"][key][setting][phase]
                km = cell["km_median_steps"]
                y = row + offset
                censored = km["median"] is None
                x = horizon if censored else km["median"]
                if not censored:
                    left = km["ci95"][0]
                    right = horizon if km["ci95"][1] is None else km["ci95"][1]
                    ax.plot([left, right], [y, y], color=edge, lw=1.2)
                ax.plot(x, y, marker=">" if censored else marker, ms=7, mfc=face, mec=edge,
                        mew=1.4, ls="none")  # fmt: skip
                ax.text(horizon * 1.05, y, f"{cell['n_converged']}/{cell['n_seeds']}",
                        fontsize=6.5, color=edge, va="center")  # fmt: skip
        ax.set_xlim(0, horizon * 1.16)
        ax.text(horizon * 1.05, -0.75, "converged", fontsize=6.5, color="0.3", va="bottom")
        ax.set_title(title, fontsize=10)
        ax.axvline(horizon, color="0.6", lw=0.8)
        ax.set_xlabel("Kaplan–Meier median control steps to converge (95 % CI)")
        ax.grid(axis="x", color="0.9")
        rewards = [k.split(".")[0] for k in keys]
        for row in range(1, len(keys)):  # a darker line between rewards
            same = rewards[row] == rewards[row - 1]
            ax.axhline(row - 0.5, color="0.92" if same else "0.6", lw=0.6)
    axes[0].set_yticks(range(len(keys)), [_label(k) for k in keys], fontsize=8)
    axes[0].set_ylim(len(keys) - 0.5, -0.5)
    chosen = {study["baselines"][p]["best_alternation"] for p in PHASES}
    handles: list[Artist] = [
        Line2D([], [], marker=m, mfc=f, mec=e, ls="none", ms=7, label=label)
        for m, f, e, _, label in SETTING_STYLE.values()
    ]
    handles += [
        Line2D(
            [], [], color="#08519c", lw=1.6, label="best alternation: " + ", ".join(sorted(chosen))
        ),
        Patch(color="#9ecae1", alpha=0.45, label="its 95 % CI"),
        Line2D([], [], color="#08519c", ls=":", lw=1.2, label="1.1 × it (after the change)"),
        Line2D([], [], color="k", ls="--", lw=1.2, label="square wave (task behaviour)"),
        Line2D([], [], marker=">", color="0.4", ls="none", label="median beyond the phase's end"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False)
    n = study["baselines"]["after_change"]["n_seeds"]
    fig.suptitle(
        "Does curiosity make the time-to-stop demon converge as fast as the best alternation? "
        f"(the fixed-α demon's Fig. 1 state, {n} robots)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.06, 1, 0.97))
    return fig


def main(settings: PlotSettings) -> list[Path]:
    """Draw the figure; returns the files written."""
    study = read_results(settings.data_dir, "curiosity_introspective")
    return write_figure(draw(study), settings.output, dpi=130)


if __name__ == "__main__":
    main(tyro.cli(PlotSettings, prog="python -m experiments.curiosity_introspective.plot"))
