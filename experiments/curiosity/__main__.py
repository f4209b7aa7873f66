"""``python -m experiments.curiosity``: run (or resume) the study, write data/curiosity/."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from experiments.common.cli import cli
from experiments.common.files import write_csv
from experiments.curiosity.analysis import summarise
from experiments.curiosity.run import run
from experiments.curiosity.settings import StudySettings
from experiments.curiosity.study import study
from horde.provenance import atomic_write_json, run_metadata, to_jsonable
from horde.robot.wheel import LEVEL_EDGES_COUNTS_PER_S
from horde.sweep import load_results, run_sweep

__all__ = ["main"]


def main(settings: StudySettings) -> Path:
    """Run (or resume) every run, then write the tidy tables and results.json."""
    specs = settings.specs()
    paths = run_sweep(
        run,
        specs,
        settings.out_dir / "runs",
        executor=settings.executor,
        max_workers=settings.max_workers,
        slurm_parameters=settings.slurm_parameters,
        description="curiosity",
    )
    results = load_results(paths)
    summary, per_seed, curves = summarise(results)
    content: dict[str, Any] = {"curiosity": summary, "curiosity_study": study(results, summary)}
    out = settings.out_dir
    written = [
        write_csv(out / "per_seed.csv", per_seed, None),
        write_csv(out / "error_curves.csv", curves, None),
    ]
    # The results hold only what the runs determine; where and when they ran is metadata.
    content["curiosity_study"]["settings"] = to_jsonable(settings.run)
    # the width of velocity levels 1..6 in encoder ticks per control step (the report's noise
    # argument compares the encoder noise with it)
    widths = np.diff(LEVEL_EDGES_COUNTS_PER_S) * settings.run.wheel.control_period_s
    content["curiosity_study"]["level_width_ticks_per_step"] = float(widths.min())
    metadata = run_metadata(settings, settings.seed, runs=[s.name for s in specs])
    written.append(atomic_write_json(out / "metadata.json", metadata))
    written.append(atomic_write_json(out / "results.json", content))
    print_summary(content)
    print(f"wrote {len(paths)} run files in {out / 'runs'} and " + ", ".join(map(str, written)))
    return written[-1]


def print_summary(content: dict[str, Any]) -> None:
    """A short table: per clean behaviour, Fig. 1 state convergence in both phases."""
    print(
        f"{'behaviour':<32} {'from scratch: converged, mean [steps]':>38} "
        f"{'after the change':>24} {'task reward':>12}"
    )
    for name, entry in content["curiosity"].items():
        after = entry["fig1_state"]
        scratch = after["from_scratch"]

        def cell(s: dict[str, Any]) -> str:
            mean = s["convergence_steps_mean"]
            return f"{s['n_converged']}/{s['n_seeds']}" + ("" if mean is None else f", {mean:.0f}")

        print(
            f"{name:<32} {cell(scratch):>38} {cell(after):>24} {after['task_reward_mean']:>12.3f}"
        )
    overall = content["curiosity_study"]["overall"]
    answer = next(k for k in ("yes", "no", "undecided", "mixed") if overall[k])
    print(f"curiosity at least as efficient as the best alternation (Holm): {answer}")


if __name__ == "__main__":
    main(cli(StudySettings, "experiments.curiosity"))
