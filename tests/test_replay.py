"""Replay (``python -m horde.logs.replay``): a simulated run's log reproduces the simulator-run
result, every malformed input is one line on stderr, and the command says when to doubt it."""

from __future__ import annotations

import gzip
import hashlib
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from experiments.common.simulated_log import record_to_log
from experiments.common.stream import DemonSettings, Phase, record_stream
from experiments.critterbot import CritterbotSettings, convert
from horde.logs import (
    ReplayResult,
    RobotLog,
    empirical_stopping_times,
    learn_stopping_demon,
    read_log,
    stopping_steps,
    write_log,
)
from horde.logs.replay import (
    EXIT_DIVERGED,
    EXIT_INPUT,
    DivergedError,
    ReplaySettings,
    _replay,
    check_divergence,
    main,
    parse_args,
    replay,
    run,
    stretches,
    suggested_alpha,
)
from horde.robot.behaviours import TaskQLearning
from horde.robot.truth import empirical_stopping_steps
from horde.robot.wheel import WheelState

DEMON = DemonSettings(alpha=0.05, eta=0.0, lam=1.0)


@pytest.fixture(scope="module")
def stream():
    phases = [Phase("wood", 800), Phase("suspended", 800)]
    return record_stream(TaskQLearning(epsilon=0.05), phases, batch_size=2, seed=3, demon=DEMON)


