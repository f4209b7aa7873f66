"""``python -m experiments.adaptation.hunt``: the hunt for ``autostep_tuned``'s blow-ups (issue
19: "ends within 5 % after the change on every one of at least 100 robots over seeds the study
never reports").

Runs the adaptation study's setup (wood, then suspended) with ``autostep_tuned`` at the
settings the committed study chose (its ``results.json``: α₀, μ, α_max, ρ_max) and, on the very
same robots, the same learner without the truncation of ρ in its traces (ρ_max = ∞, the learner
before issue 19), over hunt seeds ≥ 2000, which are neither reported seeds (< 1000) nor the
study's selection seeds (1000 + reported seed). Writes every robot's final relative error after
the change and the count within the band to ``data/adaptation_hunt/autostep_hunt.json``
(atomically, with the run's metadata) and exits with status 1 if a robot of the truncated
learner ends outside the band. Seed 2001's robot 77 (of 100) is the one that showed the
blow-up (tests/test_autostep_blowup.py).
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tyro

from experiments.adaptation.panel import Member
from experiments.adaptation.run import run_panel
from experiments.adaptation.settings import AdaptationSettings
from experiments.paths import DATA_DIR, RUNS_DIR
from horde.provenance import atomic_write_json, run_metadata

#: hunt seeds are ≥ this: above every selection seed the study uses (1000 + a reported seed)
HUNT_SEED_BASE = 2000
#: the two learners of the hunt: the study's, and the same without its truncation of ρ
HUNTED = ("autostep_tuned", "autostep_tuned_untruncated")


@dataclass(frozen=True)
class HuntSettings:
    """Run the study's ``autostep_tuned`` on many robots of seeds the study never reports."""

    seeds: tuple[int, ...] = (2000, 2001)
    """the hunt's master seeds, each ≥ 2000"""
    n_robots: int = 100
    """robots per seed (each seed's robots share one stream: seed 2001's robot 77 is the one
    that blew up in a batch of 100)"""
    study_results: Path = DATA_DIR / "adaptation" / "results.json"
    """the study whose chosen ``autostep_tuned`` settings are hunted"""
    output: Path = RUNS_DIR / "adaptation_hunt" / "autostep_hunt.json"
    """where the outcome is written"""

    def __post_init__(self) -> None:
        if not self.seeds or any(s < HUNT_SEED_BASE for s in self.seeds):
            raise ValueError(f"seeds must be a non-empty tuple of seeds >= {HUNT_SEED_BASE}; "
                             f"got {self.seeds!r}")  # fmt: skip
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds must be distinct; got {self.seeds!r}")
        if not isinstance(self.n_robots, int) or self.n_robots < 1:
            raise ValueError(f"n_robots must be an int >= 1; got {self.n_robots!r}")


def hunted_members(study: dict[str, Any]) -> list[Member]:
    """``autostep_tuned`` as the study chose it, then the same without the truncation of ρ."""
    r = study["learners"]["autostep_tuned"]
    ceiling = math.inf if r["alpha_max"] is None else float(r["alpha_max"])
    rho_max = r.get("rho_max")
    if rho_max is None:
        raise ValueError(
            "the study's autostep_tuned has no rho_max (a study from before issue 19); rerun it"
        )
    tuned = Member("autostep", float(r["alpha"]), float(r["mu"]), ceiling, float(rho_max))
    return [tuned, Member("autostep", tuned.alpha, tuned.mu, ceiling)]


def hunt(check: HuntSettings, members: list[Member]) -> dict[str, Any]:
    """Every robot's final relative error after the change, by learner and seed, and the
    count within the band."""
    settings = AdaptationSettings()
    per_learner: dict[str, dict[str, Any]] = {
        name: {"errors": {}, "first_entry_steps": {}} for name in HUNTED
    }
    for seed in check.seeds:
        rows, _ = run_panel(settings, members, list(HUNTED), seed, check.n_robots)
        after = rows[rows["phase"] == "after_change"].sort_values("robot")
        for name in HUNTED:
            mine = after[after["learner"] == name]
            per_learner[name]["errors"][str(seed)] = [
                round(float(e), 6) for e in mine["final_error"].clip(upper=1e9)
            ]
            per_learner[name]["first_entry_steps"][str(seed)] = [
                int(s) for s in mine["first_entry_step"]
            ]
    out: dict[str, Any] = {}
    for name, member in zip(HUNTED, members, strict=True):
        errors = per_learner[name]["errors"]
        flat = [(seed, robot, e) for seed, errs in errors.items() for robot, e in enumerate(errs)]
        outside = [{"seed": int(s), "robot": r, "final_relative_error": e}
                   for s, r, e in flat if not e <= settings.band]  # fmt: skip
        out[name] = {
            "alpha": member.alpha,
            "mu": member.mu,
            "alpha_max": None if member.alpha_max == math.inf else member.alpha_max,
            "rho_max": member.rho_max,
            "n_robots": len(flat),
            "n_within_band": len(flat) - len(outside),
            "max_final_relative_error": max(e for _, _, e in flat),
            "outside_band": outside,
            **per_learner[name],
        }
    return {
        "seeds": list(check.seeds),
        "n_robots_per_seed": check.n_robots,
        "band": settings.band,
        "phase": "after_change",
        "learners": out,
        "all_within_band": out[HUNTED[0]]["n_within_band"] == out[HUNTED[0]]["n_robots"],
    }


def main(check: HuntSettings) -> int:
    study = json.loads(check.study_results.read_text())["adaptation"]
    members = hunted_members(study)
    record = hunt(check, members)
    metadata = run_metadata(AdaptationSettings(), list(check.seeds), check=check)
    atomic_write_json(check.output, {"autostep_hunt": record, "metadata": metadata})
    for name in HUNTED:
        r = record["learners"][name]
        largest = r["max_final_relative_error"]
        print(f"{name:<27} within {record['band']:.0%} after the change: {r['n_within_band']}/"
              f"{r['n_robots']} robots (largest final error {largest:.3g})")  # fmt: skip
    print(f"wrote {check.output}")
    return 0 if record["all_within_band"] else 1


if __name__ == "__main__":
    sys.exit(main(tyro.cli(HuntSettings, prog="python -m experiments.adaptation.hunt")))
