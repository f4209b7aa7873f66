"""The behaviour-regimes study (issue 19): its settings, its divergence guard, its bounds, its
selection rule, its aggregation and verdicts, and the committed data against its run files."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from experiments.behaviour_regimes import plot, tables
from experiments.behaviour_regimes.analysis import (
    BARS,
    aggregate,
    aggregate_ceiling,
    policy_shares,
    verdicts,
)
from experiments.behaviour_regimes.ceiling import (
    CeilingObserver,
    CeilingRunSettings,
    ceiling_one,
    least_squares,
    phase_windows,
    scored_nrmse,
)
from experiments.behaviour_regimes.study import (
    BehaviourRegimesSettings,
    GuardedObserver,
    bounds,
    choose,
    main,
)
from experiments.common.stream import Phase
from experiments.many_questions.questions import QuestionSpec, build_questions
from experiments.many_questions.run import Learner, learn
from experiments.many_questions.settings import ManyQuestionsSettings
from experiments.many_questions.truths import Visits
from experiments.paths import REPO_ROOT
from horde.sweep import load_results

DATA = REPO_ROOT / "data" / "behaviour_regimes"


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"epsilons": ()}, "epsilons must be values in"),
        ({"epsilons": (0.0,)}, "epsilons must be values in"),
        ({"learners": ("sarsa",)}, "learners must be names of"),
        ({"n_seeds": 1}, "n_seeds must be an int >= 2"),
        ({"alpha_total_grid": (1.5,)}, "alpha_total_grid must be in"),
        ({"lam": 1.5}, "lam must be in"),
        ({"eta": -0.1}, "eta must be >= 0"),
        ({"executor": "cloud"}, "executor must be one of"),
        ({"wood_steps": 1000}, "wood_steps must be a multiple of window_steps"),
        ({"ceiling_fit_every": 0}, "fit_every must be an int >= 1; got 0"),
        ({"longer_epsilon": 0.3}, "longer_epsilon must be one of epsilons"),
        ({"longer_learners": ("gq", "sarsa")}, "longer_learners must be some of learners"),
        ({"longer_learners": ()}, "longer_learners must be some of learners"),
        ({"longer_steps": 3000}, "wood_steps must be a multiple of window_steps"),
    ],
)
def test_bad_settings_are_errors_that_name_them(changes: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        BehaviourRegimesSettings(**changes)


def test_a_diverging_candidate_stops_and_answers_nan_while_the_others_go_on() -> None:
    settings = ManyQuestionsSettings(epsilon=0.2)
    observers: list[GuardedObserver] = []

    def observer(*args: Any) -> GuardedObserver:
        observers.append(GuardedObserver(*args))
        return observers[-1]

    learners = [Learner(1e6, 0.9), Learner(0.1, 0.9)]  # the first must diverge
    learned = learn(settings, 3, [Phase("wood", 300)], learners, observer_class=observer)
    [guard] = observers
    assert set(guard.diverged_at) == {0}
    n = learned.visits.prediction.shape[1] // 2
    after = learned.visits.t > guard.diverged_at[0]
    assert after.any()
    assert np.isnan(learned.visits.prediction[after, :n]).all()
    assert np.isfinite(learned.visits.prediction[:, n:]).all()


def test_the_bounds_are_the_largest_cumulant_over_one_minus_gamma_or_the_longest_time() -> None:
    specs = [
        QuestionSpec("s", "speed|STOP", "STOP", "discounted", "speed", 0.5),
        QuestionSpec("c", "current|STOP", "STOP", "discounted", "current", 0.0),
        QuestionSpec("l", "level|STOP", "STOP", "discounted", "level", 0.9, 3),
        QuestionSpec("t", "time_to_stop", "STOP", "stop"),
    ]
    zeros = np.zeros(3)
    visits = Visits(
        t=np.arange(3), surface=["wood"] * 3, wheel_speed=zeros, current=np.array([0.5, -2.0, 1.0]),
        encoder_residual=zeros, reading=np.array([100, 800, 400]), level=np.zeros(3, np.int64),
        behaviour_q=np.zeros((3, 16, 2)), behaviour=np.zeros((3, 2)), prediction=np.zeros((3, 4)),
    )  # fmt: skip
    truth = np.array([[0, 0, 0, 3.0], [0, 0, 0, 7.0], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(bounds(specs, visits, truth), [1.6, 2.0, 10.0, 7.0])
    with pytest.raises(ValueError, match="bound is not positive"):
        bounds(specs, visits, np.zeros((3, 4)))


def _candidate(
    name: str, alpha: float, median: float | None, over: float | None = 1.0,
    diverged: int | None = None,
) -> dict[str, Any]:  # fmt: skip
    return {"learner": name, "alpha_total": alpha, "median_nrmse": median, "diverged_at": diverged,
            "max_abs_prediction_over_bound": over}  # fmt: skip


def test_the_selection_takes_the_least_median_of_the_stable_values() -> None:
    chosen = choose([
        _candidate("gq", 0.03, 0.4), _candidate("gq", 0.1, 0.2),
        _candidate("gq", 0.3, 0.1, diverged=50),  # diverged: not stable
        _candidate("gq", 0.9, 0.05, over=2.5),  # past the bound: not stable
        _candidate("retrace", 0.03, None), _candidate("retrace", 0.1, 0.5, over=2.0),
        _candidate("retrace", 0.3, 0.5),
        _candidate("tb", 0.1, 0.1, over=9.0), _candidate("tb", 0.3, 0.05, over=3.0),
        _candidate("tb", 0.9, 0.01, over=None),
    ])  # fmt: skip
    # a tie goes to the grid's first; with no stable value, the least |answer| over its bound
    assert chosen == {"gq": 0.1, "retrace": 0.1, "tb": 0.3}


def _run(epsilon: float, share: float, diverged: int | None, over: float) -> dict[str, Any]:
    cell = {
        "learner": "gq", "alpha_total": 0.1, "diverged_at": diverged,
        "fraction_within_10pct": share, "by_phase": {"wood": share + 0.05, "suspended": share},
        "max_abs_prediction_over_bound": over,
        "end_nrmse": {"wood": [0.05, 0.2], "suspended": [0.05, None]},
    }  # fmt: skip
    return {"epsilon": epsilon, "candidates": [cell]}


def test_the_aggregate_counts_divergences_and_takes_the_largest_ratio_over_seeds() -> None:
    runs = [_run(0.01, 0.9, None, 1.5), _run(0.01, 1.0, 40, 3.0), _run(0.01, 0.95, None, 1.0)]
    cell = aggregate(runs, "gq", ["STOP", "b"], 0.1)
    assert cell["n_seeds"] == 3 and cell["n_diverged"] == 1
    assert cell["max_abs_theta_over_bound"] == 3.0
    assert cell["fraction_within_10pct_mean"] == pytest.approx(0.95)
    assert cell["fraction_within_10pct_ci95"][1] == 1.0  # clipped to a share's range
    assert cell["by_phase"]["wood"]["mean"] == pytest.approx(1.0)
    assert cell["fraction_within_10pct_by_policy"] == {"STOP": 1.0, "b": 0.0}


def test_a_policys_share_is_its_questions_within_10pct_in_the_worse_phase() -> None:
    end = {"wood": [0.05, 0.2, 0.01], "suspended": [0.05, 0.1, None]}
    shares = policy_shares(end, ["STOP", "STOP", "b"], 0.1)
    assert shares == {"STOP": 0.5, "b": 0.0}  # STOP: 1/2 on wood, 2/2 suspended; b: None fails
    # at the edge: an NRMSE equal to the tolerance is within
    assert policy_shares(end, ["STOP", "STOP", "b"], 0.2) == {"STOP": 1.0, "b": 0.0}


def test_the_verdict_meets_a_bar_only_with_the_share_no_divergence_and_a_bounded_answer() -> None:
    def cell(share: float, diverged: int, over: float) -> dict[str, Any]:
        return {"fraction_within_10pct_mean": share, "n_diverged": diverged,
                "max_abs_theta_over_bound": over}  # fmt: skip

    learners = {
        "gq": {"0.01": cell(0.95, 1, 1.0), "0.002": cell(0.5, 0, 1.0), "0.2": cell(0.99, 0, 1)},
        "retrace": {
            "0.01": cell(0.91, 0, 1.9),
            "0.002": cell(0.79, 0, 9.0),
            "0.2": cell(0.5, 0, 1),
        },
    }
    v = verdicts(learners)
    assert v["0.01"] == {"best": "gq", "bar": BARS["0.01"], "bar_met": False}  # it diverged
    assert v["0.002"]["best"] == "retrace" and v["0.002"]["bar_met"] is False  # 79% < 80%
    assert v["0.2"]["bar_met"] is None  # no bar at ε = 0.2
    learners["gq"]["0.01"] = cell(0.9, 0, 2.0)
    assert verdicts(learners)["0.01"]["bar_met"] is True
    learners["gq"]["0.01"] = cell(0.95, 0, 2.01)
    assert verdicts(learners)["0.01"]["bar_met"] is False


@pytest.mark.slow
def test_a_tiny_study_runs_resumes_and_draws(tmp_path: Any) -> None:
    settings = BehaviourRegimesSettings(
        epsilons=(0.05,), n_seeds=2, learners=("gq", "retrace"), alpha_total_grid=(0.1, 0.3),
        wood_steps=2500, suspended_steps=2500, selection_wood_steps=2500,
        selection_suspended_steps=2500, longer_epsilon=0.05, longer_steps=5000,
        longer_learners=("retrace",), ceiling_fit_every=3, executor="serial", out_dir=tmp_path,
    )  # fmt: skip
    first = main(settings)
    text = (tmp_path / "results.json").read_text()
    runs = {p: p.stat().st_mtime_ns for p in (tmp_path / "runs").glob("*.json")}
    # a selection, two reported streams and their ceilings, and the longer arm's two and theirs
    assert len(runs) == 1 + 2 + 2 + 2 + 2
    assert main(settings) == first
    assert {p: p.stat().st_mtime_ns for p in runs} == runs  # every run is reused, none redone
    assert (tmp_path / "results.json").read_text() == text
    r = first["behaviour_regimes"]
    assert set(r["learners"]) == {"gq", "retrace"} and r["epsilons"] == ["0.05"]
    assert r["learners"]["gq"]["0.05"]["n_seeds"] == 2
    assert r["feature_ceiling"]["epsilons"]["0.05"]["n_seeds"] == 2
    longer = r["longer_phases"]
    assert set(longer["learners"]) == {"retrace"} and longer["steps"] == 5000
    assert (
        longer["learners"]["retrace"]["alpha_total"]
        == r["learners"]["retrace"]["0.05"]["alpha_total"]
    )
    assert longer["feature_ceiling"]["n_seeds"] == 2
    plot.main(plot.PlotSettings(data_dir=tmp_path, output=tmp_path / "f.pdf"))
    assert (tmp_path / "f.png").stat().st_size > 0


@pytest.mark.skipif(not (DATA / "results.json").exists(), reason="no committed study")
def test_the_committed_results_are_the_aggregate_of_the_committed_run_files() -> None:
    committed = json.loads((DATA / "results.json").read_text())["behaviour_regimes"]
    metadata = json.loads((DATA / "metadata.json").read_text())["settings"]
    _, questions = build_questions(BehaviourRegimesSettings().questions(0.2, "reported"))
    policies = [q.policy for q in questions]
    tolerance = BehaviourRegimesSettings().questions(0.2, "reported").tolerance
    runs = load_results(sorted((DATA / "runs").glob("eps*.seed*.json")))
    assert len(runs) == len(metadata["epsilons"]) * metadata["n_seeds"]
    ceilings = load_results(sorted((DATA / "runs").glob("ceiling.eps*.seed*.json")))
    assert len(ceilings) == len(runs)
    for key, cell in committed["feature_ceiling"]["epsilons"].items():
        mine = [r for r in ceilings if f"{r['epsilon']:g}" == key]
        assert aggregate_ceiling(mine, policies, tolerance) == cell
    longer = committed["longer_phases"]
    longer_runs = load_results(sorted((DATA / "runs").glob("longer.eps*.seed*.json")))
    assert len(longer_runs) == metadata["n_seeds"]
    for name, cell in longer["learners"].items():
        assert aggregate(longer_runs, name, policies, tolerance) == cell
        assert cell["alpha_total"] == committed["learners"][name][longer["epsilon"]]["alpha_total"]
    longer_ceilings = load_results(sorted((DATA / "runs").glob("ceiling.longer.*.json")))
    assert aggregate_ceiling(longer_ceilings, policies, tolerance) == longer["feature_ceiling"]
    assert metadata["n_seeds"] >= 10  # the "at least 10 seeds"
    for name, cells in committed["learners"].items():
        for key, cell in cells.items():
            mine = [r for r in runs if f"{r['epsilon']:g}" == key]
            assert aggregate(mine, name, policies, tolerance) == cell
            assert set(cell) >= {"fraction_within_10pct_mean", "fraction_within_10pct_ci95",
                                 "n_seeds", "n_diverged", "max_abs_theta_over_bound"}  # fmt: skip
    assert committed["verdicts"] == verdicts(committed["learners"])
    assert committed["selection_seed"] not in committed["reported_seeds"]
    shares = tables.shares({"behaviour_regimes": committed})
    assert len(shares) == len(committed["learners"]) + 1  # and the features' ceiling
    assert shares["learner"].iloc[-1] == tables.CEILING_LABEL
    assert len(tables.stability({"behaviour_regimes": committed})) == len(committed["learners"])
    assert len(tables.longer({"behaviour_regimes": committed})) == len(longer["learners"]) + 1
    off_path = tables.off_path({"behaviour_regimes": committed})
    assert len(off_path) == len(committed["epsilons"]) + 1  # and the longer arm
    cells = [committed["feature_ceiling"]["epsilons"][e] for e in committed["epsilons"]]
    cells.append(longer["feature_ceiling"])
    no_path = [c["on_task_path"] is None for c in cells]
    assert (off_path["ceiling, on the task's path"] == "–").tolist() == no_path


def test_the_ceiling_fits_on_the_fitting_rows_and_scores_on_the_scored_ones() -> None:
    one_hot = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    truths = np.array([[1.0], [3.0], [5.0], [7.0]])  # the least-squares answer: 2, then 6
    spread, size = np.array([1.0]), np.array([4.0])
    theta = least_squares(one_hot, truths)
    exact = scored_nrmse(one_hot[[0, 2]], theta, np.array([[2.0], [6.0]]), spread, size)
    assert exact.tolist() == [0.0]
    off = scored_nrmse(one_hot[[0, 2]], theta, np.array([[3.0], [6.0]]), spread, size)
    assert off.tolist() == [0.707107]  # sqrt((1² + 0²) / 2) over σ = 1, to 6 digits
    halved = scored_nrmse(one_hot[[0, 2]], theta, np.array([[3.0], [6.0]]), 2 * spread, size)
    assert halved.tolist() == [0.353553]
    with pytest.raises(ValueError, match="one row per visit"):
        least_squares(one_hot, truths[:3])
    with pytest.raises(ValueError, match="one row per visit"):
        scored_nrmse(one_hot, theta, truths[:3], spread, size)


def test_the_ceiling_keeps_the_studys_visits_and_denser_ones_in_each_last_window() -> None:
    windows = phase_windows([Phase("wood", 600), Phase("suspended", 400)], 200)
    assert windows == [(400, 600), (800, 1000)]
    observer = CeilingObserver([], [], None, 29, [], windows=windows, fit_every=3)
    visits = [t for t in range(1000) if observer.is_visit(t)]
    assert [t for t in visits if t < 400] == list(range(0, 400, 29))
    assert {t for t in visits if 400 <= t < 600} == set(range(402, 600, 3)) | set(
        range(406, 600, 29)
    )
    with pytest.raises(ValueError, match="fit_every must be an int >= 1"):
        CeilingRunSettings(ManyQuestionsSettings(), 0, 50)
    with pytest.raises(ValueError, match="off_task_steps must be an int >= 1; got 0"):
        CeilingRunSettings(ManyQuestionsSettings(), 3, 0)


def test_the_ceiling_counts_the_steps_since_the_last_off_task_action() -> None:
    questions = ManyQuestionsSettings(
        wood_steps=300, suspended_steps=300, window_steps=150, truth_every=29, epsilon=0.3
    )
    phases = [Phase("wood", 300), Phase("suspended", 300)]
    steps: list[tuple[int, int, int]] = []

    class Recording(CeilingObserver):
        def on_step(self, step: Any) -> None:
            steps.append((int(step.t), int(step.action[0]), int(step.mode[0])))
            super().on_step(step)

    observers: list[Recording] = []

    def observer(*args: Any) -> Recording:
        windows = phase_windows(phases, 150)
        observers.append(Recording(*args, windows=windows, fit_every=3))
        return observers[-1]

    visits = learn(questions, 4, phases, [], observer_class=observer).visits
    off_task = [t for t, action, mode in steps if action != mode]
    # t − the last s < t with a_s ≠ m_s (the state at t is made by a_{t−1} and before)
    expected = [int(t) - max([s for s in off_task if s < t], default=-1) for t in visits.t]
    assert observers[0].since_off_task == expected
    assert 1 in expected and min(expected) == 1  # some visit follows an off-task action at once


def test_a_tiny_ceiling_scores_every_question_on_the_studys_own_visits() -> None:
    questions = ManyQuestionsSettings(
        wood_steps=300, suspended_steps=300, window_steps=150, truth_every=29, epsilon=0.05
    )
    r = ceiling_one(CeilingRunSettings(questions, 3, 20), seed=4)
    n = len(r["end_nrmse"]["wood"])
    assert n == len(r["end_nrmse"]["suspended"]) > 100
    # the scored visits are the study's: t mod 29 = 0 in the last 150 steps of each phase
    assert r["visits"]["wood"]["scored"] == len([t for t in range(150, 300) if t % 29 == 0])
    assert r["visits"]["suspended"]["scored"] == len([t for t in range(450, 600) if t % 29 == 0])
    assert r["visits"]["wood"]["fitting"] == len(
        [t for t in range(150, 300) if t % 3 == 0 and t % 29]
    )
    for phase, share in r["by_phase"].items():
        errors = np.array([np.inf if e is None else e for e in r["end_nrmse"][phase]])
        assert share == np.mean(errors <= 0.1)
    assert r["fraction_within_10pct"] == min(r["by_phase"].values())
    # the same fit scored on the task's path alone: fewer visits, its own shares
    path = r["on_task_path"]
    for phase, share in path["by_phase"].items():
        errors = np.array([np.inf if e is None else e for e in path["end_nrmse"][phase]])
        assert share == np.mean(errors <= 0.1)
        assert 0 < r["visits"][phase]["scored_off_task_path"] < r["visits"][phase]["scored"]
    assert path["end_nrmse"] != r["end_nrmse"]
    # when every scored visit follows an off-task action within the window, there is no path
    assert ceiling_one(CeilingRunSettings(questions, 3, 10**6), seed=4)["on_task_path"] is None
