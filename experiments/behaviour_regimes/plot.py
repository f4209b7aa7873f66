"""The behaviour-regimes figure from its data file alone (``python -m
experiments.behaviour_regimes.plot``): the share of the many questions within 10% at the end of
each phase (wood, then suspended) against the behaviour's ε on a log axis, one line per learner
with its 95% t-interval over the reported seeds, and the features' ceiling (:mod:`.ceiling`), a
dashed line in its grey band."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import tyro

from experiments import plotting
from experiments.paths import FIGURES_DIR, RUNS_DIR

LABELS = {
    "gq": "GQ(λ), η = 0",
    "gq_eta": "GQ(λ), η > 0",
    "true_online": "true online GQ(λ)",
    "tree_backup": "GTB(λ), tree backup",
    "retrace": "gradient Retrace(λ)",
    "autostep_capped": "Autostep GQ(λ), capped",
}
MARKERS = dict(zip(LABELS, "osD^vP", strict=True))


@dataclass(frozen=True)
class PlotSettings(plotting.FigureSettings):
    """Draw figures/behaviour_regimes.{pdf,png} from data/behaviour_regimes/results.json."""

    data_dir: Path = RUNS_DIR / "behaviour_regimes"
    output: Path = FIGURES_DIR / "behaviour_regimes.pdf"


def main(settings: PlotSettings) -> None:
    result = plotting.read_results(settings.data_dir, "behaviour_regimes")
    epsilons = [float(e) for e in result["epsilons"]]
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 5.4), sharey=True)
    for ax, phase in zip(axes, ("wood", "suspended"), strict=True):
        for k, (name, cells) in enumerate(result["learners"].items()):
            rows = [cells[e]["by_phase"][phase] for e in result["epsilons"]]
            mean = np.array([r["mean"] for r in rows], dtype=float)
            ci = np.array([r["ci95"] for r in rows], dtype=float)
            # each learner a little apart on the log axis, so that the intervals do not overlap
            x = np.array(epsilons) * 1.07 ** (k - 2.5)
            ax.errorbar(x, mean, yerr=[mean - ci[:, 0], ci[:, 1] - mean], marker=MARKERS[name],
                        color=f"C{k}", capsize=3, lw=1.6, label=LABELS.get(name, name))  # fmt: skip
        ceiling = [result["feature_ceiling"]["epsilons"][e]["by_phase"][phase]
                   for e in result["epsilons"]]  # fmt: skip
        top = np.array([c["mean"] for c in ceiling], dtype=float)
        band = np.array([c["ci95"] for c in ceiling], dtype=float)
        ax.fill_between(epsilons, band[:, 0], band[:, 1], color="0.6", alpha=0.3, lw=0)
        ax.plot(epsilons, top, color="0.35", ls="--", lw=2,
                label="features' ceiling: least squares fit to the truths")  # fmt: skip
        bars = [(float(e), v["bar"]["fraction"]) for e, v in result["verdicts"].items()
                if v["bar"] is not None]  # fmt: skip
        for j, (e, fraction) in enumerate(bars):
            ax.hlines(fraction, e * 1.3, e / 1.3, colors="k", lw=2.5, zorder=3,
                      label="issue 19's bar for the best learner" if j == 0 else "_")  # fmt: skip
        ax.set_xscale("log")
        ax.set_xticks(epsilons, [f"{e:g}\n(ρ ≤ {2 / e:g})" for e in epsilons])
        ax.minorticks_off()
        ax.invert_xaxis()  # from much exploration to the real robot's little
        ax.set_ylim(0, 1)
        ax.set_title(f"end of {phase} ({result['phases'][phase]} steps)", fontsize=10)
        ax.set_xlabel("behaviour's exploration ε (log axis)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(f"share of the {result['n_questions']} questions within 10%")
    fig.suptitle(
        "The horde's questions answered within 10% as the behaviour explores less "
        f"(mean and 95% interval over {len(result['reported_seeds'])} seeds)",
        fontsize=11,
    )
    fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=4, fontsize=8,
               frameon=False)  # fmt: skip
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    plotting.write_figure(fig, settings.output)


if __name__ == "__main__":
    main(tyro.cli(PlotSettings, prog="python -m experiments.behaviour_regimes.plot"))
