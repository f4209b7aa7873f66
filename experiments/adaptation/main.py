"""The study's two runs (α selection, then the report) and the files they write."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from experiments.adaptation.analysis import learner_results, select_alphas
from experiments.adaptation.run import members_for, run_panel
from experiments.adaptation.settings import AdaptationSettings
from experiments.common.files import write_run_outputs
from experiments.common.settings import settings_record

__all__ = ["main", "study"]


def study(settings: AdaptationSettings) -> tuple[dict[str, Any], dict[str, Any]]:
    """Select each learner's α on the selection seed, run the report seed; returns the
    ``"adaptation"`` results and the tables to write, by file name."""
    selection_rows, _ = run_panel(
        settings,
        members_for(settings.learners, settings.alphas),
        settings.selection_seed,
        settings.selection_robots,
    )
    selection = select_alphas(selection_rows, settings)
    chosen = [(name, selection["chosen"][name]) for name in settings.learners]
    report_rows, curves = run_panel(settings, chosen, settings.seed, settings.n_seeds)
    results = learner_results(report_rows, settings)
    results["selection"] = {
        "seed": settings.selection_seed,
        "n_robots": settings.selection_robots,
        "alphas": list(settings.alphas),
        "chosen": selection["chosen"],
        "table": selection["table"],
    }
    results["seed"] = settings.seed
    results["band"] = settings.band
    results["horizon_after_change_steps"] = settings.suspended_steps
    results["horizon_from_scratch_steps"] = settings.wood_steps
    results["control_period_s"] = settings.wheel().control_period_s
    results["settings"] = settings_record(settings)
    tables = {"per_seed.csv": report_rows, "selection.csv.gz": selection_rows,
              "error_curves.csv": curves}  # fmt: skip
    return results, tables


def main(settings: AdaptationSettings) -> Path:
    started = time.perf_counter()
    results, tables = study(settings)
    written = write_run_outputs(
        settings,
        "adaptation",
        results,
        tables,
        seed=[settings.seed, settings.selection_seed],
        float_formats={"error_curves.csv": "%.4g"},
        list_files=False,
    )
    print_summary(results)
    print(
        f"adaptation: {time.perf_counter() - started:.0f} s; wrote " + ", ".join(map(str, written))
    )
    return written[-1]


def _fmt(x: float | None, spec: str) -> str:
    return "—" if x is None else format(x, spec)


def print_summary(results: dict[str, Any]) -> None:
    """One line per learner: α, converged/n and mean steps after the change, the restricted
    mean, from scratch, final error, speed-up against GQ(λ)."""
    for name, r in results["learners"].items():
        a, s = r["after_change"], r["from_scratch"]
        print(
            f"{name:<12} α={r['alpha']:<7g} after: {a['n_converged']}/{a['n_seeds']} "
            f"mean {_fmt(a['convergence_steps_mean'], '.0f')} "
            f"restricted {_fmt(a['restricted_mean_steps'], '.0f')}  "
            f"scratch: {s['n_converged']}/{s['n_seeds']} "
            f"mean {_fmt(s['convergence_steps_mean'], '.0f')}  "
            f"final error {_fmt(r['final_relative_error'], '.2%')}  "
            f"speed-up {_fmt(r['speedup_after_change'], '.2f')}"
        )
