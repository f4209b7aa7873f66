"""Curiosity study: truths come from physics, convergence and censoring are counted by hand, and
the study's files are written, resumed and drawn."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from typing import get_args

import numpy as np
import pytest

from experiments.common import stats
from experiments.common.convergence import convergence_stats, convergence_step, relative_error
from experiments.common.stream import DemonSettings, Phase, WheelSettings, record_stream
from experiments.curiosity import run as runs
from experiments.curiosity import settings as cs
from experiments.curiosity import tables
from experiments.curiosity.run import main
from experiments.paths import REPO_ROOT
from experiments.report import render
from horde.robot.encoding import FIG1_STATE

SHORT = cs.RunSettings(batch_size=3, wood_steps=150, suspended_steps=150, min_hold_steps=20)


def test_reachable_states_hold_the_fig1_state_and_rest() -> None:
    wood = runs.reachable_states("wood")
    assert FIG1_STATE in wood and {0, 1} <= set(wood)
    assert set(wood) <= set(range(16)) and len(wood) % 2 == 0
    # suspended coasts through more levels than wood (25 steps to stop, not 7)
    assert set(wood) <= set(runs.reachable_states("suspended"))


def test_a_reachable_state_never_visited_counts_as_infinite_error() -> None:
    # truth NaN: the robot never STOP-visited the state, so no prediction can be judged right
    truth = np.array([[7.0, np.nan]])
    q = np.array([[[7.0, 0.0]], [[7.2, 5.0]]])  # (T = 2, B = 1, 2 states)
    rel = relative_error(q, truth[None])
    assert rel[0, 0, 0] == 0.0 and rel[1, 0, 0] == pytest.approx(0.2 / 7.0)
    assert np.all(np.isinf(rel[:, 0, 1]))
    worst = rel.max(axis=2)  # the all-states measure: never converges while a state is unseen
    np.testing.assert_array_equal(convergence_step(worst, 0.05, 1), [-1])


def test_convergence_step_by_hand() -> None:
    e = np.array(
        [
            [0.9, 0.01, 0.2, np.inf],
            [0.04, 0.01, 0.2, 0.04],
            [0.03, 0.2, 0.01, 0.03],
            [0.02, 0.01, 0.01, np.nan],
        ]
    )
    np.testing.assert_array_equal(convergence_step(e, 0.05, 1), [1, 3, 2, -1])
    np.testing.assert_array_equal(convergence_step(e, 0.05, 3), [1, -1, -1, -1])
    np.testing.assert_array_equal(convergence_step(np.zeros((4, 2)), 0.05, 4), [0, 0])
    with pytest.raises(ValueError, match=r"error must have shape \(T, B\)"):
        convergence_step(np.zeros(4), 0.05, 1)


def test_convergence_stats_count_censored_robots_and_do_not_average_them() -> None:
    s = convergence_stats([10, 20, None, 30], horizon=100)
    assert s["n_seeds"] == 4 and s["n_converged"] == 3 and s["n_censored"] == 1
    assert s["convergence_steps_mean"] == 20.0
    lo, hi = s["convergence_steps_ci95"]
    assert lo < 20 < hi and hi - 20 == pytest.approx(4.303 * 10 / np.sqrt(3), rel=1e-3)
    assert s["restricted_mean_steps"] == 40.0
    none = convergence_stats([None, None], horizon=5)
    assert none["convergence_steps_mean"] is None and none["convergence_steps_ci95"] is None
    assert stats.logrank([None, None], [None], 5)["p_value"] is None
    # every event at one step: scipy's variance is 0 and its statistic NaN; no test, no NaN
    assert stats.logrank([7, 7], [7], 5) == {"statistic": None, "p_value": None}
    fast, slow = [1, 2, 3, 4, 5, 6] * 3, [None] * 18
    assert stats.logrank(fast, slow, 100)["p_value"] < 1e-3


def test_an_interval_needs_two_robots_and_the_tables_show_it_from_three() -> None:
    one = convergence_stats([7084, None, None], horizon=30_000)
    assert one["convergence_steps_mean"] == 7084 and one["convergence_steps_ci95"] is None
    assert tables.shown_ci(one) is None
    two = convergence_stats([10, 20], horizon=100)
    assert two["convergence_steps_ci95"] is not None and tables.shown_ci(two) is None
    three = convergence_stats([10, 20, 30], horizon=100)
    assert tables.shown_ci(three) == three["convergence_steps_ci95"]
    same = convergence_stats([5, 5], horizon=100)
    assert same["convergence_steps_ci95"] == [5.0, 5.0]  # two equal values: a real zero width


def test_holm_by_hand() -> None:
    # sorted: a 0.01·3 = 0.03, c 0.03·2 = 0.06, b 0.04·1 = 0.04 → monotone: 0.06
    adjusted = stats.holm({"a": 0.01, "b": 0.04, "c": 0.03, "d": None})
    assert list(adjusted) == ["a", "b", "c", "d"]
    assert adjusted["a"] == pytest.approx(0.03)
    assert adjusted["b"] == pytest.approx(0.06) and adjusted["c"] == pytest.approx(0.06)
    assert adjusted["d"] is None
    assert stats.holm({"x": 0.9, "y": 0.8}) == {"x": 1.0, "y": 1.0}


def test_a_run_is_a_pure_function_of_settings_and_seed() -> None:
    a = runs.run(SHORT, 3)
    b = runs.run(SHORT, 3)
    assert a == b
    for phase, surface in zip(cs.PHASES, ("wood", "suspended"), strict=True):
        p = a[phase]
        assert p["surface"] == surface and p["steps"] == 150
        for measure in cs.MEASURES:
            steps = p[measure]["convergence_step"]
            assert len(steps) == 3
            assert all(s is None or 0 <= s <= 150 - 20 for s in steps)
            assert all(0 <= e <= 1 for e in p[measure]["mean_error"])
    assert len(a["task_reward"]) == 3 and all(0 <= r <= 1 for r in a["task_reward"])


def test_settings_reject_bad_values_by_name() -> None:
    with pytest.raises(ValueError, match="behaviour must be one of"):
        cs.RunSettings(behaviour="lazy")
    with pytest.raises(TypeError, match="behaviour must be a str"):
        cs.make_behaviour(3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="condition must be one of"):
        cs.RunSettings(condition="windy")
    with pytest.raises(ValueError, match="wood_steps must be a positive int; got 0"):
        cs.RunSettings(wood_steps=0)
    with pytest.raises(ValueError, match="band must be in"):
        cs.RunSettings(band=5.0)
    with pytest.raises(ValueError, match="executor must be one of"):
        cs.StudySettings(executor="cloud")


def _tiny_study(tmp_path: Path, executor: str = "serial") -> cs.StudySettings:
    return cs.StudySettings(
        run=dataclasses.replace(SHORT, wood_steps=120, suspended_steps=120),
        behaviours=("square_wave_task", "alternate_1", "alternate_50", "curiosity_q", "random"),
        noise_behaviours=("curiosity_q",),
        distractor_behaviours=("curiosity_q",),
        out_dir=tmp_path / "curiosity",
        executor=executor,
    )


def test_study_writes_results_resumes_and_renders(tmp_path: Path) -> None:
    settings = _tiny_study(tmp_path)
    path = main(settings)
    results = json.loads(path.read_text())
    entry = results["curiosity"]["square_wave_task"]
    for measure in ("fig1_state", "all_states"):
        for keys in (entry[measure], entry[measure]["from_scratch"]):
            for key in (
                "convergence_steps_mean",
                "convergence_steps_ci95",
                "n_seeds",
                "task_reward_mean",
            ):
                assert key in keys
            assert keys["n_seeds"] == 3
    assert "curiosity_q@encoder_noise" in results["curiosity"]
    assert "curiosity_q@distractors" in results["curiosity"]
    study = results["curiosity_study"]
    assert set(study["noise_tests"]) == {"curiosity_q@encoder_noise", "curiosity_q@distractors"}
    assert set(study["tests"]) == set(cs.MEASURES)
    assert all(set(study["tests"][m]) == set(cs.PHASES) for m in cs.MEASURES)
    overall = study["overall"]  # exactly one of the four plain answers
    assert sum(overall[k] for k in ("yes", "no", "undecided", "mixed")) == 1
    # the alternation is chosen on the selection seed, never a reported one
    selection = study["selection"]
    assert selection["seeds"] == [settings.selection_seed] and study["reported_seeds"] == [0]
    assert set(selection["grid"]["alternation.from_scratch"]) == {"alternate_1", "alternate_50"}
    assert study["selection_robots"] == settings.selection_batch_size
    assert "select-alternate_1" not in results["curiosity"]  # selection runs are not reported
    for phase in cs.PHASES:
        chosen = selection["chosen"][f"alternation.{phase}"]
        assert all(study["tests"][m][phase]["alternation"] == chosen for m in cs.MEASURES)
    # every test the verdicts rest on is paired and Holm-adjusted
    assert study["holm"]["family_size"] == sum(p is not None for p in study["holm"]["raw"].values())
    for by_phase in study["tests"].values():
        for t in by_phase.values():
            assert set(t["comparisons"]) == {"curiosity_q"}
            assert t["verdict"]["answer"] in {"yes", "no", "undecided"}
            for test in t["comparisons"]["curiosity_q"].values():
                assert test["wins_a"] + test["wins_b"] + test["ties"] == 3
                raw, adj = test["p_value"], test["p_holm"]
                assert (raw is None) == (adj is None) and (raw is None or adj >= raw)
            if t["all_tied"]:
                assert t["verdict"]["answer"] == "undecided"
                assert tables.verdict_words(t).startswith("undecided")
    noise = study["noise_summary"]
    assert noise["n_tests"] == sum(
        t["p_value"] is not None
        for by_phase in study["noise_tests"].values()
        for t in by_phase.values()
    )
    assert 0 <= noise["n_significant_holm"] <= noise["n_significant"] == len(noise["significant"])
    assert study["level_width_ticks_per_step"] == pytest.approx(100.0)
    metadata = json.loads((settings.out_dir / "metadata.json").read_text())
    assert metadata["git_commit"] and metadata["settings"]["seed"] == 0
    assert "metadata" not in study and study["settings"]["band"] == settings.run.band
    run_file = json.loads((settings.out_dir / "runs" / "square_wave_task-clean.json").read_text())
    assert run_file["metadata"]["settings"]["behaviour"] == "square_wave_task"
    assert "horde_version" in run_file["metadata"]
    per_seed = (settings.out_dir / "per_seed.csv").read_text().splitlines()
    assert per_seed[0].startswith("behaviour,condition,phase,surface,measure,robot,converged")
    assert len(per_seed) == 1 + 7 * 2 * 2 * 3  # runs × phases × measures × robots

    # resumable: finished runs are not redone
    mtimes = {p.name: p.stat().st_mtime_ns for p in (settings.out_dir / "runs").glob("*.json")}
    (settings.out_dir / "runs" / "random-clean.json").unlink()
    main(settings)
    for p in (settings.out_dir / "runs").glob("*.json"):
        if p.name != "random-clean.json":
            assert p.stat().st_mtime_ns == mtimes[p.name]
    assert json.loads(path.read_text())["curiosity"] == results["curiosity"]

    # the report's tables and the figure come from these files alone
    text = render(
        '{{ table("curiosity.fig1_state") }}\n{{ table("curiosity.all_states") }}\n'
        '{{ table("curiosity.noise") }}\n{{ table("curiosity.tests") }}\n'
        '{{ table("curiosity.headline") }}\n'
        "{{ curiosity.square_wave_task.fig1_state.n_seeds }}",
        results,
    )
    assert "`square_wave_task`" in text and "`curiosity_q@distractors`" in text
    assert text.rstrip().endswith("3")
    from experiments.curiosity.plot import PlotSettings
    from experiments.curiosity.plot import main as plot

    out = plot(PlotSettings(data_dir=settings.out_dir, figures_dir=tmp_path))
    assert [p.name for p in out] == [
        "curiosity_headline.pdf", "curiosity_headline.png",
        "curiosity_convergence.pdf", "curiosity_convergence.png",
    ]  # fmt: skip
    assert all(p.stat().st_size > 1000 for p in out)


def test_submitit_local_executor_gives_the_same_result(tmp_path: Path) -> None:
    pytest.importorskip("submitit")
    settings = cs.StudySettings(
        run=dataclasses.replace(SHORT, wood_steps=60, suspended_steps=60, min_hold_steps=5),
        behaviours=("alternate_1", "curiosity_q"),  # three jobs: each is a new process
        noise_behaviours=(),
        distractor_behaviours=(),
    )
    a = main(dataclasses.replace(settings, out_dir=tmp_path / "a", executor="serial"))
    b = main(dataclasses.replace(settings, out_dir=tmp_path / "b", executor="submitit-local"))
    assert json.loads(a.read_text())["curiosity"] == json.loads(b.read_text())["curiosity"]


def test_cli_help_lists_the_settings() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "experiments.curiosity", "--help"],
        capture_output=True,
        text=True,
        check=True,
        cwd=REPO_ROOT,
    ).stdout
    assert "--run.behaviour" in out and "--executor" in out and "--seed" in out
    assert out.startswith("usage: python -m experiments.curiosity")
    assert "{local,serial,submitit-local,slurm}" in out  # the allowed values, not a pointer
    assert "{clean,encoder_noise,distractors}" in out and "curiosity_bandit" in out


def test_demon_and_wheel_settings_are_shared_by_every_behaviour() -> None:
    specs = cs.StudySettings().specs()
    assert len({(s.settings.demon, s.settings.wheel) for s in specs}) == 1
    reported = [s for s in specs if not s.name.startswith(cs.SELECTION_PREFIX)]
    selection = [s for s in specs if s.name.startswith(cs.SELECTION_PREFIX)]
    assert all(s.seed == 0 for s in reported)
    assert {s.settings.behaviour for s in reported if s.settings.condition == "clean"} == set(
        get_args(cs.BehaviourName)
    )
    # the selection runs: every alternation, on a selection seed, fewer robots
    assert {s.settings.behaviour for s in selection} == {
        n for n in get_args(cs.BehaviourName) if n.startswith("alternate_")
    }
    assert all(s.seed >= 1000 and s.settings.batch_size == 10 for s in selection)
    with pytest.raises(ValueError, match="selection_seed must be >= 1000"):
        cs.StudySettings(selection_seed=5)
    assert isinstance(specs[0].settings.demon, DemonSettings)
    assert isinstance(specs[0].settings.wheel, WheelSettings)


def test_the_bandit_run_records_its_arm_choice_per_phase() -> None:
    r = runs.run(dataclasses.replace(SHORT, behaviour="curiosity_bandit"), 0)
    for phase in cs.PHASES:
        arms = r[phase]["bandit_arm_probabilities"]
        assert set(arms) == {
            "square_wave_task",
            "random",
            "alternate_1",
            "alternate_5",
            "alternate_25",
        }
        assert sum(arms.values()) == pytest.approx(1.0)


def test_pure_curiosity_does_not_depend_on_the_reward_scale() -> None:
    # Tabular Q-learning from Q = 0 on c·r has Q scaled by c and the same greedy actions; with
    # c a power of two the arithmetic is exact, so the streams are identical.
    from horde.robot.behaviours import CuriosityQLearning

    phases = [Phase("wood", 300)]
    a = record_stream(CuriosityQLearning(weight=1.0, curiosity_scale=1.0), phases, 4, 2)
    b = record_stream(CuriosityQLearning(weight=1.0, curiosity_scale=0.25), phases, 4, 2)
    np.testing.assert_array_equal(a.action, b.action)
    assert cs.RunSettings().r_c_scale == cs.RunSettings().demon.alpha
    assert cs.RunSettings(curiosity_scale=2.0).r_c_scale == 2.0
    with pytest.raises(ValueError, match="curiosity_scale must be > 0 or None"):
        cs.RunSettings(curiosity_scale=0.0)


def test_the_reference_truth_is_the_same_for_every_behaviour() -> None:
    # one fixed start set per surface: two behaviours' runs are judged against the same truth
    a = runs.run(SHORT, 3)
    b = runs.run(dataclasses.replace(SHORT, behaviour="curiosity_q"), 3)
    for phase in cs.PHASES:
        assert a[phase]["reference_truth"] == b[phase]["reference_truth"]
        assert a[phase]["fig1_truth"] != b[phase]["fig1_truth"]  # the visit truths differ
    wheel = WheelSettings()
    truth = runs.reference_truth("suspended", wheel)
    assert len(truth) == 16 and truth[14] == truth[15]  # (level 7, either mode) alike
    # level 7 is met on the way down from full speed: less than the stop from full speed (25)
    # and more than from any lower level
    assert 17 < truth[FIG1_STATE] < 25
    finite = [x for x in truth[::2] if np.isfinite(x)]
    assert finite == sorted(finite)  # faster wheels take longer to stop
    assert runs.reference_truth("wood", wheel)[FIG1_STATE] < truth[FIG1_STATE]


def _selection_run(name: str, steps: list[int | None], errors: list[float]) -> dict:
    phase = {"steps": 100, "fig1_state": {"convergence_step": steps, "mean_error": errors}}
    return {"behaviour": name, "from_scratch": phase, "after_change": phase}


def test_the_alternation_is_selected_by_the_recorded_rule() -> None:
    from experiments.curiosity.analysis import select_alternations

    chosen, scores = select_alternations(
        [
            _selection_run("alternate_5", [None, None], [0.1, 0.1]),  # never converges
            _selection_run("alternate_10", [20, 40], [0.3, 0.3]),  # restricted mean 30
            _selection_run("alternate_25", [30, 30], [0.2, 0.2]),  # 30, lower error: chosen
            _selection_run("alternate_50", [10, 50], [0.2, 0.2]),  # 30, same error, longer
        ]
    )
    assert chosen == {"from_scratch": "alternate_25", "after_change": "alternate_25"}
    assert scores["from_scratch"]["alternate_5"]["restricted_mean_steps"] == 100
    chosen, _ = select_alternations(
        [
            _selection_run("alternate_50", [10, 50], [0.2, 0.2]),
            _selection_run("alternate_25", [30, 30], [0.2, 0.2]),
        ]
    )
    assert chosen["after_change"] == "alternate_25"  # a full tie: the shorter period
    with pytest.raises(ValueError, match="at least one alternation"):
        select_alternations([])


def test_the_cell_answer_comes_from_the_paired_tests_after_holm() -> None:
    from experiments.curiosity.analysis import _verdicts

    def test(wins_a: int, wins_b: int, p: float | None) -> dict:
        return {"wins_a": wins_a, "wins_b": wins_b, "ties": 0, "p_value": p, "p_holm": p}

    def cell(*vs_alt: dict) -> dict:
        t = {
            "all_tied": False,
            "comparisons": {
                f"c{i}": {"vs_alternation": v, "vs_square_wave": test(1, 1, 1.0)}
                for i, v in enumerate(vs_alt)
            },
        }
        _verdicts(t)
        return t["verdict"]

    slower, faster, same = test(0, 20, 1e-6), test(20, 0, 1e-6), test(9, 11, 0.8)
    assert cell(slower, slower)["answer"] == "no"
    assert cell(slower, faster)["answer"] == "yes"
    assert cell(slower, same)["answer"] == "undecided"
    assert cell(test(0, 0, None))["by_behaviour"]["c0"]["alternation"] == "untested"
    # significant raw, not after Holm: no difference
    t = test(0, 12, 0.01)
    t["p_holm"] = 0.2
    assert cell(t)["by_behaviour"]["c0"]["alternation"] == "no_difference"


def test_km_words() -> None:
    assert tables.km_words({"median": None, "ci95": [None, None], "horizon": 300}) == "> 300"
    km = stats.km_median([10, 20, 30, None], 300)
    assert tables.km_words(km).startswith("20 [")
    assert tables.km_words({"median": 20.0, "ci95": [10.0, None], "horizon": 300}) == (
        "20 [10, > 300]"
    )
