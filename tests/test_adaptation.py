"""The adaptation study (issue 11, items 2 and 3): the panel, the α selection, the summaries,
a tiny end-to-end run and the report's claims against the committed data."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from experiments.adaptation.analysis import learner_results, select_alphas
from experiments.adaptation.panel import LEARNERS, LearnerPanel, panel_factory
from experiments.adaptation.run import main as run_study
from experiments.adaptation.settings import AdaptationSettings
from experiments.common.stream import Phase, run_stream
from experiments.paths import REPO_ROOT

TINY = AdaptationSettings(
    n_seeds=3,
    selection_robots=2,
    alphas=(0.02, 0.1),
    wood_steps=400,
    suspended_steps=400,
    min_hold_steps=20,
    curve_every=50,
)


def _theta_after(learner: Any, settings: AdaptationSettings, steps: int = 300) -> Any:
    demons = run_stream(
        settings.behaviour(),
        [Phase("wood", steps), Phase("suspended", steps)],
        3,
        7,
        settings.demon(),
        learner=learner,
    )
    return demons.learner


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_a_panel_member_learns_what_it_would_learn_alone(name: str) -> None:
    """Every member sees the stream it would see alone (the task behaviour ignores r_c)."""
    members = [("gq", 0.005), (name, 0.02), (name, 0.05)]
    panel = _theta_after(panel_factory(members), TINY)
    assert isinstance(panel, LearnerPanel)
    for k in (1, 2):
        alpha = members[k][1]
        alone = _theta_after(
            lambda n, f, a, e, lam, alpha=alpha: LEARNERS[name](n, f, alpha, e, lam), TINY
        )
        np.testing.assert_array_equal(panel.member_theta(k), alone.theta)
        assert np.abs(alone.theta).max() > 1.0  # it learnt something
    first = _theta_after(lambda n, f, a, e, lam: LEARNERS["gq"](n, f, 0.005, e, lam), TINY)
    np.testing.assert_array_equal(panel.theta, first.theta)


def test_panel_factory_rejects_bad_members() -> None:
    with pytest.raises(ValueError, match="learner name"):
        panel_factory([("td", 0.1)])
    with pytest.raises(ValueError, match="alpha"):
        panel_factory([("gq", 0.0)])
    with pytest.raises(ValueError, match="members"):
        LearnerPanel([], 2, 32, 0.0, 1.0)


def test_settings_reject_bad_input() -> None:
    with pytest.raises(ValueError, match="selection_seed_offset"):
        replace(TINY, selection_seed_offset=0)
    with pytest.raises(ValueError, match="learners"):
        replace(TINY, learners=("true_online", "gq"))
    with pytest.raises(ValueError, match="alphas"):
        replace(TINY, alphas=(0.1, -1.0))
    with pytest.raises(ValueError, match="n_seeds"):
        replace(TINY, n_seeds=1)
    assert TINY.selection_seed != TINY.seed


def _rows(learner: str, alpha: float, phase: str, steps: list[int], final: float) -> pd.DataFrame:
    n = len(steps)
    return pd.DataFrame(
        {
            "learner": learner,
            "alpha": alpha,
            "phase": phase,
            "robot": np.arange(n),
            "convergence_step": steps,
            "first_entry_step": [max(s, 0) for s in steps],
            "outside_share_after_entry": 0.0,
            "final_error": final,
            "signed_final_error": -final,
            "truth": 20.0,
            "visits": 100,
            "band_exits": 2,
            "band_exits_at_live_cut": 1,
            "steps_at_live_cut_share": 0.01,
            "swing_steps": 0.5,
        }
    )


def test_selection_takes_the_least_restricted_mean_and_breaks_ties_by_convergence() -> None:
    settings = replace(TINY, learners=("gq", "true_online"), suspended_steps=1000)
    frame = pd.concat(
        [
            # restricted means: gq 0.02 → (100 + 1000) / 2 = 550, gq 0.1 → 300
            _rows("gq", 0.02, "after_change", [100, -1], 0.01),
            _rows("gq", 0.1, "after_change", [200, 400], 0.01),
            # a tie at 500: 0.1 has both robots converged, 0.02 one censored
            _rows("true_online", 0.02, "after_change", [0, -1], 0.01),
            _rows("true_online", 0.1, "after_change", [500, 500], 0.02),
            *(_rows(n, a, "from_scratch", [1, 1], 0.0) for n in ("gq", "true_online")
              for a in (0.02, 0.1)),
        ]
    )  # fmt: skip
    chosen = select_alphas(frame, settings)["chosen"]
    assert chosen == {"gq": 0.1, "true_online": 0.1}
    # an α that does not converge from scratch on 80 % of the robots is not eligible
    frame.loc[
        (frame["learner"] == "gq") & (frame["alpha"] == 0.1) & (frame["phase"] == "from_scratch")
        & (frame["robot"] == 0), "convergence_step"
    ] = -1  # fmt: skip
    chosen = select_alphas(frame, settings)
    assert chosen["chosen"] == {"gq": 0.02, "true_online": 0.1}
    assert not chosen["table"]["gq"]["0.1"]["eligible"]


def test_speedup_logrank_and_the_bar() -> None:
    settings = replace(TINY, learners=("gq", "true_online"), suspended_steps=10_000)
    gq = [5000 + 100 * i for i in range(10)]
    fast = [500 + 10 * i for i in range(9)] + [-1]
    frame = pd.concat(
        [
            _rows("gq", 0.005, "after_change", gq, 0.03),
            _rows("gq", 0.005, "from_scratch", gq, 0.01),
            _rows("true_online", 0.05, "after_change", fast, 0.04),
            _rows("true_online", 0.05, "from_scratch", gq, 0.01),
        ]
    )
    out = learner_results(frame, settings)
    to = out["learners"]["true_online"]
    restricted = (sum(fast[:9]) + 10_000) / 10
    assert to["speedup_after_change"] == pytest.approx(np.mean(gq) / restricted)
    assert to["speedup_from_scratch"] == pytest.approx(1.0)
    assert to["n_converged"] == 9 and to["n_seeds"] == 10
    assert to["logrank_vs_gq_after_change"]["p_value"] < 0.05
    assert to["logrank_vs_gq_from_scratch"]["p_value"] > 0.5
    assert out["best_new_learner"] == "true_online"
    assert out["final_error_bound"] == pytest.approx(0.05)  # max(GQ's 3 %, the 5 % band)
    checks = out["checks"]
    assert checks["converged_share_at_least_80pct"]
    assert checks["final_error_within_bound"]
    assert checks["speedup_at_least_5"] is bool(np.mean(gq) / restricted >= 5)
    assert out["meets_bar"] is all(checks.values())


def test_tiny_study_writes_the_issue_shape_and_reproduces(tmp_path: Path) -> None:
    paths = [run_study(replace(TINY, out_dir=tmp_path / d)) for d in ("a", "b")]
    a, b = (json.loads(p.read_text()) for p in paths)
    assert a == b  # seeded: the same settings give the same results, bit for bit
    res = a["adaptation"]
    assert set(res["learners"]) == {"gq", "true_online", "autostep", "autostep_capped"}
    keys = {
        "alpha",
        "convergence_after_change_steps_mean",
        "convergence_after_change_ci95",
        "n_converged",
        "n_seeds",
        "convergence_from_scratch_steps_mean",
        "final_relative_error",
    }
    for r in res["learners"].values():
        assert keys <= set(r)
        assert r["n_seeds"] == TINY.n_seeds
        assert r["alpha"] in TINY.alphas
    assert res["selection"]["seed"] == TINY.seed + TINY.selection_seed_offset != res["seed"]
    assert (tmp_path / "a" / "metadata.json").exists()
    from experiments.adaptation.plot import PlotSettings
    from experiments.adaptation.plot import main as plot

    plot(PlotSettings(data_dir=tmp_path / "a", output=tmp_path / "fig.pdf"))
    assert (tmp_path / "fig.png").stat().st_size > 0


# --- the report's claims (paper/sections/adaptation.md.in) against the committed data -------
RESULTS = REPO_ROOT / "data" / "adaptation" / "results.json"


@pytest.fixture(scope="module")
def committed() -> dict[str, Any]:
    if not RESULTS.exists():
        pytest.skip("run `make adaptation` first")
    return json.loads(RESULTS.read_text())["adaptation"]


def test_claim_answer_and_the_learner_that_does_it(committed: dict[str, Any]) -> None:
    L = committed["learners"]
    best = committed["best_new_learner"]
    # "Answer: yes, by step-size adaptation, and only just." — the issue's bar, met by
    # autostep_capped; "barely above 5"
    assert committed["meets_bar"] is True
    assert best == "autostep_capped"
    assert all(committed["checks"].values())
    assert 5 <= L[best]["speedup_after_change"] < 5.5
    assert L[best]["logrank_vs_gq_after_change"]["p_value"] < 0.05
    # "the ratio of the converged robots' means is larger"
    ratio = (
        L["gq"]["convergence_after_change_steps_mean"]
        / L[best]["convergence_after_change_steps_mean"]
    )
    assert ratio > L[best]["speedup_after_change"]
    # "nothing is lost in accuracy"; "Every new learner ends with a smaller final error"
    for name in ("true_online", "autostep", "autostep_capped"):
        assert L[name]["final_relative_error"] < L["gq"]["final_relative_error"]
    # "It also learns wood from scratch … faster"
    assert L[best]["speedup_from_scratch"] > 2
    assert L[best]["logrank_vs_gq_from_scratch"]["p_value"] < 0.05
    # "robot(s) did not converge from scratch, and … not after the change" (some did not)
    assert L[best]["from_scratch"]["n_censored"] >= 1
    assert L[best]["after_change"]["n_censored"] >= 1
    # "The other new learners do not come close": true online significant, plain Autostep not
    for name in ("true_online", "autostep"):
        assert L[name]["speedup_after_change"] < 2.5
    assert L["true_online"]["logrank_vs_gq_after_change"]["p_value"] < 0.05
    assert L["autostep"]["logrank_vs_gq_after_change"]["p_value"] >= 0.05
    assert L["gq"]["alpha"] == 0.005  # "the Fig. 1 demon (GQ(λ), α = 0.005 …)"


def test_claim_selection(committed: dict[str, Any]) -> None:
    sel = committed["selection"]
    assert sel["seed"] != committed["seed"]
    gq = sel["table"]["gq"]
    # "without this condition GQ(λ) would be judged at an α that never learns wood in time"
    unconditioned = min(gq, key=lambda a: gq[a]["restricted_mean_steps"])
    assert float(unconditioned) != sel["chosen"]["gq"]
    assert gq[unconditioned]["from_scratch_n_converged"] < 0.8 * gq[unconditioned]["n_seeds"]
    # "fewer robots converge after the change as the α of GQ(λ) or true online GQ(λ) rises
    # above the chosen one"
    for name in ("gq", "true_online"):
        cells = sel["table"][name]
        above = sorted((float(a), c["n_converged"]) for a, c in cells.items())
        above = [n for a, n in above if a >= sel["chosen"][name]]
        assert above == sorted(above, reverse=True) and above[0] > above[-1], (name, above)


def test_claim_what_does_it(committed: dict[str, Any]) -> None:
    a, c, gq = (committed["learners"][n] for n in ("autostep", "autostep_capped", "gq"))
    # "At μ = 0.01, Autostep already gets near the answer fast … first enters the band … sooner.
    # But it leaves the band again"
    assert a["speedup_from_scratch"] > 1.5
    assert a["logrank_vs_gq_from_scratch"]["p_value"] < 0.05
    assert a["first_entry_speedup_after_change"] > 2
    assert a["speedup_after_change"] < a["first_entry_speedup_after_change"] / 2
    # "With μ = 0.1 and the ceiling, the first entry is … sooner …, and the prediction then
    # stays … outside the band on only …, against … for GQ(λ)"
    assert c["first_entry_speedup_after_change"] > a["first_entry_speedup_after_change"]
    assert (
        c["after_change"]["outside_share_after_entry_mean"]
        < gq["after_change"]["outside_share_after_entry_mean"] / 3
    )
    # "swings … far less than its α₀ would give at a fixed step size"
    assert c["after_change"]["swing_relative"] < c["swing_predicted_relative"] / 3
    assert c["after_change"]["swing_relative"] < gq["after_change"]["swing_relative"] / 2


def test_claim_why_a_fixed_step_size_cannot(committed: dict[str, Any]) -> None:
    L = committed["learners"]
    gq = L["gq"]["after_change"]
    # "Every learner leaves the band again after its first entry …, GQ(λ) most."
    share = {n: r["after_change"]["outside_share_after_entry_mean"] for n, r in L.items()}
    assert all(v > 0 for v in share.values())
    assert max(share, key=lambda n: share[n]) == "gq"
    assert gq["band_exits_per_robot"] > 10
    # the swing is about α n²/2 (within 30 %) for the constant-α learners
    for name in ("gq", "true_online"):
        measured = L[name]["after_change"]["swing_relative"]
        assert measured == pytest.approx(L[name]["swing_predicted_relative"], rel=0.3)
    # "At 5× Fig. 1's α the swing alone would be about 5 × … of the truth, more than the band"
    assert 5 * L["gq"]["swing_predicted_relative"] > committed["band"]
    # "Autostep raises its step sizes …, so its swing exceeds what its α₀ predicts"
    assert (
        L["autostep"]["after_change"]["swing_relative"] > L["autostep"]["swing_predicted_relative"]
    )
    # exits coincide with live cuts more often than steps do, but they are a small share
    assert gq["band_exits_at_live_cut_share"] > 2 * gq["steps_at_live_cut_share"]
    assert gq["band_exits_at_live_cut_share"] < 0.2


def test_exits_first_entry_and_swing_by_hand() -> None:
    from experiments.adaptation.run import _exits, _robot_rows

    settings = replace(TINY, band=0.05, min_hold_steps=1, swing_periods=1)
    # one robot, 200 steps: enters at 10, exits at 50 (a live cut at 51), back at 60,
    # exits at 120 (no cut), back at 130 and stays
    err = np.full((200, 1), 0.01)
    err[:10] = 0.5
    err[50:60] = 0.2
    err[120:130] = 0.2
    cut = np.zeros((200, 1), bool)
    cut[51] = True
    cut[180] = True  # not near an exit
    q = np.full((200, 1), 20.0)
    q[150:160] = 22.0  # the last period's swing: 2 steps
    out = _exits(settings, err, cut, q)
    assert out["band_exits"].tolist() == [2]
    assert out["band_exits_at_live_cut"].tolist() == [1]
    assert out["steps_at_live_cut_share"][0] == pytest.approx(
        4 / 199
    )  # exits at t = r + 1 near a cut at t or t + 1: r = 49, 50, 178, 179
    assert out["swing_steps"].tolist() == [2.0]
    rows = _robot_rows(
        settings, "gq", 0.1, "after_change", err, np.array([19.0]), np.array([20.0]), np.ones(1)
    )
    assert rows["first_entry_step"].tolist() == [10]
    assert rows["convergence_step"].tolist() == [130]
    assert rows["outside_share_after_entry"][0] == pytest.approx(20 / 190)
    assert rows["signed_final_error"][0] == pytest.approx(-0.05)
