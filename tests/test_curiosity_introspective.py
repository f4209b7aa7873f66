"""The introspective-curiosity study (issue 22): its settings, its two selection rules, its
analysis and moonshot, a tiny end-to-end run, and the committed data's shape."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from experiments.curiosity.analysis import select_alternations
from experiments.curiosity_introspective import plot, tables
from experiments.curiosity_introspective.study import (
    MOONSHOT,
    SETTINGS,
    StudySettings,
    analyse,
    choose_scales,
    main,
)
from experiments.paths import DATA_DIR
from experiments.report import markdown

H = 1000


def record(
    scratch: list[int | None], after: list[int | None], error: float = 0.1
) -> dict[str, Any]:
    """A run's result with only what the analysis reads."""

    def phase(steps: list[int | None]) -> dict[str, Any]:
        n = len(steps)
        return {
            "steps": H,
            "fig1_state": {"convergence_step": steps, "mean_error": [error] * n},
            "curiosity_reward": [0.0] * n,
            "late_curiosity_reward": [0.0] * n,
            "stop_fraction": [0.5] * n,
        }

    return {"from_scratch": phase(scratch), "after_change": phase(after),
            "diverged_at": [-1] * len(scratch)}  # fmt: skip


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"rewards": ("eq1_fixed", "novelty")}, "rewards must be among"),
        ({"behaviours": ()}, "behaviours must name at least one"),
        ({"behaviours": ("alternate_5",)}, "behaviours must be curiosity behaviours"),
        ({"alternations": ("random",)}, "alternations must be alternate_<h>"),
        ({"scale_factors": (1.0, 0.0)}, "scale_factors must be > 0"),
        ({"selection_seed": 0}, "selection_seed must be >= 1000"),
        ({"selection_batch_size": 0}, "selection_batch_size must be an int >= 1"),
        ({"executor": "cloud"}, "executor must be one of"),
    ],
)
def test_bad_settings_name_the_argument(change: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        StudySettings(**change)


def test_a_scale_factor_multiplies_the_rewards_default_scale() -> None:
    s = StudySettings()
    fixed = s.scaled("eq1_fixed", "curiosity_q", "clean", 4.0)
    assert fixed.r_c_scale == pytest.approx(4.0 * s.run.demon.alpha)
    autostep = s.scaled("eq1_autostep", "curiosity_q", "distractors", 0.25)
    assert autostep.r_c_scale == pytest.approx(0.25 * s.run.introspective.alpha0)
    assert autostep.condition == "distractors"
    assert s.scaled("error_reduction", "curiosity_bandit", "clean", 1.0).r_c_scale == 1.0


def test_the_specs_run_every_cell_once_at_its_chosen_scale() -> None:
    s = StudySettings(
        rewards=("eq1_fixed", "error_reduction"),
        behaviours=("curiosity_q",),
        alternations=("alternate_5", "alternate_25"),
        scale_factors=(1.0, 4.0),
    )
    select = s.selection_specs()
    assert [x.name for x in select] == [
        "select.alternate_5", "select.alternate_25",
        "select.eq1_fixed.curiosity_q.x1", "select.eq1_fixed.curiosity_q.x4",
        "select.error_reduction.curiosity_q.x1", "select.error_reduction.curiosity_q.x4",
    ]  # fmt: skip
    assert {x.seed for x in select} == {s.selection_seed}
    assert {x.settings.batch_size for x in select} == {s.selection_batch_size}
    scales = {"eq1_fixed.curiosity_q": 4.0, "error_reduction.curiosity_q": 1.0}
    alts = {"from_scratch": "alternate_25", "after_change": "alternate_25"}
    reported = {x.name: x for x in s.reported_specs(alts, scales)}
    assert list(reported) == [
        "square_wave_task", "alternate_25",
        "eq1_fixed.curiosity_q.single_demon", "eq1_fixed.curiosity_q.distractors",
        "error_reduction.curiosity_q.single_demon", "error_reduction.curiosity_q.distractors",
    ]  # fmt: skip
    assert {x.seed for x in reported.values()} == {s.seed}
    spec = reported["eq1_fixed.curiosity_q.distractors"].settings
    assert spec.condition == "distractors" and spec.batch_size == s.run.batch_size
    assert spec.r_c_scale == pytest.approx(4.0 * s.run.demon.alpha)


def test_the_alternation_with_the_smallest_restricted_mean_is_chosen_per_phase() -> None:
    # the curiosity study's rule, which the study calls on its selection runs
    def alternations(**runs: dict[str, Any]) -> list[dict[str, Any]]:
        return [{**r, "behaviour": name} for name, r in runs.items()]

    chosen, scores = select_alternations(alternations(
        alternate_5=record([100, 200, None], [900, None, None]),
        alternate_25=record([400, 500, 600], [300, 300, 300]),
    ))  # fmt: skip
    # from scratch: (100 + 200 + 1000)/3 = 433 against 500; after: 300 against 967
    assert chosen == {"from_scratch": "alternate_5", "after_change": "alternate_25"}
    assert scores["from_scratch"]["alternate_5"]["restricted_mean_steps"] == pytest.approx(1300 / 3)
    # a tie goes to the smaller mean error, then to the shorter period
    tied = alternations(
        alternate_5=record([100], [100], 0.2), alternate_25=record([100], [100], 0.1)
    )
    assert select_alternations(tied)[0]["after_change"] == "alternate_25"
    same = alternations(alternate_25=record([100], [100]), alternate_5=record([100], [100]))
    assert select_alternations(same)[0]["from_scratch"] == "alternate_5"


def test_the_scale_with_the_smallest_sum_over_phases_is_chosen_ties_nearest_one() -> None:
    runs = {0.25: record([100], [900]), 1.0: record([500], [600]), 4.0: record([300], [400])}
    best, scores = choose_scales(runs)
    assert best == 4.0 and scores["4"]["restricted_mean_steps_sum"] == 700
    assert choose_scales({0.25: record([100], [100]), 1.0: record([100], [100]),
                          4.0: record([100], [100])})[0] == 1.0  # fmt: skip
    assert (
        choose_scales({0.25: record([100], [100], 0.3), 4.0: record([100], [100], 0.2)})[0] == 4.0
    )


def _reported(
    cells: dict[str, tuple[list[int | None], list[int | None]]], n: int = 30
) -> dict[str, Any]:
    out = {
        "square_wave_task": record([800] * n, [800] * n),
        "alternate_25": record([400] * n, [400] * n),
    }
    for key, (single, distractors) in cells.items():
        out[f"{key}.single_demon"] = record(single, single)
        out[f"{key}.distractors"] = record(distractors, distractors)
    return out


ALTS = {"from_scratch": "alternate_25", "after_change": "alternate_25"}


def test_cells_hold_ratios_paired_tests_holm_and_verdicts() -> None:
    fast = [420] * 30
    slow = [None] * 30
    reported = _reported({"eq1_fixed.curiosity_q": (fast, slow),
                          "error_reduction.curiosity_q": ([300] * 30, slow)})  # fmt: skip
    out = analyse(reported, ALTS, ("eq1_fixed", "error_reduction"), ("curiosity_q",))
    c = out["cells"]["eq1_fixed.curiosity_q"]["single_demon"]["after_change"]
    assert c["n_seeds"] == 30 and c["n_converged"] == 30
    assert c["km_median_ratio_to_best_alternation"] == pytest.approx(420 / 400)
    assert c["meets_moonshot_bar"]
    assert c["verdict"]["best_alternation"] == "slower"  # 30 of 30 robots later
    assert c["verdict"]["square_wave"] == "faster"
    d = out["cells"]["eq1_fixed.curiosity_q"]["distractors"]["after_change"]
    assert d["km_median_ratio_to_best_alternation"] is None and not d["meets_moonshot_bar"]
    assert (
        out["cells"]["error_reduction.curiosity_q"]["single_demon"]["from_scratch"]["verdict"][
            "best_alternation"
        ]
        == "faster"
    )
    # the family: 2 rewards × 2 settings × 2 phases × 2 rivals
    assert len(out["holm"]["raw"]) == 16
    raw, adjusted = out["holm"]["raw"], out["holm"]["adjusted"]
    assert all(adjusted[k] is None or adjusted[k] >= raw[k] for k in raw)
    assert out["baselines"]["after_change"]["best_alternation_km_median_steps"]["median"] == 400
    counts = out["verdict_counts"]["single_demon"]["from_scratch"]
    assert counts == {"faster": 1, "no_difference": 0, "slower": 1, "untested": 0}
    assert out["verdict_counts"]["distractors"]["after_change"]["slower"] == 2


def test_each_introspective_reward_is_tested_against_the_fixed_eq1_in_a_family_of_its_own() -> None:
    n = 30
    reported = _reported({
        "eq1_fixed.curiosity_q": ([None] * n, [500] * n),
        # from scratch: converges on all 30 robots where Eq. 1 converges on none; with
        # distractors Eq. 1 is first on every robot
        "error_reduction.curiosity_q": ([300] * n, [600] * n),
        "step_size_change.curiosity_q": ([None] * n, [None] * n),  # never: no test
    })  # fmt: skip
    rewards = ("eq1_fixed", "error_reduction", "step_size_change")
    out = analyse(reported, ALTS, rewards, ("curiosity_q",))
    family = out["versus_eq1_fixed"]
    # 2 rewards × 2 settings × 2 phases, Eq. 1 itself left out
    assert len(family["tests"]) == 8
    single = family["tests"]["error_reduction.curiosity_q.single_demon.from_scratch"]
    assert (single["wins_a"], single["wins_b"]) == (30, 0) and single["verdict"] == "faster"
    distractors = family["tests"]["error_reduction.curiosity_q.distractors.after_change"]
    assert (distractors["wins_a"], distractors["wins_b"]) == (0, 30)
    assert distractors["verdict"] == "slower"
    never = family["tests"]["step_size_change.curiosity_q.single_demon.after_change"]
    assert never["p_value"] is None and never["verdict"] == "untested"
    # with distractors step_size_change loses on every robot to Eq. 1's 500
    lost = family["tests"]["step_size_change.curiosity_q.distractors.from_scratch"]
    assert lost["verdict"] == "slower"
    # Holm over this family alone: 6 tests (the 2 untested are left out), and the comparison
    # with the alternation keeps its own family
    assert family["family_size"] == 6
    raw = {k: t["p_value"] for k, t in family["tests"].items()}
    assert single["p_holm"] == pytest.approx(min(1.0, 6 * raw[min(
        (k for k in raw if raw[k] is not None), key=lambda k: raw[k])]))  # fmt: skip
    assert len(out["holm"]["raw"]) == 3 * 2 * 2 * 2
    assert family["verdict_counts"]["single_demon"]["from_scratch"] == {
        "faster": 1, "no_difference": 0, "slower": 0, "untested": 1
    }  # fmt: skip
    assert family["verdict_counts"]["distractors"]["after_change"]["slower"] == 2
    verdicts = [t["verdict"] for t in family["tests"].values()]
    assert family["verdict_totals"] == {
        v: verdicts.count(v) for v in ("faster", "no_difference", "slower", "untested")
    }
    assert sum(family["verdict_totals"].values()) == len(family["tests"])
    assert analyse(reported, ALTS, rewards[1:], ("curiosity_q",))["versus_eq1_fixed"] is None
    frame = tables.versus_eq1_fixed({"curiosity_introspective": out})
    assert len(frame) == 2 and frame.iloc[0, 2].startswith("30–0 faster (p_Holm")
    assert frame.iloc[1, 3] == "0–0 untested"


def test_the_moonshot_needs_both_settings_and_a_fixed_eq1_that_misses() -> None:
    at_bar = [int(400 * MOONSHOT["max_ratio"])] * 30
    too_few = at_bar[:26] + [None] * 4
    cases = {
        # both settings at the bar, fixed-α Eq. 1 censored with distractors: reached
        "reached": ({"error_reduction.curiosity_q": (at_bar, at_bar)}, True),
        # distractors on only 26 robots: not reached
        "too_few": ({"error_reduction.curiosity_q": (at_bar, too_few)}, False),
        # the fixed-α Eq. 1 reaches the bar with distractors too: not reached
        "fixed_too": ({"error_reduction.curiosity_q": (at_bar, at_bar),
                       "eq1_fixed.curiosity_q": ([400] * 30, [400] * 30)}, False),
        # 1.1× plus one step: not reached
        "slower": ({"error_reduction.curiosity_q": (at_bar, [441] * 30)}, False),
    }  # fmt: skip
    for name, (cells, achieved) in cases.items():
        cells.setdefault("eq1_fixed.curiosity_q", ([400] * 30, [None] * 30))
        out = analyse(_reported(cells), ALTS, ("eq1_fixed", "error_reduction"), ("curiosity_q",))
        shot = out["moonshot"]
        assert shot["achieved"] is achieved, name
        assert shot["closest"] == "error_reduction.curiosity_q", name
    assert shot["closest_worst_ratio"] == pytest.approx(441 / 400)
    assert shot["closest_min_converged"] == 30


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("introspective")
    main(
        StudySettings(
            run=StudySettings().run.__class__(wood_steps=1200, suspended_steps=1200, batch_size=3,
                                              min_hold_steps=100),
            rewards=("eq1_fixed", "error_reduction"),
            behaviours=("curiosity_bandit",),
            alternations=("alternate_5", "alternate_25"),
            scale_factors=(1.0, 4.0),
            selection_batch_size=2,
            out_dir=out,
            executor="serial",
        )
    )  # fmt: skip
    return out


def test_a_tiny_study_writes_what_the_issue_asks_and_draws_it(tiny: Path) -> None:
    study = json.loads((tiny / "results.json").read_text())["curiosity_introspective"]
    selection = study["selection"]
    assert selection["seeds"] == [1000] and study["reported_seeds"] == [0]
    assert set(selection["chosen"]) == {
        "alternation.from_scratch", "alternation.after_change",
        "scale_factor.eq1_fixed.curiosity_bandit", "scale_factor.error_reduction.curiosity_bandit",
    }  # fmt: skip
    for key in ("eq1_fixed.curiosity_bandit", "error_reduction.curiosity_bandit"):
        assert set(study["cells"][key]) == set(SETTINGS)
        for by_phase in study["cells"][key].values():
            for cell in by_phase.values():
                assert {"n_seeds", "n_converged", "km_median_steps",
                        "km_median_ratio_to_best_alternation", "verdict"} <= set(cell)  # fmt: skip
                assert cell["n_seeds"] == 3
                test = cell["tests"]["vs_best_alternation"]
                assert {"p_value", "p_holm", "logrank_p"} <= set(test)
                assert "bandit_arm_probabilities" in cell
    assert set(study["moonshot"]) >= {"achieved", "closest", "closest_worst_ratio"}
    meta = json.loads((tiny / "metadata.json").read_text())
    assert meta["git_commit"] and len(meta["runs"]) == 2 + 4 + 2 + 4
    results = {"curiosity_introspective": study}
    frames = [tables.cells(results), tables.baselines(results), tables.selection(results),
              tables.versus_eq1_fixed(results), tables.bandit_arms(results)]  # fmt: skip
    assert all(markdown(frame) for frame in frames)
    assert len(tables.cells(results)) == 4
    # the bandit's arms: one row per reward × setting × phase, its percentages summing to 100
    arms = tables.bandit_arms(results)
    assert len(arms) == 2 * 2 * 2
    assert all(abs(sum(float(x) for x in row[3:]) - 100) <= 3 for row in arms.to_numpy())
    paths = plot.main(plot.PlotSettings(data_dir=tiny, output=tiny / "fig.pdf"))
    assert all(p.stat().st_size > 0 for p in paths)


COMMITTED = DATA_DIR / "curiosity_introspective" / "results.json"


@pytest.mark.skipif(not COMMITTED.exists(), reason="the study's data are not committed")
def test_the_committed_study_reports_thirty_robots_per_cell_and_a_recorded_selection() -> None:
    study = json.loads(COMMITTED.read_text())["curiosity_introspective"]
    assert not set(study["selection"]["seeds"]) & set(study["reported_seeds"])
    assert len(study["rewards"]) >= 5 and "eq1_fixed" in study["rewards"]
    for key, by_setting in study["cells"].items():
        assert set(by_setting) == set(SETTINGS), key
        for by_phase in by_setting.values():
            for cell in by_phase.values():
                assert cell["n_seeds"] >= 30
                ratio = cell["km_median_ratio_to_best_alternation"]
                assert ratio is None or (math.isfinite(ratio) and ratio > 0)
    for key, value in study["selection"]["chosen"].items():
        assert value in study["selection"]["grid"][key]
