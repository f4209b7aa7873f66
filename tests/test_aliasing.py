"""The aliasing study: the exact fixed point of a bounded-trace demon, and the committed data."""

from __future__ import annotations

import json
from fractions import Fraction

import pandas as pd
import pytest

from experiments.aliasing.run import (
    DEMON_STATES,
    FOCUS_STATE,
    AliasingSettings,
    cut_trace_fixed_point,
    main,
)
from experiments.paths import REPO_ROOT
from horde.robot.encoding import ROTATE, STOP

DATA = REPO_ROOT / "data" / "aliasing"
S = FOCUS_STATE


def _stream(steps: list[tuple[int, int, int, bool]]) -> tuple[list, list, list, list]:
    return tuple(list(column) for column in zip(*steps, strict=True))  # type: ignore[return-value]


def test_a_cut_trace_after_each_exploratory_stop_counts_one_over_one_minus_p_stay() -> None:
    # three STOPs that stay (each followed by a ROTATE, which cuts the trace) and one that
    # stops the wheel: Q = 1 + (3/4) Q, so Q = 4 = 1 / (1 − P(stay)), though every true answer is 1
    stay = [(S, STOP, S, True), (S, ROTATE, S, True)]
    steps = stay * 3 + [(S, STOP, S, False)]
    fixed = cut_trace_fixed_point(*_stream(steps), lam=1.0)
    assert fixed[S] == Fraction(4)
    assert fixed[S - 1] is None  # never visited with STOP


def test_a_run_of_stops_is_a_monte_carlo_mean_at_lambda_one_and_bootstraps_at_zero() -> None:
    # two STOPs in a row, then the reading is 0: the returns are 2 and 1
    steps = [(S, STOP, S, True), (S, STOP, S, False)]
    assert cut_trace_fixed_point(*_stream(steps), lam=1.0)[S] == Fraction(3, 2)
    # λ = 0: each STOP bootstraps from Q(S, STOP) itself: Q = (1 + Q + 1) / 2, so Q = 2
    assert cut_trace_fixed_point(*_stream(steps), lam=0.0)[S] == Fraction(2)
    # λ = ½: e = φ, then φ + ½ φ; A = 1·(1 − 1) + 1.5·1, b = 1 + 1.5
    assert cut_trace_fixed_point(*_stream(steps), lam=0.5)[S] == Fraction(5, 3)


def test_a_rare_state_without_a_finite_fixed_point_is_left_out_or_an_error() -> None:
    # the focus state's only STOP stays there: Q = 1 + Q has no solution
    other = S - 1
    steps = [(S, STOP, S, True), (S, ROTATE, S, True), (other, STOP, other, False)]
    with pytest.raises(ValueError, match="singular"):
        cut_trace_fixed_point(*_stream(steps), lam=1.0)
    steps += [(other, STOP, other, False)]
    fixed = cut_trace_fixed_point(*_stream(steps), lam=1.0, min_stop_visits=2)
    assert fixed[S] is None and fixed[other] == Fraction(1)


def test_bad_inputs_say_what_was_wrong() -> None:
    with pytest.raises(ValueError, match="equally long"):
        cut_trace_fixed_point([S], [STOP], [], [True], lam=1.0)
    with pytest.raises(ValueError, match="lam must be in"):
        cut_trace_fixed_point([S], [STOP], [S], [False], lam=1.5)
    with pytest.raises(ValueError, match="min_stop_visits"):
        cut_trace_fixed_point([S], [STOP], [S], [False], lam=1.0, min_stop_visits=0)
    with pytest.raises(ValueError, match=r"states must be in \[0, 8\)"):
        cut_trace_fixed_point([S], [STOP], [S], [False], lam=1.0, n_states=8)
    with pytest.raises(ValueError, match="steps_per_surface"):
        AliasingSettings(steps_per_surface=0)
    with pytest.raises(ValueError, match="epsilon"):
        AliasingSettings(epsilon=0.0)


def test_a_tiny_study_writes_its_data(tmp_path) -> None:  # type: ignore[no-untyped-def]
    settings = AliasingSettings(steps_per_surface=3000, record_every=1000, out_dir=tmp_path)
    out = main(settings)
    saved = json.loads((tmp_path / "results.json").read_text())["aliasing"]
    assert saved["wood"]["steps"] == saved["suspended"]["steps"] == 3000
    assert saved == json.loads(json.dumps(out))
    for surface in ("wood", "suspended"):
        fixed = {k: saved[surface][k]["fixed_point_stop_values"] for k in DEMON_STATES}
        assert len(fixed["level_states"]) == 8 and len(fixed["seed_states"]) == 16
    trajectory = pd.read_csv(tmp_path / "trajectory.csv")
    assert list(trajectory["step"]) == [1000 * k for k in range(1, 7)]
    assert json.loads((tmp_path / "metadata.json").read_text())["seed"] == 0


def test_the_committed_study_holds_together() -> None:
    study = json.loads((DATA / "results.json").read_text())["aliasing"]
    stops = pd.read_csv(DATA / "focus_stops.csv")
    for surface in ("wood", "suspended"):
        r = study[surface]
        here = stops[stops["surface"] == surface]
        assert len(here) == r["focus_stops"]
        assert int((here["next_state"] == FOCUS_STATE).sum()) == r["focus_stop_stays"]
        assert r["p_stay"] == round(r["focus_stop_stays"] / r["focus_stops"], 4)
        for states in DEMON_STATES:
            d = r[states]
            assert d["fixed_point_over_truth"] == pytest.approx(
                d["fixed_point_focus"] / r["true_steps_focus_mean"], rel=1e-3
            )
            finite = [abs(v) for v in d["fixed_point_stop_values"] if v is not None]
            assert d["fixed_point_largest"] == max(finite)
    assert study["twice_largest_true_answer"] == 2 * study["largest_true_answer"]
    assert study["fixed_point_beyond_twice_largest_answer"] == {
        states: [
            s for s in ("wood", "suspended")
            if study[s][states]["fixed_point_largest"] > study["twice_largest_true_answer"]
        ]
        for states in DEMON_STATES
    }  # fmt: skip
