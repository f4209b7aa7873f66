"""``python -m experiments.adaptation.rerun_check``: the issue's robustness bar (issue 11: "a
rerun on any other seed with 10 robots keeps a ratio ≥ 3"). Reruns the whole study, α selection
included, into a scratch folder; exits with status 1 if the best new learner's speed-up after
the change against GQ(λ) is below ``min_speedup``."""

from __future__ import annotations

import json
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import tyro

from experiments.adaptation.run import main as run_study
from experiments.adaptation.settings import AdaptationSettings


@dataclass(frozen=True)
class CheckSettings:
    """Rerun the adaptation study on another seed and check the speed-up."""

    seed: int = 1
    """the rerun's seed (the committed run's is 0)"""
    n_seeds: int = 10
    """robots in the rerun"""
    min_speedup: float = 3.0
    """the least speed-up after the change that passes"""


def main(check: CheckSettings) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        settings = AdaptationSettings(seed=check.seed, n_seeds=check.n_seeds, out_dir=Path(tmp))
        results = json.loads(run_study(settings).read_text())["adaptation"]
    speedup = results["best_speedup_after_change"] or 0.0
    ok = speedup >= check.min_speedup
    print(f"adaptation rerun (seed {check.seed}, {check.n_seeds} robots): best new learner "
          f"{results['best_new_learner']}, speed-up after the change {speedup:.2f} "
          f"({'>=' if ok else '<'} {check.min_speedup:g}): {'pass' if ok else 'FAIL'}")  # fmt: skip
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(tyro.cli(CheckSettings, prog="python -m experiments.adaptation.rerun_check")))
