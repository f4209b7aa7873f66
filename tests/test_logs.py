"""The robot-log format: round trips, validation, hand-computed stopping times and updates."""

from __future__ import annotations

import numpy as np
import pytest

from horde.logs import (
    LogFormatError,
    RobotLog,
    empirical_stopping_times,
    estimate_behaviour_probabilities,
    learn_stopping_demon,
    read_log,
    stopping_steps,
    velocity_levels,
    write_log,
)
from horde.robot.wheel import velocity_level


def _log(**over) -> RobotLog:
    fields = {
        "time_s": np.arange(8) * 0.1,
        "velocity": np.array([0.0, 8170.0, 6610.0, 5080.0, 0.0, 0.0, 2010.0, 530.0]),
        "action": np.array([1, 0, 0, 0, 0, 1, 0, 0]),
        "behaviour_probability": np.array([0.99, 0.995, 0.995, 0.995, 0.995, 0.99, 0.5, np.nan]),
        "desired_mode": np.array([1, 0, 0, 0, 0, 1, 0, 0]),
        "surface": ("wood",) * 8,
    }
    fields.update(over)
    return RobotLog(**fields)


@pytest.mark.parametrize("name", ["log.csv", "log.csv.gz"])
def test_write_then_read_gives_back_the_same_numbers(tmp_path, name) -> None:
    log = _log(velocity=np.array([0.0, 1 / 3, 6000.000000000001, 2.5e3, 0, 0, 1e-7, 9.0]))
    path = write_log(tmp_path / name, log, extra_columns={"delta": np.arange(8) / 7})
    back = read_log(path)
    for field in ("time_s", "velocity", "action", "desired_mode"):
        np.testing.assert_array_equal(getattr(back, field), getattr(log, field))
    np.testing.assert_array_equal(back.behaviour_probability, log.behaviour_probability)
    assert back.surface == log.surface
    assert back.metadata["format"] == "horde robot log v1"


def test_minimal_log_needs_only_time_velocity_action(tmp_path) -> None:
    path = tmp_path / "min.csv"
    path.write_text(
        "# velocity_unit: counts/s\ntime_s,velocity,action\n0,0,1\n0.1,7000,0\n0.2,0,0\n"
    )
    log = read_log(path)
    assert log.desired_mode is None and log.surface is None and not log.has_probabilities
    assert log.metadata == {"velocity_unit": "counts/s"}


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("time_s,velocity\n0,0\n0.1,1\n", r"line 1: .*lacks the required column\(s\) \['action'\]"),
        (
            "time_s,velocity,action\n0,0,1\n0.1,1,2\n",
            r"line 3, column 3 'action': 2 is not an action \(0 = STOP, 1 = ROTATE\)",
        ),
        (
            "# unit: counts/s\n# robot: 0\ntime_s,velocity,action\n0,0,1\n0.1,x,1\n",
            r"line 5, column 2 'velocity': 'x' is not a number",
        ),
        (
            "time_s,velocity,action\n0,0,1\n0,1,1\n",
            r"line 3, column 1 'time_s': time goes backwards or stands still: 0.0 after 0.0",
        ),
        (
            "time_s,velocity,action,behaviour_probability\n0,0,1,0.5\n0.1,1,1,1.5\n",
            r"line 3, column 4 'behaviour_probability': 1.5 is not a probability in \(0, 1\]",
        ),
        (
            "time_s,velocity,action,desired_mode\n0,0,1,0\n0.1,1,1,3\n",
            r"line 3, column 4 'desired_mode': 3 is not a desired mode",
        ),
        ("time_s,velocity,action\n0,0,1\n", r"line 2: a log needs at least 2 steps"),
        (
            "time_s,velocity,action\n0,0,1\n0.1,nan,1\n",
            r"line 3, column 2 'velocity': 'nan' is not finite",
        ),
        (
            "time_s,velocity,action\n0,0,1\n0.1,0,0.5\n",
            r"line 3, column 3 'action': '0.5' is not an action",
        ),
        (
            "time_s,velocity,velocity\n0,0,1\n",
            r"line 1, column 3: the column name 'velocity' is repeated",
        ),
        ("time_s,,action\n0,0,1\n", r"line 1, column 2: no column name"),
        ("# only a comment\n", r"line 2: no header after the comment lines"),
        ("time_s,velocity,action\n0,0,1\n\n0.1,0,1\n", r"line 3: blank line"),
        (
            "time_s,velocity,action\n0,0,1\n0.1,1\n",
            r"line 3, column 3 'action': 2 fields .* no value",
        ),
        ('time_s,velocity,action\n0,"0,1\n0.1,1,1\n', r"line 2: bad CSV"),
    ],
)
def test_bad_logs_fail_naming_the_file_line_and_column(tmp_path, body, match) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(LogFormatError, match=match) as info:
        read_log(path)
    assert str(info.value).startswith(f"{path}, line ")
    assert isinstance(info.value, ValueError)


def test_file_lines_count_comments_header_and_crlf(tmp_path) -> None:
    path = tmp_path / "crlf.csv"
    path.write_bytes(b"# a: 1\r\ntime_s,velocity,action\r\n0,0,1\r\n0.1,1,1\r\n0.2,1,7\r\n\r\n")
    with pytest.raises(LogFormatError, match="line 5, column 3 'action'") as info:
        read_log(path)
    assert (info.value.line, info.value.column) == (5, "3 'action'")


