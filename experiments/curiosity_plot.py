"""Draw figures/curiosity_convergence.{pdf,png} from data/curiosity/ alone.

Top: the demon's relative error against time (median over robots with its 95 % CI), for the
Fig. 1 state and for the worst reachable state, wood then suspended. Bottom: convergence time
per behaviour (mean over the robots that converged, 95 % CI if at least 3 did, with the converged
count; a fully
censored behaviour is marked at the phase's end), and the phase's mean error (never censored).

Run ``python -m experiments.curiosity_plot --help``.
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

from experiments.curiosity import shown_ci
from experiments.plotting import save_figure
from horde.provenance import REPO_ROOT

__all__ = ["PlotSettings", "main"]

_PHASES = ("from_scratch", "after_change")
_MEASURES = {"fig1_state": "Fig. 1 state (level 7, STOP)", "all_states": "worst reachable state"}


@dataclass
class PlotSettings:
    """Draw the curiosity figure from the study's data files."""

    data_dir: Path = REPO_ROOT / "data" / "curiosity"
    """folder with results.json and error_curves.csv"""
    out: Path = REPO_ROOT / "figures" / "curiosity_convergence"
    """output path without suffix; .pdf and .png are written"""


def _style(names: list[str]) -> dict[str, dict[str, Any]]:
    cmap = plt.get_cmap("tab20")
    out = {}
    for i, name in enumerate(names):
        ls = "-" if name.startswith(("curiosity", "blend", "square")) else "--"
        out[name] = {"color": cmap(i % 20), "ls": ls, "lw": 2.0 if ls == "-" else 1.2}
    return out


def draw(results: dict[str, Any], curves: pd.DataFrame) -> plt.Figure:
    clean = [n for n in results["curiosity"] if "@" not in n]
    style = _style(clean)
    fig, axes = plt.subplots(2, 2, figsize=(13, 9), constrained_layout=True)
    for ax, (measure, title) in zip(axes[0], _MEASURES.items(), strict=True):
        offset = 0
        for phase in _PHASES:
            sub = curves[
                (curves.condition == "clean")
                & (curves.measure == measure)
                & (curves.phase == phase)
            ]
            for name in clean:
                c = sub[sub.behaviour == name].sort_values("t")
                if c.empty:
                    continue
                t = c.t.to_numpy() + offset
                med = np.clip(c["median"].to_numpy(dtype=float, na_value=np.inf), 1e-3, 10)
                lo = np.clip(c["lo"].to_numpy(dtype=float, na_value=np.inf), 1e-3, 10)
                hi = np.clip(c["hi"].to_numpy(dtype=float, na_value=np.inf), 1e-3, 10)
                label = name if phase == _PHASES[0] else None
                ax.plot(t, med, label=label, **style[name])
                ax.fill_between(t, lo, hi, color=style[name]["color"], alpha=0.08, lw=0)
            offset += int(sub.t.max()) + int(sub.t.diff().max() or 0) if not sub.empty else 0
            if phase == _PHASES[0]:
                ax.axvline(offset, color="k", lw=0.8)
        ax.axhline(0.05, color="k", ls=":", lw=1)
        ax.set_yscale("log")
        ax.set_ylim(1e-3, 10)
        ax.set_xlabel("control step (wood, then suspended at the vertical line)")
        ax.set_ylabel("relative error of Q(s, STOP) (clipped to [1e-3, 10])")
        ax.set_title(f"{title}: median over robots, 95% CI")
    axes[0][0].legend(fontsize=7, ncol=2, loc="lower left")

    ax = axes[1][0]
    x = np.arange(len(clean))
    width = 0.2
    k = 0
    for measure in _MEASURES:
        for phase in _PHASES:
            means: list[float] = []
            los: list[float] = []
            his: list[float] = []
            notes: list[str] = []
            for name in clean:
                entry = results["curiosity"][name][measure]
                s = entry if phase == "after_change" else entry["from_scratch"]
                m = s["convergence_steps_mean"]
                ci = shown_ci(s)  # the tables' rule: no interval over fewer than 3 robots
                if m is None:
                    means.append(s["horizon_steps"])
                    los.append(0.0)
                    his.append(0.0)
                elif ci is None:
                    means.append(m)
                    los.append(0.0)
                    his.append(0.0)
                else:
                    # a t-interval over 2 or 3 robots can reach below 0 or past the phase's
                    # end; neither is a possible convergence step, so the bar stops there
                    means.append(m)
                    los.append(m - max(ci[0], 0.0))
                    his.append(min(ci[1], s["horizon_steps"]) - m)
                notes.append(f"{s['n_converged']}")
            pos = x + (k - 1.5) * width
            bars = ax.bar(pos, means, width, yerr=[los, his], capsize=2,
                          label=f"{measure}, {phase.replace('_', ' ')}")  # fmt: skip
            for p, b, n in zip(pos, bars, notes, strict=True):
                hatch_censored = n == "0"
                if hatch_censored:
                    b.set_alpha(0.25)
                ax.text(p, b.get_height(), n, ha="center", va="bottom", fontsize=6)
            k += 1
    ax.set_xticks(x, clean, rotation=45, ha="right", fontsize=8)
    ax.set_ylim(0, 1.15 * max(means))
    ax.set_ylabel("convergence step (mean over converged robots, 95% CI)")
    ax.set_title("convergence time; number = robots converged of 30, faded = all censored")
    ax.legend(fontsize=7)

    ax = axes[1][1]
    k = 0
    for measure in _MEASURES:
        for phase in _PHASES:
            errs: list[list[float]] = [[], []]
            means = []
            for name in clean:
                entry = results["curiosity"][name][measure]
                s = entry if phase == "after_change" else entry["from_scratch"]
                means.append(s["mean_error_mean"])
                lo, hi = s["mean_error_ci95"] or (s["mean_error_mean"],) * 2  # None: one robot
                errs[0].append(s["mean_error_mean"] - lo)
                errs[1].append(hi - s["mean_error_mean"])
            ax.bar(x + (k - 1.5) * width, means, width, yerr=errs, capsize=2,
                   label=f"{measure}, {phase.replace('_', ' ')}")  # fmt: skip
            k += 1
    ax.set_xticks(x, clean, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("phase-mean relative error (clipped at 1), 95% CI")
    ax.set_title("error over the whole phase (never censored)")
    ax.legend(fontsize=7)
    return fig


def main(settings: PlotSettings) -> list[Path]:
    results = json.loads((settings.data_dir / "results.json").read_text())
    curves = pd.read_csv(settings.data_dir / "error_curves.csv")
    fig = draw(results, curves)
    paths = save_figure(fig, settings.out, dpi=120)
    plt.close(fig)
    return paths


if __name__ == "__main__":
    for p in main(tyro.cli(PlotSettings)):
        print(p)
