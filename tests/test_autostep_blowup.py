"""The robot on which the adaptation study's ``autostep_tuned`` blew up (issue 19), kept.

Hunt seed 2001 (≥ 2000: neither a reported seed nor a selection seed), robot 77 of a batch of
100, at the settings the study chose on its selection seed (α₀ = 0.01, μ = 0.1, α_max = 0.05):
without the truncation of ρ in the traces its prediction falls from 19.7 to 10.1 in one step
53 800 steps in (a STOP in ROTATE mode, ρ = 200, multiplies the trace of the state it had just
left, where Autostep's normaliser cannot see it; see :mod:`horde.learners.autostep`), and it
ends the suspended phase 26 % below the truth of 20.3; with ρ_max = 1 it ends within the 5 %
band. Both run on the very same stream, so the test fails if the fix is undone. It runs the
whole study setup for 100 robots (minutes of CPU: marked slow, so `make test` leaves it out and
CI runs it with `make test-slow`).
"""

from __future__ import annotations

import json

import pytest

from experiments.adaptation.hunt import HUNT_SEED_BASE, HUNTED, HuntSettings, hunted_members
from experiments.adaptation.panel import Member
from experiments.adaptation.run import run_panel
from experiments.adaptation.settings import TUNED_RHO_MAX, AdaptationSettings
from experiments.paths import DATA_DIR

SEED, N_ROBOTS, ROBOT = 2001, 100, 77
ALPHA0, MU, ALPHA_MAX = 0.01, 0.1, 0.05


@pytest.fixture(scope="module")
def final_errors() -> dict[str, float]:
    settings = AdaptationSettings()
    members = [Member("autostep", ALPHA0, MU, ALPHA_MAX, TUNED_RHO_MAX),
               Member("autostep", ALPHA0, MU, ALPHA_MAX)]  # fmt: skip
    rows, _ = run_panel(settings, members, ["truncated", "untruncated"], SEED, N_ROBOTS)
    mine = rows[(rows["phase"] == "after_change") & (rows["robot"] == ROBOT)]
    return dict(zip(mine["learner"], mine["final_error"].astype(float), strict=True))


@pytest.mark.slow
def test_the_robot_that_blew_up_ends_within_the_band_with_the_truncated_trace(
    final_errors: dict[str, float],
) -> None:
    assert TUNED_RHO_MAX == 1.0
    assert final_errors["truncated"] <= AdaptationSettings().band


@pytest.mark.slow
def test_the_same_robot_without_the_truncation_still_blows_up(
    final_errors: dict[str, float],
) -> None:
    """The test above would pass for a robot that never blew up: this one did."""
    assert final_errors["untruncated"] > 0.2


# --- the hunt (python -m experiments.adaptation.hunt, make adaptation-hunt) --------------------
def test_hunt_settings_refuse_seeds_the_study_could_use() -> None:
    with pytest.raises(ValueError, match="seeds must be"):
        HuntSettings(seeds=(1001,))  # a selection seed
    with pytest.raises(ValueError, match="seeds must be"):
        HuntSettings(seeds=())
    with pytest.raises(ValueError, match="distinct"):
        HuntSettings(seeds=(2000, 2000))
    with pytest.raises(ValueError, match="n_robots"):
        HuntSettings(n_robots=0)


def test_hunted_members_are_the_studys_choice_with_and_without_the_truncation() -> None:
    study = json.loads((DATA_DIR / "adaptation" / "results.json").read_text())["adaptation"]
    tuned, untruncated = hunted_members(study)
    chosen = study["learners"]["autostep_tuned"]
    assert (tuned.alpha, tuned.mu, tuned.alpha_max) == (
        chosen["alpha"], chosen["mu"], chosen["alpha_max"])  # fmt: skip
    assert tuned.rho_max == chosen["rho_max"] == TUNED_RHO_MAX
    assert untruncated == Member("autostep", tuned.alpha, tuned.mu, tuned.alpha_max)
    old = {**study, "learners": {"autostep_tuned": {**chosen, "rho_max": None}}}
    with pytest.raises(ValueError, match="rho_max"):
        hunted_members(old)


def test_claim_every_hunted_robot_ends_within_the_band() -> None:
    """The issue's bar: within 5 % after the change on every one of at least 100 robots over
    seeds the study never reports, recounted from the recorded errors."""
    path = DATA_DIR / "adaptation_hunt" / "autostep_hunt.json"
    if not path.exists():
        pytest.skip("run `make adaptation-hunt` first")
    record = json.loads(path.read_text())["autostep_hunt"]
    assert all(s >= HUNT_SEED_BASE for s in record["seeds"])
    for name, r in record["learners"].items():
        errors = [e for errs in r["errors"].values() for e in errs]
        assert r["n_robots"] == len(errors) == len(record["seeds"]) * record["n_robots_per_seed"]
        assert r["n_within_band"] == sum(e <= record["band"] for e in errors), name
        assert r["max_final_relative_error"] == max(errors)
    tuned = record["learners"][HUNTED[0]]
    assert tuned["n_robots"] >= 100 and tuned["n_within_band"] == tuned["n_robots"]
    assert record["all_within_band"] is True
