"""The robot on which the adaptation study's ``autostep_tuned`` blew up (issue 19), kept.

Hunt seed 2001 (≥ 2000: neither a reported seed nor a selection seed), robot 77 of a batch of
100, at the settings the study chose on its selection seed (α₀ = 0.01, μ = 0.1, α_max = 0.05):
without the truncation of ρ in the traces its prediction falls from 19.7 to 10.1 in one step
53 800 steps in (a STOP in ROTATE mode, ρ = 200, multiplies the trace of the state it had just
left, where Autostep's normaliser cannot see it; see :mod:`horde.learners.autostep`), and it
ends the suspended phase 26 % below the truth of 20.3; with ρ_max = 1 it ends within the 5 %
band. Both run on the very same stream, so the test fails if the fix is undone. It runs the
whole study setup for 100 robots (a minute or two on one core).
"""

from __future__ import annotations

import pytest

from experiments.adaptation.panel import Member
from experiments.adaptation.run import run_panel
from experiments.adaptation.settings import TUNED_RHO_MAX, AdaptationSettings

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


def test_the_robot_that_blew_up_ends_within_the_band_with_the_truncated_trace(
    final_errors: dict[str, float],
) -> None:
    assert TUNED_RHO_MAX == 1.0
    assert final_errors["truncated"] <= AdaptationSettings().band


def test_the_same_robot_without_the_truncation_still_blows_up(
    final_errors: dict[str, float],
) -> None:
    """The test above would pass for a robot that never blew up: this one did."""
    assert final_errors["untruncated"] > 0.2
