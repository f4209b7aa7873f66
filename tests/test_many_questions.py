"""Many questions on the wheel: features, questions, truths, scores, a small run, the claims."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from experiments.common.stream import Phase
from experiments.many_questions import run as run_module
from experiments.many_questions.analysis import (
    across_seeds,
    interval,
    score,
    steps_to_within,
    window_errors,
)
from experiments.many_questions.plot import cell_text, plot
from experiments.many_questions.questions import (
    FAMILIES,
    BehaviourPolicy,
    WheelObservation,
    WheelTiles,
    build_questions,
)
from experiments.many_questions.run import SELECTION_CRITERION, run
from experiments.many_questions.settings import ManyQuestionsSettings, TileSettings
from experiments.many_questions.truths import Visits, ground_truths
from horde.horde import Horde
from horde.provenance import REPO_ROOT
from horde.robot.truth import empirical_stopping_steps
from horde.robot.wheel import STOP, make_params, steady_state


def _observation(reading: int = 500, mode: int = 0, clock: int = 7) -> WheelObservation:
    return WheelObservation(reading, 5, mode, clock, 0.0, STOP, np.array([0.9, 0.1]))


def test_wheel_tiles_code_the_reading_and_the_clock_in_staggered_tilings() -> None:
    tiles = TileSettings(
        speed_tilings=2, speed_bins=4, max_ticks=1000.0, clock_tilings=3, clock_bins=5
    )
    f = WheelTiles(tiles, mode_steps=50)

    def speed(reading: int) -> list[int]:  # within the speed tiles after STOP
        return (f.state_indices(_observation(reading=reading))[1:3] - 1).tolist()

    # tiling 0: floor(260 / 250) = 1; tiling 1 (shifted by half a tile): floor(1.54) = 1, in
    # its own block 5..9
    assert speed(260) == [1, 6]
    assert speed(400) == [1, 7]
    assert speed(-3000) == [0, 5] and speed(9000) == [4, 9]  # clipped into the edge tiles

    # the clock of mode 1 over its 50 steps in 5 bins, shifted by 0, 1/3, 2/3 of a tile:
    # 7 steps are at 0.7 bins, 40 steps at 4.0
    def clock(steps: int) -> list[int]:
        first_clock = 1 + 2 * 2 * 5 + 3 * 6  # after the bias, both speed sets and mode 0's
        return (f.state_indices(_observation(mode=1, clock=steps))[3:] - first_clock).tolist()

    assert clock(7) == [0, 6 + 1, 12 + 1]
    assert clock(40) == [4, 6 + 4, 12 + 4]


def test_wheel_tiles_cross_the_action_and_separate_the_modes_clocks() -> None:
    tiles = TileSettings(speed_tilings=2, speed_bins=4, clock_tilings=3, clock_bins=5)
    f = WheelTiles(tiles, mode_steps=50)
    assert f.block == 1 + 2 * 2 * 5 + 2 * 3 * 6 and f.n_features == 2 * f.block
    active = f.active_indices(_observation(mode=0))
    assert active.shape == (2, f.n_active) == (2, 6)
    np.testing.assert_array_equal(active[1], active[0] + f.block)
    assert active[0, 0] == 0  # the bias
    other_mode = f.active_indices(_observation(mode=1))
    np.testing.assert_array_equal(other_mode[0, :3], active[0, :3])  # the same speed tiles
    assert set(other_mode[0, 3:]).isdisjoint(active[0, 3:])  # each mode has its own clock
    assert np.all(active < f.n_features)
    after_rotate = f.active_indices(_observation(mode=0)._replace(last_action=1))
    assert set(after_rotate[0, 1:3]).isdisjoint(active[0, 1:3])  # speed tiles per last command
    np.testing.assert_array_equal(after_rotate[0, 3:], active[0, 3:])
    speed_only = WheelTiles(tiles, 50, clock=False)
    assert speed_only.n_active == 3 and speed_only.block == 21
    np.testing.assert_array_equal(speed_only.active_indices(_observation())[0], active[0, :3])
    with pytest.raises(ValueError, match="mode_steps must be a positive int"):
        WheelTiles(tiles, 0)


def test_the_default_horde_is_large_and_mostly_off_policy() -> None:
    questions, specs = build_questions(ManyQuestionsSettings())
    assert len(questions) == len(specs) >= 200
    assert sum(s.off_policy for s in specs) >= len(specs) / 2
    assert len({s.name for s in specs}) == len(specs)
    assert tuple(dict.fromkeys(s.family for s in specs)) == FAMILIES
    for q, s in zip(questions, specs, strict=True):
        assert q.name == s.name
        assert isinstance(q.policy, BehaviourPolicy) == (s.policy == "b")


def test_behaviour_questions_are_on_policy_in_the_horde() -> None:
    questions, specs = build_questions(ManyQuestionsSettings(gammas=(0.5,)))
    mine = [q for q, s in zip(questions, specs, strict=True) if s.policy in ("b", "STOP")]
    horde = Horde(WheelTiles(TileSettings(), 50), mine, alpha=0.01, lam=0.9)
    out = horde.step(_observation(), STOP, 0.9, _observation(400, clock=8))
    on = np.array([isinstance(q.policy, BehaviourPolicy) for q in mine])
    np.testing.assert_allclose(out.rho[on], 1.0)
    np.testing.assert_allclose(out.rho[~on], 1.0 / 0.9)


def test_the_error_is_rmse_over_the_phases_truth_spread_with_a_rule_for_no_spread() -> None:
    # columns: a varying truth; a constant truth 4 answered 5 (no spread: RMSE / mean |truth|);
    # a truth of 0 answered exactly; a truth of 0 answered 1 (nothing to divide by: ∞)
    truth = np.array([[1.0, 4.0, 0.0, 0.0], [3.0, 4.0, 0.0, 0.0]])
    prediction = np.array([[2.0, 5.0, 0.0, 1.0], [2.0, 5.0, 0.0, 1.0]])
    spread, size = truth.std(axis=0), np.abs(truth).mean(axis=0)
    nrmse, relative, rmse, mean_abs = window_errors(prediction, truth, spread, size)
    np.testing.assert_allclose(rmse, [1.0, 1.0, 0.0, 1.0])
    np.testing.assert_allclose(mean_abs, [2.0, 4.0, 0.0, 0.0])
    assert nrmse.tolist() == [1.0, 0.25, 0.0, np.inf]  # σ of (1, 3) is 1
    assert relative.tolist() == [0.5, 0.25, 0.0, np.inf]
    assert not np.isnan(nrmse).any()
    # a large constant offset: lenient over mean |truth| (10%), not over σ (10 = 1000%)
    offset = window_errors(np.array([[101.0], [111.0]]), np.array([[90.0], [110.0]]),
                           np.array([10.0]), np.array([100.0]))  # fmt: skip
    assert offset[0][0] == pytest.approx(np.sqrt(61.0) / 10.0)
    assert offset[1][0] == pytest.approx(np.sqrt(61.0) / 100.0)
    with pytest.raises(ValueError, match="must be \\(V, D\\)"):
        window_errors(prediction[:, :2], truth, spread, size)


def test_score_takes_the_spread_over_each_phase_and_marks_constant_truths() -> None:
    settings = ManyQuestionsSettings(
        wood_steps=200, suspended_steps=200, window_steps=100, truth_every=10,
        selection_wood_steps=100, selection_suspended_steps=100,
    )  # fmt: skip
    t = np.arange(0, 400, 10)
    phase = (t >= 200).astype(float)
    # column 0 varies on wood and is constant (2) when suspended; column 1 varies in both
    truth = np.stack([np.where(phase == 0, t % 20 / 10.0, 2.0), np.sin(t)], axis=1)
    prediction = truth + 0.1
    phases = [Phase("wood", 200), Phase("suspended", 200)]
    scores = score(t, prediction, truth, np.zeros_like(truth), phases, settings)
    assert scores.constant[:, 0].tolist() == [False, False, True, True]
    assert not scores.constant[:, 1].any()
    np.testing.assert_allclose(scores.spread[:2, 0], 0.5)  # σ of (0, 1, 0, 1, ...) on wood
    np.testing.assert_allclose(scores.nrmse[:2, 0], 0.2)
    np.testing.assert_allclose(scores.nrmse[2:, 0], 0.05)  # 0.1 / mean |2|
    np.testing.assert_allclose(scores.spread[2:, 1], np.sin(t[20:]).std())


def test_cells_print_the_error_in_percent() -> None:
    assert cell_text(0.0423) == "4.2" and cell_text(0.37) == "37" and cell_text(0.0996) == "10"
    assert cell_text(0.0, constant=True) == "exact†" and cell_text(np.inf) == "∞"


def test_steps_to_within_counts_to_the_window_from_which_it_stays_within() -> None:
    errors = np.array([[0.5, 0.05, 0.05], [0.05, 0.5, 0.05], [0.05, 0.05, 0.5]])
    steps = steps_to_within(errors, 0.1, width=100)
    assert steps.tolist() == [200.0, 300.0, np.inf]


def test_an_interval_over_seeds_is_the_mean_and_the_student_t_interval() -> None:
    values = [0.1, 0.25, 0.3, 0.35]
    out = interval(values)
    assert out["by_seed"] == values
    assert out["mean"] == pytest.approx(0.25, abs=1e-10)
    half = stats.t.ppf(0.975, 3) * np.std(values, ddof=1) / np.sqrt(4)
    assert out["ci95"] == pytest.approx([0.25 - half, 0.25 + half], abs=1e-10)
    assert interval([0.4]) == {"by_seed": [0.4], "mean": 0.4, "ci95": None}  # no spread: none
    assert interval([0.4, None]) == {"by_seed": [0.4, None], "mean": None, "ci95": None}  # ∞
    with pytest.raises(ValueError, match="at least one"):
        interval([])
    # a share's interval stays inside [0, 1]: a family of one question is 0 or 1 on each seed
    coin = [1.0, 0.0, 0.0, 1.0, 1.0]
    assert interval(coin)["ci95"][0] < 0 and interval(coin)["ci95"][1] > 1
    assert interval(coin, share=True)["ci95"] == [0.0, 1.0]
    tight = interval([0.3, 0.4, 0.5], share=True)
    assert tight["ci95"] == interval([0.3, 0.4, 0.5])["ci95"]  # inside: unchanged


def test_across_seeds_gathers_each_seeds_figures_in_the_seeds_order() -> None:
    def summary(x: float) -> dict[str, Any]:
        phase = {"fraction_within_10pct": x, "fraction_within_5pct": x / 2, "median_nrmse": 1 - x}
        return {
            "by_phase": {"wood": phase, "suspended": {**phase, "fraction_within_10pct": x / 4}},
            "fraction_within_10pct": x / 4, "fraction_within_5pct": x / 2,
            "median_nrmse": 1 - x,
            "families": {"speed|STOP": {"by_phase": {"wood": {"fraction_within_10pct": x},
                                                     "suspended": {"fraction_within_10pct": 0}}}},
        }  # fmt: skip

    out = across_seeds([summary(0.8), summary(0.4)], [3, 4])
    assert out["seeds"] == [3, 4]
    assert out["by_phase"]["wood"]["fraction_within_10pct"]["by_seed"] == [0.8, 0.4]
    assert out["by_phase"]["suspended"]["fraction_within_10pct"]["mean"] == pytest.approx(0.15)
    assert out["by_phase"]["wood"]["fraction_within_5pct"]["mean"] == pytest.approx(0.3)
    assert out["worse_phase"]["median_nrmse"]["by_seed"] == [pytest.approx(0.2), 0.6]
    # the worse phase is each summary's own overall figure (here the suspended phase's)
    assert out["worse_phase"]["fraction_within_10pct"]["by_seed"] == [0.2, 0.1]
    assert out["families"]["speed|STOP"]["wood"]["by_seed"] == [0.8, 0.4]
    with pytest.raises(ValueError, match="one summary per seed"):
        across_seeds([summary(0.8)], [3, 4])


def test_truths_match_the_simulators_stopping_time_and_exact_one_step_values() -> None:
    settings = ManyQuestionsSettings(gammas=(0.0, 0.9), level_thresholds=(7,), truth_rollouts=8)
    _, specs = build_questions(settings)
    params = make_params("wood")
    start = steady_state(params, 1)
    visits = Visits(
        t=np.array([10]), surface=["wood"], wheel_speed=start.wheel_speed,
        current=start.current, encoder_residual=np.zeros(1), reading=np.array([895]),
        level=np.array([7]), behaviour_q=np.zeros((1, 16, 2)),
        behaviour=np.array([[0.1, 0.9]]), prediction=np.zeros((1, len(specs))),
    )  # fmt: skip
    truth, se = ground_truths(visits, specs, settings)
    by_name = {s.name: d for d, s in enumerate(specs)}
    stop = empirical_stopping_steps("wood", start._replace(encoder_residual=np.zeros(1)), n_seeds=1)
    assert truth[0, by_name["time_to_stop"]] == stop.counts[0]
    assert truth[0, by_name["time_to_full_speed"]] == 1  # at full speed it has settled already
    stop_speed = truth[0, by_name["speed|STOP|γ=0"]]
    rotate_speed = truth[0, by_name["speed|ROTATE|γ=0"]]
    assert 0.6 < stop_speed < rotate_speed < 1.0
    # t = 10 is in the square wave's ROTATE half: π = task takes ROTATE
    assert truth[0, by_name["speed|task|γ=0"]] == rotate_speed
    # γ = 0 under π = b needs only the first action, whose strata are weighted exactly by b
    assert truth[0, by_name["speed|b|γ=0"]] == pytest.approx(
        0.1 * stop_speed + 0.9 * rotate_speed, rel=1e-12
    )
    assert se[0, by_name["speed|b|γ=0"]] == pytest.approx(0.0, abs=1e-12)
    assert truth[0, by_name["current|STOP|γ=0.9"]] == 0.0  # the coasting H-bridge
    # ROTATE from steady full speed stays there: Σ 0.9^k x = x / 0.1, to the rollout's tail
    assert truth[0, by_name["speed|ROTATE|γ=0.9"]] == pytest.approx(rotate_speed / 0.1, rel=2e-3)


def test_a_small_run_writes_its_data_and_reproduces(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    settings = ManyQuestionsSettings(
        wood_steps=600, suspended_steps=600, window_steps=300, truth_every=29,
        gammas=(0.0, 0.9), level_thresholds=(7,), truth_rollouts=4, out_dir=tmp_path / "a",
        selection_wood_steps=300, selection_suspended_steps=300, alpha_total_grid=(0.1, 0.3),
        n_reported_seeds=2,
    )  # fmt: skip
    streams, truths = [], []  # the master seeds of every stream and of its truths, in order

    def spy(calls: list[int], function: Any, at: int) -> Any:
        def wrapped(*args: Any) -> Any:
            calls.append(args[at])
            return function(*args)

        return wrapped

    monkeypatch.setattr(run_module, "learn", spy(streams, run_module.learn, 1))
    monkeypatch.setattr(run_module, "ground_truths", spy(truths, run_module.ground_truths, 3))
    results = run(settings)["many_questions"]
    # one selection stream, then one stream per reported seed, each with its own truths
    assert streams == truths == [1000, 0, 1]
    # the selection: on seed 1000, never reported; the chosen α wins by the recorded rule
    selection = results["selection"]
    assert results["reported_seeds"] == [0, 1] and selection["seeds"] == [1000]
    seeds = results["across_seeds"]
    assert seeds["seeds"] == [0, 1]
    for phase, v in results["by_phase"].items():  # the first seed's figures are the detail's
        for key in ("fraction_within_10pct", "fraction_within_5pct", "median_nrmse"):
            assert seeds["by_phase"][phase][key]["by_seed"][0] == v[key]
        one = seeds["by_phase"][phase]["median_nrmse"]["by_seed"]
        assert one[0] != one[1]  # two streams, not one scored twice
    assert (
        seeds["worse_phase"]["fraction_within_10pct"]["by_seed"][0]
        == (results["fraction_within_10pct"])
    )
    assert selection["grid"] == {"alpha_total": [0.1, 0.3]}
    assert "lam" in selection["fixed"] and "epsilon" in selection["fixed"]
    assert selection["criterion"] == SELECTION_CRITERION
    candidates = results["selection_scores"]["candidates"]
    best = min(candidates, key=lambda c: c["median_nrmse"])
    for c in candidates:  # the criterion is the larger of the phases' medians
        assert c["median_nrmse"] == max(c["by_seed"][0][f"{p}_median_nrmse"]
                                        for p in ("wood", "suspended"))  # fmt: skip
    assert selection["chosen"] == {"alpha_total": best["alpha_total"], "lam": 0.9}
    assert results["alpha_total"] == best["alpha_total"]
    # the figure draws from the data
    plot(tmp_path / "a", tmp_path / "figure")
    assert (tmp_path / "figure.png").stat().st_size > 0
    assert results["n_questions"] == 2 + 3 * 4 * 2
    assert set(results["families"]) == set(FAMILIES)
    for family in results["families"].values():
        assert {
            "n",
            "fraction_within_10pct",
            "fraction_within_5pct",
            "median_nrmse",
            "mean_abs_truth",
            "reconvergence_steps",
        } <= set(family)
    for name in ("questions.csv", "errors.csv", "metadata.json", "results.json"):
        assert (tmp_path / "a" / name).exists()
    again = run(ManyQuestionsSettings(**{**settings.__dict__, "out_dir": tmp_path / "b"}))[
        "many_questions"
    ]
    first = (tmp_path / "a" / "errors.csv").read_text()
    assert first == (tmp_path / "b" / "errors.csv").read_text()
    assert again["fraction_within_10pct"] == results["fraction_within_10pct"]


def test_bad_settings_are_named() -> None:
    with pytest.raises(ValueError, match="wood_steps must be a multiple of window_steps"):
        ManyQuestionsSettings(wood_steps=1000, window_steps=300)
    with pytest.raises(ValueError, match="gammas must be"):
        ManyQuestionsSettings(gammas=(1.0,))
    with pytest.raises(ValueError, match="truth_rollouts must be even and >= 4"):
        ManyQuestionsSettings(truth_rollouts=3)
    with pytest.raises(ValueError, match=r"level_thresholds must be in 1\.\.7"):
        ManyQuestionsSettings(level_thresholds=(0,))
    with pytest.raises(ValueError, match=r"seed must be in \[0, 995\] so that the 5 reported"):
        ManyQuestionsSettings(seed=996)  # its fifth stream would be selection seed 1000
    assert ManyQuestionsSettings(seed=995).reported_seeds == [995, 996, 997, 998, 999]
    with pytest.raises(ValueError, match="n_reported_seeds must be a positive int"):
        ManyQuestionsSettings(n_reported_seeds=0)
    with pytest.raises(ValueError, match="tight_tolerance must be below tolerance"):
        ManyQuestionsSettings(tight_tolerance=0.1)
    with pytest.raises(ValueError, match="alpha_total_grid must be values in"):
        ManyQuestionsSettings(alpha_total_grid=())
    with pytest.raises(ValueError, match="selection_wood_steps must be a multiple"):
        ManyQuestionsSettings(selection_wood_steps=1000)


RESULTS = REPO_ROOT / "data" / "many_questions" / "results.json"


@pytest.mark.skipif(not RESULTS.exists(), reason="run `make many_questions` first")
def test_the_reports_claims_about_many_questions_hold_in_the_data() -> None:
    """paper/sections/60_many_questions.md.j2 says these in words; they must stay true."""
    r = json.loads(RESULTS.read_text())["many_questions"]
    # "at least 200 questions, at least half of them off-policy"
    assert r["n_questions"] >= 200 and 2 * r["n_off_policy"] >= r["n_questions"]
    families = r["families"]
    assert sum(f["n"] for f in families.values()) == r["n_questions"]
    # the overall fractions are the smaller of the two phases', the median the larger
    for key in ("fraction_within_10pct", "fraction_within_5pct"):
        assert r[key] == min(v[key] for v in r["by_phase"].values())
    assert r["median_nrmse"] == max(v["median_nrmse"] for v in r["by_phase"].values())
    # "on seed 0 … N% within 10% at the end of the suspended phase": fewer than half
    assert r["fraction_within_10pct"] < 0.5
    # "the older figure puts N% within 10%": more than by NRMSE in each phase
    for v in r["by_phase"].values():
        assert v["mean_abs_truth"]["fraction_within_10pct"] > v["fraction_within_10pct"]
    # "fewer than half of the questions are back within 10% by the end of the suspended phase,
    # so the median question has not re-converged"
    assert r["reconvergence_steps"] is None
    # "under π = task and π = b only N% and M% of the level questions are within 10% at the
    # end, against K% under π = STOP"
    last = list(r["by_phase"])[-1]
    end = {name: f["by_phase"][last]["fraction_within_10pct"] for name, f in families.items()}
    assert max(end["level|task"], end["level|b"]) < 0.25 < 0.5 < end["level|STOP"]
    # "N questions have a truth without spread in both phases (the current under π = STOP,
    # answered exactly, and some 1{level ≥ k} under π = ROTATE)"
    errors = pd.read_csv(RESULTS.parent / "errors.csv")
    questions = pd.read_csv(RESULTS.parent / "questions.csv").set_index("question")
    constant = errors.groupby("question").truth_constant.all()
    trivial = questions.loc[constant[constant].index, "family"]
    assert len(trivial) == r["n_trivial"] > 0
    assert set(trivial) == {"current|STOP", "level|ROTATE"}
    assert (trivial == "current|STOP").sum() == families["current|STOP"]["n"]
    assert families["current|STOP"]["median_nrmse"] == 0
    # no NaN anywhere: every undefined NRMSE follows the rule
    assert not errors.nrmse.isna().any()
    # "on the selection stream the worst phase's median NRMSE was x, y, z, so the rule chose α":
    # the lowest, with no tie, each the larger of its two phases' medians
    candidates = r["selection_scores"]["candidates"]
    medians = [c["median_nrmse"] for c in candidates]
    assert None not in medians and len(set(medians)) == len(medians)
    for c in candidates:
        (on_seed,) = c["by_seed"]
        assert c["median_nrmse"] == max(on_seed[f"{p}_median_nrmse"] for p in r["by_phase"])
    best = min(candidates, key=lambda c: c["median_nrmse"])
    assert r["selection"]["chosen"]["alpha_total"] == best["alpha_total"] == r["alpha_total"]
    # "the two best differ by less than a percentage point; the fraction within 10% ranks the
    # three values the same way"
    ranked = sorted(candidates, key=lambda c: c["median_nrmse"])
    assert ranked[1]["median_nrmse"] - ranked[0]["median_nrmse"] < 0.01
    assert ranked == sorted(candidates, key=lambda c: -c["fraction_within_10pct"])
    # "one shorter stream": shorter than the reported run's phases
    selection_phases = r["selection_scores"]["phases"]
    assert all(selection_phases[p] < r["phases"][p] for p in r["phases"])
    # the selection's seeds are never reported
    assert all(s >= 1000 for s in r["selection"]["seeds"])
    assert not set(r["selection"]["seeds"]) & set(r["reported_seeds"])
    # the γ set the section names is the run's
    assert r["gammas"] == [0.0, 0.5, 0.8, 0.9, 0.95, 0.98]


@pytest.mark.skipif(not RESULTS.exists(), reason="run `make many_questions` first")
def test_the_reports_claims_over_the_reported_streams_hold_in_the_data() -> None:
    """The section's and the summary's figures over seeds: each seed's own stream, the mean and
    the t-interval recomputed from the seeds' values, and the sentences around them."""
    r = json.loads(RESULTS.read_text())["many_questions"]
    across = r["across_seeds"]
    # "the same horde runs on N such streams, reported master seeds 0, 1, …" (N ≥ 2: an interval)
    assert across["seeds"] == r["reported_seeds"] == list(range(len(across["seeds"])))
    assert len(across["seeds"]) >= 2
    # "the rest of this section … show the first stream, seed 0, in detail"
    for phase, v in r["by_phase"].items():
        for key in ("fraction_within_10pct", "fraction_within_5pct", "median_nrmse"):
            assert across["by_phase"][phase][key]["by_seed"][0] == v[key]
    figures = [*across["by_phase"]["wood"].values(), *across["by_phase"]["suspended"].values(),
               *across["worse_phase"].values()]  # fmt: skip
    n = len(across["seeds"])
    half = stats.t.ppf(0.975, n - 1) / np.sqrt(n)
    for f in figures:  # "a mean of X (95% t-interval a–b)", over the seeds' own values
        values = np.array(f["by_seed"], dtype=float)
        assert len(values) == n
        assert f["mean"] == pytest.approx(values.mean(), abs=1e-9)
        spread = half * values.std(ddof=1)
        assert f["ci95"] == pytest.approx(
            [values.mean() - spread, values.mean() + spread], abs=1e-9
        )
    # the streams differ: the interval has width
    assert np.std(across["by_phase"]["suspended"]["median_nrmse"]["by_seed"]) > 0
    # "meets a bar of most questions within 10% on wood": the whole interval is above one half;
    # "but not after the change, where the mean is below half" (whether the interval is too,
    # the template says from the data)
    assert across["by_phase"]["wood"]["fraction_within_10pct"]["ci95"][0] > 0.5
    assert across["by_phase"]["suspended"]["fraction_within_10pct"]["mean"] < 0.5
    # within 5% is stricter than within 10% on every seed
    for phase in across["by_phase"].values():
        five, ten = (
            phase["fraction_within_5pct"]["by_seed"],
            phase["fraction_within_10pct"]["by_seed"],
        )
        assert all(a <= b for a, b in zip(five, ten, strict=True))
    # "the misses after the change gather under the targets that follow the task" over the
    # streams too: the level questions under π = task and π = b against π = STOP
    families = across["families"]
    level = {p: families[f"level|{p}"]["suspended"] for p in ("task", "b", "STOP")}
    assert max(level["task"]["ci95"][1], level["b"]["ci95"][1]) < level["STOP"]["ci95"][0]
    # README: "on each of five streams (reported seeds 0–4)"
    words = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight"}
    readme = (REPO_ROOT / "README.md").read_text()
    assert f"on each of {words[n]} streams (reported seeds 0–{n - 1})" in readme


def test_the_discounted_sum_is_the_discounted_return_in_a_fixed_order() -> None:
    from experiments.many_questions.truths import discounted_sum

    x = np.random.default_rng(5).normal(size=(50, 3))
    for gamma in (0.0, 0.5, 0.95):
        expected = (gamma ** np.arange(50))[:, None] * x
        np.testing.assert_allclose(discounted_sum(gamma, x), expected.sum(axis=0), rtol=1e-12)
    np.testing.assert_array_equal(discounted_sum(0.0, x), x[0])
    with pytest.raises(ValueError, match=r"signal must be \(K, n\)"):
        discounted_sum(0.5, x[:, 0])
