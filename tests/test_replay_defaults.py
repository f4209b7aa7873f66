"""The replay at its default settings on real behaviour (issue 21's "Done when"): a log with only
``time_s,velocity,action,surface`` agrees within 10% on each surface; every bundled Critterbot
wheel exits 0 and each stretch agrees or says why not; the default Retrace trace does not depend
on b; ``--alpha auto`` keeps α times the largest trace at or below 1."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from horde.logs import RobotLog, read_log
from horde.logs.demon import learn_stopping_demon
from horde.logs.replay import EXIT_DIVERGED, ReplaySettings, main, replay
from horde.logs.stepsize import auto_alpha, largest_trace
from horde.provenance import REPO_ROOT

FIG1_LOG = REPO_ROOT / "data" / "fig1" / "log_robot0.csv.gz"
WHEELS = [REPO_ROOT / "data" / "critterbot" / f"wheel{w}.csv.gz" for w in range(3)]
AGREEMENT = 0.10


@pytest.fixture(scope="module")
def four_column_log(tmp_path_factory) -> Path:
    """The Fig. 1 log cut to what a robot usually records: no probabilities, no mode."""
    frame = pd.read_csv(FIG1_LOG, comment="#")
    path = tmp_path_factory.mktemp("defaults") / "four.csv.gz"
    frame[["time_s", "velocity", "action", "surface"]].to_csv(path, index=False)
    return path


def _replay_json(log: Path, out: Path, *args: str) -> tuple[int, dict]:
    status = main([str(log), "--output", str(out), *args])
    return status, (json.loads(out.read_text()) if out.exists() else {})


def test_a_four_column_log_agrees_within_10_percent_on_each_surface(
    four_column_log, tmp_path, capsys
) -> None:
    status, summary = _replay_json(four_column_log, tmp_path / "four.json")
    assert status == 0, capsys.readouterr().err
    assert summary["trace"] == "retrace" and summary["alpha"]["given"] == "auto"
    assert [p["surface"] for p in summary["stretches"]] == ["wood", "suspended"]
    for part in summary["stretches"]:
        assert part["agrees"] is True, part
        d = (part["predicted_steps"] - part["empirical_steps"]) / part["empirical_steps"]
        assert abs(d) <= AGREEMENT, part  # from the two numbers, not the flag alone


@pytest.mark.parametrize("path", WHEELS, ids=lambda p: p.name)
def test_each_critterbot_wheel_exits_0_and_each_stretch_agrees_or_says_why(
    path, tmp_path, capsys
) -> None:
    status, summary = _replay_json(path, tmp_path / "wheel.json")
    err = capsys.readouterr().err
    assert status == 0, err
    a = summary["alpha"]
    assert a["given"] == "auto" and a["value"] * a["largest_trace"] <= 1.0
    for part in summary["stretches"]:
        p, m = part["predicted_steps"], part["empirical_steps"]
        if part["agrees"]:
            assert p is not None and m and abs(p - m) <= AGREEMENT * m, part
        else:
            reason = part["disagrees_because"]
            assert reason, part
            assert f"{part['surface']}: does not agree: {reason}" in err


def test_wheel0s_divergence_at_the_fig1_step_size_is_the_trace_times_alpha(
    tmp_path, capsys
) -> None:
    # state 14 repeats 979 times in one STOP run with the wheel turning: α e = 4.9 at α = 0.005
    status, _ = _replay_json(WHEELS[0], tmp_path / "w.json", "--alpha", "0.005")
    err = capsys.readouterr().err
    assert status == EXIT_DIVERGED
    assert "grows to 979 over a STOP run" in err and "--alpha auto (here 0.001021" in err
    assert "ρ" not in err.split("likely cause")[1]  # the cause named is not ρ: b is not used


def test_the_retrace_trace_does_not_depend_on_b() -> None:
    log = read_log(WHEELS[1])
    ones = dataclasses.replace(log, behaviour_probability=np.ones(len(log)))
    kwargs = {"alpha": 0.005, "eta": 0.0, "lam": 1.0}
    estimated = learn_stopping_demon(log, **kwargs, trace="retrace")
    b_one = learn_stopping_demon(ones, **kwargs, probabilities="log", trace="retrace")
    assert estimated.probability_source == "estimate_given_previous"
    assert not np.all(estimated.behaviour_probability == 1.0)  # the two b differ
    np.testing.assert_array_equal(estimated.stop_values, b_one.stop_values)
    np.testing.assert_array_equal(estimated.delta, b_one.delta)
    # and the importance trace does depend on it: the comparison above can fail
    importance = learn_stopping_demon(log, **kwargs, trace="importance")
    assert not np.array_equal(importance.stop_values, b_one.stop_values)


def test_largest_trace_by_hand() -> None:
    # five STOP steps in state 14 with the wheel turning, then a zero reading, then two more
    s = np.array([14, 14, 14, 14, 14, 0, 14, 14])
    a = np.zeros(8, np.int64)
    gamma = np.array([0.0, 1, 1, 1, 1, 0, 1, 1])
    one = np.ones(8)
    assert largest_trace(s, a, one, gamma, 1.0) == 5.0  # 1 + 1 + 1 + 1 + 1
    assert largest_trace(s, a, one, gamma, 0.5) == 1.9375  # 1 + 1/2 + 1/4 + 1/8 + 1/16
    assert largest_trace(s, a, 2.0 * one, gamma, 1.0) == 31.0  # ρ = 2: 1 + 2 + 4 + 8 + 16
    rotate = np.array([0, 0, 1, 0, 0, 0, 0, 0])  # ROTATE cuts the STOP trace (κ = 0)
    kappa = (rotate == 0).astype(float)
    assert largest_trace(s, rotate, kappa, gamma, 1.0) == 2.0
    assert auto_alpha(979.0) == 0.001021 and auto_alpha(10.0) == 0.005
    assert auto_alpha(979.0) * 979.0 <= 1.0
    with pytest.raises(ValueError, match="lam must be in"):
        largest_trace(s, a, one, gamma, 1.5)
    with pytest.raises(ValueError, match="one shape"):
        largest_trace(s, a[:3], one, gamma, 1.0)


def test_auto_alpha_refuses_an_importance_trace_beyond_any_float() -> None:
    # 400 STOP steps at full speed with b = 0.01: ρ = 100 compounds to 100^400 = inf
    n = 401
    velocity = np.append(np.full(n - 1, 8000.0), 0.0)
    log = RobotLog(np.arange(float(n)), velocity, np.zeros(n, np.int64), np.full(n, 0.01))
    with pytest.raises(ValueError, match="no α keeps α times it ≤ 1; use --trace retrace"):
        replay(log, ReplaySettings(log=Path("x.csv"), trace="importance"))
    summary = replay(log, ReplaySettings(log=Path("x.csv")))  # retrace: κ = 1, E = 400
    assert summary["alpha"]["largest_trace"] == 400.0 and summary["alpha"]["value"] == 0.0025
