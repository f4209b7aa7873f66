"""``python -m experiments.adaptation.rerun_check``: the issue's robustness bar (issue 11: "a
rerun on any other seed with 10 robots keeps a ratio ≥ 3"). Reruns the whole study, selection
included (on selection seed 1000 + seed), into a scratch folder, writes the outcome to
``data/adaptation_rerun_check/rerun_check.json`` (atomically, with the run's metadata) and
exits with status 1 if the best new learner's speed-up after the change against GQ(λ) is below
``min_speedup``."""

from __future__ import annotations

import json
import sys
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import tyro

from experiments.adaptation.run import main as run_study
from experiments.adaptation.settings import AdaptationSettings
from experiments.paths import RUNS_DIR
from horde.provenance import atomic_write_json, run_metadata


@dataclass(frozen=True)
class CheckSettings:
    """Rerun the adaptation study on another seed and check the speed-up."""

    seed: int = 1
    """the rerun's seed (the committed run's is 0)"""
    n_seeds: int = 10
    """robots in the rerun"""
    min_speedup: float = 3.0
    """the least speed-up after the change that passes"""
    output: Path = RUNS_DIR / "adaptation_rerun_check" / "rerun_check.json"
    """where the outcome is written"""


def outcome(check: CheckSettings, results: dict[str, Any]) -> dict[str, Any]:
    """The check's record: every learner's setting and speed-up (with its paired bootstrap
    interval), the best new learner's, and whether it passes."""
    speedup = results["best_speedup_after_change"] or 0.0
    return {
        "seed": check.seed,
        "n_seeds": check.n_seeds,
        "selection_seeds": results["selection"]["seeds"],
        "min_speedup": check.min_speedup,
        "best_new_learner": results["best_new_learner"],
        "best_speedup_after_change": speedup,
        "best_speedup_after_change_ci95": results["best_speedup_after_change_ci95"],
        "passes": speedup >= check.min_speedup,
        "learners": {
            name: {
                **{
                    k: r[k]
                    for k in (
                        "alpha",
                        "mu",
                        "alpha_max",
                        "n_converged",
                        "n_seeds",
                        "speedup_after_change",
                        "final_relative_error",
                    )
                },
                "speedup_after_change_ci95": r.get("speedup_after_change_ci95"),
                "km_median_steps": r["after_change"]["km_median_steps"],
            }
            for name, r in results["learners"].items()
        },
    }


def main(check: CheckSettings) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        settings = AdaptationSettings(seed=check.seed, n_seeds=check.n_seeds, out_dir=Path(tmp))
        results = json.loads(run_study(settings).read_text())["adaptation"]
    record = outcome(check, results)
    seeds = [check.seed, *settings.selection_seeds]
    # the study ran in a temporary folder, removed: its path would make the record differ
    # from one rerun to the next, so the record names it by what it was
    metadata = run_metadata(replace(settings, out_dir=Path("temporary")), seeds, check=check)
    atomic_write_json(check.output, {"rerun_check": record, "metadata": metadata})
    ok, speedup = record["passes"], record["best_speedup_after_change"]
    print(f"adaptation rerun (seed {check.seed}, {check.n_seeds} robots): best new learner "
          f"{record['best_new_learner']}, speed-up after the change {speedup:.2f} "
          f"({'>=' if ok else '<'} {check.min_speedup:g}): {'pass' if ok else 'FAIL'}; "
          f"wrote {check.output}")  # fmt: skip
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(tyro.cli(CheckSettings, prog="python -m experiments.adaptation.rerun_check")))