@pytest.fixture(scope="module")
def log_path(stream, tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "sim.csv"
    return write_log(path, record_to_log(stream, 1))


def test_replay_reproduces_the_simulated_demon_step_by_step(stream, log_path) -> None:
    settings = ReplaySettings(log=log_path, alpha=DEMON.alpha, eta=DEMON.eta, lam=DEMON.lam)
    result = learn_stopping_demon(read_log(log_path), DEMON.alpha, DEMON.eta, DEMON.lam)
    assert result.probability_source == "log"
    np.testing.assert_array_equal(result.stop_values, stream.stop_values[:-1, 1])
    np.testing.assert_array_equal(result.delta, stream.delta[:-1, 1])
    np.testing.assert_array_equal(result.rho, stream.rho[:-1, 1])
    summary = replay(read_log(log_path), settings)
    assert [p["surface"] for p in summary["stretches"]] == ["wood", "suspended"]


def test_log_stopping_times_equal_the_simulators_measurement(stream, log_path) -> None:
    log = read_log(log_path)
    k = stopping_steps(log)
    rows = np.flatnonzero(~np.isnan(k))
    assert rows.size > 20
    starts = [stream.before(int(t)) for t in rows]
    for t, s in zip(rows, starts, strict=True):
        surface = stream.surface[t]
        one = WheelState(s.wheel_speed[1:2], s.current[1:2], s.encoder_residual[1:2])
        measured = empirical_stopping_steps(surface, one, n_seeds=1)
        if stream.surface[min(t + int(k[t]), len(log) - 1)] == surface:  # no switch mid-stop
            assert measured.counts[0] == k[t], f"row {t} on {surface}"


def test_the_command_prints_and_writes_both_numbers(log_path, tmp_path, capsys) -> None:
    out = tmp_path / "summary.json"
    args = [str(log_path), "--alpha", "0.05", "--output", str(out)]
    written = run(parse_args(args))
    printed = capsys.readouterr().out
    assert "wood" in printed and "suspended" in printed and "predicted steps" in printed
    assert json.loads(out.read_text()) == written
    assert written["metadata"]["settings"]["alpha"] == 0.05
    assert "git_commit" in written["metadata"]
    suspended = written["stretches"][1]
    assert suspended["empirical_steps"] > written["stretches"][0]["empirical_steps"]
    assert written["log"]["sha256"] == hashlib.sha256(log_path.read_bytes()).hexdigest()
    # units: seconds are steps at the log's 0.1 s step
    assert written["step_s"] == 0.1
    assert suspended["predicted_s"] == pytest.approx(suspended["predicted_steps"] * 0.1, abs=1e-3)
    assert f"{suspended['predicted_steps']:.2f} ({suspended['predicted_s']:.3g} s)" in printed


def test_default_output_is_under_the_current_directory(log_path, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main([str(log_path), "--alpha", "0.05"]) == 0
    assert (tmp_path / "horde-replay" / "sim.json").is_file()


def test_help_lists_values_one_default_and_python_m(capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert "usage: python -m horde.logs.replay" in text
    assert "{auto,log,estimate,estimate_given_previous}" in text
    assert "{0,1,2,3,4,5,6,7}" in text and "{0,1}" in text
    assert "{retrace,importance}" in text
    options = text[text.index("--alpha {auto,ALPHA}  ") :]  # the options' help, after usage
    assert "--plot, --no-plot" in options and "horde[plot]" in options
    output_help = options[options.index("--output") : options.index("--plot")]
    assert output_help.count("default") == 1, output_help


def test_bad_settings(tmp_path) -> None:
    with pytest.raises(ValueError, match="probabilities must be one of"):
        ReplaySettings(log=tmp_path / "x.csv", probabilities="counts")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="velocity_scale must be finite and > 0"):
        ReplaySettings(log=tmp_path / "x.csv", velocity_scale=0.0)
    with pytest.raises(ValueError, match=r"level must be an int in 0\.\.7"):
        ReplaySettings(log=tmp_path / "x.csv", level=8)
    with pytest.raises(ValueError, match="alpha must be 'auto' or > 0"):
        ReplaySettings(log=tmp_path / "x.csv", alpha=0.0)


GOOD = "time_s,velocity,action\n0,0,1\n0.1,7000,0\n0.2,0,0\n"
MALFORMED = {
    "empty": ("log.csv", b"", r"log\.csv, line 1: the file is empty"),
    "header_only": (
        "log.csv",
        b"time_s,velocity,action\n",
        r"log\.csv, line 1: the header names the columns but no step follows",
    ),
    "extra_field": (
        "log.csv",
        b"# robot: 0\ntime_s,velocity,action\n0,0,1\n0.1,7000,0,9\n",
        r"log\.csv, line 4, column 4: 4 fields where the header \(line 2\) names 3 columns",
    ),
    "bad_value": (
        "log.csv",
        b"time_s,velocity,action\n0,0,1\n0.1,fast,0\n",
        r"log\.csv, line 3, column 2 'velocity': 'fast' is not a number",
    ),
    "blank_value": (
        "log.csv",
        b"time_s,velocity,action\n0,0,1\n,7000,0\n",
        r"log\.csv, line 3, column 1 'time_s': blank value; expected a number",
    ),
    "time_backwards": (
        "log.csv",
        b"# a comment\n# another\ntime_s,velocity,action\n0.5,0,1\n0.1,7000,0\n",
        r"log\.csv, line 5, column 1 'time_s': time goes backwards",
    ),
    "action_2": (
        "log.csv",
        b"time_s,velocity,action\n0,0,1\n0.1,7000,2\n",
        r"log\.csv, line 3, column 3 'action': 2 is not an action \(0 = STOP, 1 = ROTATE\)",
    ),
    "truncated_gz": (
        "log.csv.gz",
        gzip.compress(
            (
                "time_s,velocity,action\n" + "".join(f"{i},{i * 7.3},1\n" for i in range(2000))
            ).encode(),
            mtime=0,
        )[:3000],
        r"log\.csv\.gz, line \d+: the gzip data is cut short \(truncated file\)",
    ),
    "not_gzip": ("log.csv.gz", GOOD.encode(), r"log\.csv\.gz: not a gzip file"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_each_malformed_log_is_one_line_on_stderr(case, tmp_path, capsys) -> None:
    name, content, message = MALFORMED[case]
    path = tmp_path / name
    path.write_bytes(content)
    out = tmp_path / "out" / "summary.json"
    assert main([str(path), "--output", str(out)]) == EXIT_INPUT
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"python -m horde.logs.replay: error: {path}")
    assert re.search(message, lines[0]), lines[0]
    assert captured.out == ""
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_a_directory_is_one_line_on_stderr(tmp_path, capsys) -> None:
    out = tmp_path / "out" / "summary.json"
    assert main([str(tmp_path), "--output", str(out)]) == EXIT_INPUT
    err = capsys.readouterr().err.splitlines()
    assert err == [f"python -m horde.logs.replay: error: {tmp_path} is a directory, not a log file"]
    assert not out.parent.exists()


def test_a_missing_path_is_one_line_on_stderr(tmp_path, capsys) -> None:
    missing = tmp_path / "nope.csv"
    assert main([str(missing), "--output", str(tmp_path / "out.json")]) == EXIT_INPUT
    err = capsys.readouterr().err.splitlines()
    assert err == [f"python -m horde.logs.replay: error: log {missing} does not exist"]
    assert not (tmp_path / "out.json").exists()


def test_the_real_command_prints_no_traceback(tmp_path) -> None:
    path = tmp_path / "bad.csv"
    path.write_text("time_s,velocity,action\n0,0,1\n0.1,7000,2\n")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "horde.logs.replay",
            str(path),
            "--output",
            str(tmp_path / "o.json"),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert done.returncode == EXIT_INPUT
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    assert f"{path}, line 3, column 3 'action'" in done.stderr


def test_divergence_is_an_error_and_writes_nothing(log_path, tmp_path, capsys) -> None:
    out = tmp_path / "out" / "summary.json"
    assert main([str(log_path), "--alpha", "5", "--output", str(out)]) == EXIT_DIVERGED
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "the demon diverged" in err[0], err
    assert not out.parent.exists()
    with pytest.raises(DivergedError, match="try a smaller --alpha"):
        replay(read_log(log_path), ReplaySettings(log=log_path, alpha=5.0))


def test_unconverged_and_short_logs_are_warned_about(log_path, tmp_path, capsys) -> None:
    out = tmp_path / "summary.json"
    args = [str(log_path), "--alpha", "0.0005", "--window", "200", "--min-visits", "10000"]
    assert main([*args, "--output", str(out)]) == 0
    written = json.loads(out.read_text())
    err = capsys.readouterr().err
    for part in written["stretches"]:
        assert part["too_few_visits"] and part["suggested_alpha"] is not None
        assert f"{part['surface']}: only {part['stop_visits']} STOP step(s)" in err
        assert f"suggested --alpha {part['suggested_alpha']:g}" in err
    wood = written["stretches"][0]
    assert wood["converged"] is False and "wood: not converged" in err
    assert wood["initial_weight"] == pytest.approx((1 - 0.0005) ** wood["stop_visits"], 1e-5)


def test_convergence_criterion_by_hand(log_path, tmp_path) -> None:
    settings = ReplaySettings(log=log_path, alpha=0.05, window=100, output=tmp_path / "s.json")
    summary = replay(read_log(log_path), settings)
    result = learn_stopping_demon(read_log(log_path), 0.05, 0.0, 1.0, trace="retrace")
    for part in summary["stretches"]:
        end = part["rows"][1]
        last = min(end, len(result.stop_values))
        q = result.stop_values[:, 14]
        recent, before = q[last - 100 : last].mean(), q[last - 200 : last - 100].mean()
        change = abs(recent - before) / max(abs(recent), 1.0)
        assert part["relative_change"] == pytest.approx(change, abs=1e-6)
        weight = 0.95 ** part["stop_visits"]  # (1 − α)^n
        assert part["initial_weight"] == pytest.approx(weight, abs=1e-6)
        assert part["converged"] == (change < 0.05 and weight <= 0.05)


def test_suggested_alpha_rule() -> None:
    assert suggested_alpha(0.005, 10, 3) == 0.2589  # 1 − 0.05^(1/10) = 0.258866, rounded up
    assert suggested_alpha(0.005, 10, 100) == pytest.approx(0.01)  # capped at 1/L
    assert suggested_alpha(0.0001, 10, 3000) == 0.0003333  # 1/3000, rounded down
    assert suggested_alpha(0.5, 10, 1) is None  # (1 − α)^n ≈ 0.001 ≤ 0.05: long enough
    assert suggested_alpha(0.005, 0, 0) is None
    assert suggested_alpha(0.01, 10, 300) is None  # the cap 1/300 is below α: no α helps


def test_the_suggested_alpha_is_never_the_one_used_and_meets_its_criterion() -> None:
    # n = 191: 1 − 0.05^(1/191) = 0.0155621; rounded down to 0.015562 it was suggested after
    # --alpha 0.015562 itself, whose (1 − α)^191 = 0.0500010 > 0.05
    suggestion = suggested_alpha(0.015562, 191, 10)
    assert suggestion is not None and suggestion != 0.015562
    assert (1 - suggestion) ** 191 <= 0.05
    for n in range(1, 3000, 7):
        for alpha in (1e-4, 0.003, 0.015562, 0.2):
            s = suggested_alpha(alpha, n, 1)
            if s is not None:
                assert s > alpha and (1 - s) ** n <= 0.05, (alpha, n, s)
                assert suggested_alpha(s, n, 1) is None  # following it ends the advice


def test_plot_draws_the_trace_it_writes(log_path, tmp_path) -> None:
    out = tmp_path / "summary.json"
    assert main([str(log_path), "--alpha", "0.05", "--plot", "--output", str(out)]) == 0
    png, trace_path = tmp_path / "summary.png", tmp_path / "summary.trace.csv"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    trace = pd.read_csv(trace_path)
    log = read_log(log_path)
    assert len(trace) == len(log)
    result = learn_stopping_demon(log, 0.05, 0.0, 1.0, trace="retrace")  # the replay's default
    np.testing.assert_allclose(trace["predicted_steps"][:-1], result.stop_values[:, 14])
    k = stopping_steps(log)
    visits = trace["measured_steps"].notna().to_numpy()
    np.testing.assert_array_equal(trace["measured_steps"][visits], k[visits])


def test_stretches_split_on_surface_labels(stream) -> None:
    log = record_to_log(stream, 0)
    assert stretches(log) == [("wood", 0, 800), ("suspended", 800, 1600)]
    with pytest.raises(ValueError, match=r"robot must be an int in 0\.\.1"):
        record_to_log(stream, 2)


def test_a_critterbot_wheel_converts_to_the_log_format(tmp_path) -> None:
    frame = pd.DataFrame(
        {
            "LocalTime": [1000, 1010, 1020, 1031, 1040],
            "PowerSource": [-1.0, 1.0, 1.0, 1.0, 1.0],
            "MotorCommand2": [-1.0, 20.0, 0.0, 0.0, -20.0],
            "MotorSpeed2": [-1.0, 17.0, 9.0, 0.0, -3.0],
        }
    )
    log = convert(frame, 2, 400.0)
    np.testing.assert_allclose(log.time_s, [0.0, 0.01, 0.021, 0.03])
    np.testing.assert_array_equal(log.velocity, [6800.0, 3600.0, 0.0, -1200.0])
    np.testing.assert_array_equal(log.action, [1, 0, 0, 1])
    assert not log.has_probabilities and log.desired_mode is None
    # row 1's STOP is followed by a zero reading; row 2's by a ROTATE before any: censored
    np.testing.assert_array_equal(stopping_steps(log), [np.nan, 1.0, np.nan, np.nan])
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['MotorCommand0'"):
        convert(frame, 0, 400.0)
    with pytest.raises(ValueError, match="wheels must be a non-empty subset"):
        CritterbotSettings(wheels=(3,))


def test_divergence_bound_is_the_logs_length() -> None:
    def result(q: float) -> ReplayResult:
        values = np.zeros((9, 16))
        values[4, 14] = q
        return ReplayResult(
            np.zeros(10, np.int64), values, np.zeros(9), np.zeros(9), np.ones(9), "log"
        )

    check_divergence(result(10.0), 10)  # a stop as long as the log: possible
    check_divergence(result(-10.0), 10)
    for q in (10.5, -10.5, np.inf, np.nan):
        with pytest.raises(DivergedError, match=r"Q\(state 14, STOP\) = .* after update 4"):
            check_divergence(result(q), 10)


def test_a_prediction_beyond_the_logs_length_stops_the_replay() -> None:
    # never stopping under STOP, b = 0.01 (ρ = 100): Q(12, STOP) = α ρ = 51 after one update,
    # finite but beyond any stop a 4-step log can show
    log = RobotLog(np.arange(4.0), np.full(4, 5000.0), np.zeros(4, np.int64), np.full(4, 0.01))
    with pytest.raises(DivergedError, match=r"Q\(state 12, STOP\) = 51 after update 1"):
        replay(log, ReplaySettings(log=Path("never-stops.csv"), alpha=0.5, trace="importance"))


def test_the_summary_holds_the_last_windows_mean_and_every_states_numbers(log_path) -> None:
    log = read_log(log_path)
    summary = replay(log, ReplaySettings(log=log_path, alpha=0.05, window=100))
    result = learn_stopping_demon(log, 0.05, 0.0, 1.0, trace="retrace")
    q = result.stop_values[:, 14]
    for part in summary["stretches"]:
        last = min(part["rows"][1], len(q))
        assert part["predicted_steps"] == round(float(q[last - 100 : last].mean()), 4)
    whole = empirical_stopping_times(log)
    assert [row["state"] for row in summary["states"]] == list(range(16))
    for row in summary["states"]:
        s = row["state"]
        assert (row["level"], row["mode"]) == (s // 2, s % 2)
        assert row["final_prediction"] == round(float(result.stop_values[-1, s]), 4)
        assert row["visits"] == whole[s].every_visit_n


def test_a_failed_write_leaves_no_partial_outputs(log_path, tmp_path, capsys) -> None:
    out = tmp_path / "summary.json"
    (out / "sim.json").mkdir(parents=True)  # an existing folder holds <log>.json: here a folder
    assert main([str(log_path), "--alpha", "0.05", "--plot", "--output", str(out)]) == EXIT_INPUT
    assert len(capsys.readouterr().err.splitlines()) == 1
    assert sorted(p.name for p in out.iterdir()) == ["sim.json"]  # no trace, no PNG


def test_the_final_prediction_is_the_value_after_the_last_update() -> None:
    # two STOP steps at full speed (s = 14), b = 1, then a zero reading; α = 0.5, λ = η = 0:
    # θ(14, STOP) = 0.5 after update 0 (γ = 1, δ = 1) and 0.75 after update 1 (γ = 0, δ = 0.5)
    velocity = np.array([8000.0, 8000.0, 0.0])
    log = RobotLog(np.arange(3.0), velocity, np.zeros(3, np.int64), np.ones(3))
    settings = ReplaySettings(log=Path("two-stops.csv"), alpha=0.5, lam=0.0, window=1)
    summary, make_trace, _ = _replay(log, settings)
    trace = make_trace()
    assert summary["states"][14]["final_prediction"] == 0.75
    assert summary["stretches"][0]["predicted_steps"] == 0.75  # the mean of the last 1 step
    np.testing.assert_array_equal(trace["predicted_steps"], [0.5, 0.75, np.nan])


def test_plot_without_matplotlib_is_one_line_naming_the_extra(
    log_path, tmp_path, capsys, monkeypatch
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)  # import fails: not installed
    out = tmp_path / "out" / "summary.json"
    assert main([str(log_path), "--plot", "--output", str(out)]) == EXIT_INPUT
    assert capsys.readouterr().err.splitlines() == [
        "python -m horde.logs.replay: error: --plot draws with matplotlib, which is not "
        "installed: pip install 'horde[plot]'"
    ]
    assert not out.parent.exists()