def test_trailing_blank_lines_and_blank_probabilities_are_fine(tmp_path) -> None:
    path = tmp_path / "ok.csv"
    path.write_text("time_s,velocity,action,behaviour_probability\n0,0,1,\n0.1,1,0,0.5\n\n\n")
    log = read_log(path)
    assert np.isnan(log.behaviour_probability[0]) and log.behaviour_probability[1] == 0.5


def test_robot_log_names_0_based_rows_in_memory() -> None:
    with pytest.raises(ValueError, match=r"row 6 \(0-based\), column 'action': 2 is not an action"):
        _log(action=np.array([1, 0, 0, 0, 0, 1, 2, 0]))


def test_gzip_problems_are_named(tmp_path) -> None:
    good = write_log(tmp_path / "good.csv.gz", _log())
    data = good.read_bytes()
    cut = tmp_path / "cut.csv.gz"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(LogFormatError, match=r"cut\.csv\.gz, line \d+: the gzip data is cut short"):
        read_log(cut)
    plain = tmp_path / "plain.csv.gz"
    plain.write_text("time_s,velocity,action\n0,0,1\n0.1,0,1\n")
    with pytest.raises(LogFormatError, match=r"plain\.csv\.gz: not a gzip file"):
        read_log(plain)


def test_missing_file_and_directory_are_named(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_log(tmp_path / "nope.csv")
    with pytest.raises(IsADirectoryError, match="is a directory"):
        read_log(tmp_path)


def test_levels_equal_the_simulator_levels_on_its_readings() -> None:
    ticks = np.array([0, 1, 99, 100, 101, 199, 200, 599, 600, 601, 817, -650])
    np.testing.assert_array_equal(velocity_levels(ticks / 0.1), velocity_level(ticks, 0.1))
    with pytest.raises(ValueError, match="edges must be 6 positive increasing"):
        velocity_levels(ticks, edges=[1.0, 2.0])
    with pytest.raises(ValueError, match="stopped_below must be in"):
        velocity_levels(ticks, stopped_below=-1.0)


def test_stopping_steps_by_hand() -> None:
    # rows 1..3 are STOP from 8170 counts/s; the reading is 0 at row 4: k = 3, 2, 1.
    # row 4 is STOP with a zero reading next (row 5): k = 1. Row 6's run meets the log's end.
    k = stopping_steps(_log())
    np.testing.assert_array_equal(k, [np.nan, 3, 2, 1, 1, np.nan, np.nan, np.nan])
    times = empirical_stopping_times(_log())
    full = times[2 * 7 + 0]  # level 7 (8170 and 6610 counts/s), mode STOP
    assert (full.every_visit_n, full.every_visit_mean) == (2, 2.5)
    assert (full.segment_start_n, full.segment_start_mean) == (1, 3.0)
    assert times[2 * 3 + 0].censored_n == 1  # row 6: 2010 counts/s, censored


def test_estimated_probabilities_are_laplace_counts() -> None:
    states = np.array([0, 0, 0, 1])
    actions = np.array([1, 1, 0, 0])
    np.testing.assert_allclose(
        estimate_behaviour_probabilities(states, actions), [3 / 5, 3 / 5, 2 / 5, 2 / 3]
    )


def test_one_demon_update_by_hand() -> None:
    # Row 0: s = 2·0 + 1 = 1, ROTATE (ρ = 0); row 1: s = 2·7 + 0 = 14, STOP, b = 0.995.
    # Update 0: θ = 0, δ = 1 + θ(s₁, STOP) − θ(1, ROTATE) = 1; e = φ(1, ROTATE): θ[16 + 1] = α.
    # Update 1: δ = 1 + θ(14, STOP) − θ(14, STOP) = 1 (next reading 6610 ≠ 0), e = φ(14, STOP)
    # (the old trace is cut by ρ₀ = 0... and by γλρ₁ e₀ with ρ₁ = 1/b: e₁ = φ₁ + λ ρ₁ e₀).
    alpha, lam = 0.5, 0.0
    result = learn_stopping_demon(_log(), alpha, 0.0, lam, probabilities="estimate")
    assert result.probability_source == "estimate"
    assert result.delta[0] == 1.0 and result.delta[1] == 1.0
    assert result.stop_values[1, 14] == alpha
    np.testing.assert_array_equal(result.rho[:2], [0.0, 1 / result.behaviour_probability[1]])
    with pytest.raises(ValueError, match="needs behaviour_probability on every row; row 7"):
        learn_stopping_demon(_log(), alpha, 0.0, lam, probabilities="log")
    with pytest.raises(ValueError, match="probabilities must be one of"):
        learn_stopping_demon(_log(), alpha, 0.0, lam, probabilities="guess")  # type: ignore[arg-type]


def test_probabilities_given_the_previous_action_by_hand() -> None:
    # contexts (s, a_{t-1}): (0, none), (0, 1), (0, 1), (0, 0); actions 1, 1, 0, 0
    states = np.zeros(4, dtype=np.int64)
    actions = np.array([1, 1, 0, 0])
    b = estimate_behaviour_probabilities(states, actions, given_previous_action=True)
    np.testing.assert_allclose(b, [2 / 3, 2 / 4, 2 / 4, 2 / 3])
