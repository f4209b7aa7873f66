"""The replay on the logs a user brings (issue 21): a divergence names its cause and the option
that fixes it, a log without probabilities gets estimated ones by default and is told so, the
velocity levels are printed in the log's unit with a hint when they cannot be right."""

from __future__ import annotations

import gzip
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from horde.logs import RobotLog, read_log, write_log
from horde.logs.replay import (
    EXIT_DIVERGED,
    EXIT_INPUT,
    DivergedError,
    ReplaySettings,
    main,
    replay,
    stretches,
)
from horde.provenance import REPO_ROOT


def holding_log(cycles: int = 20, scale: float = 1.0, seed: int = 0) -> RobotLog:
    """A near-deterministic behaviour, as a real robot's: ROTATE held for 40–49 steps (speeding
    up to 7000 counts/s), then STOP held for 60–69 (slowing by 7000/60 per step); no
    probabilities, no desired mode. Velocities are divided by ``scale`` (e.g. counts per
    radian: a log in rad/s)."""
    rng = np.random.default_rng(seed)
    velocity, action = [], []
    for _ in range(cycles):
        speed = 0.0
        for _ in range(40 + int(rng.integers(0, 10))):
            velocity.append(speed)
            action.append(1)
            speed = min(7000.0, speed + 7000.0 / 8)
        for _ in range(60 + int(rng.integers(0, 10))):
            velocity.append(speed)
            action.append(0)
            speed = max(0.0, speed - 7000.0 / 60)
    n = len(velocity)
    return RobotLog(
        np.arange(n, dtype=np.float64) * 0.02,
        np.array([v / scale for v in velocity], dtype=np.float64),
        np.array(action, np.int64),
        np.full(n, np.nan),
        surface=("floor",) * n,
    )


@pytest.fixture(scope="module")
def hold_path(tmp_path_factory) -> Path:
    return write_log(tmp_path_factory.mktemp("usability") / "hold.csv", holding_log())


def test_a_divergence_names_the_behaviour_and_the_option_that_fixes_it(hold_path) -> None:
    log = holding_log()
    # the importance trace at the Fig. 1 step size: ρ = π/b multiplies it over a STOP run
    settings = ReplaySettings(
        log=hold_path, probabilities="estimate", trace="importance", alpha=0.005
    )
    with pytest.raises(DivergedError) as error:
        replay(log, settings)
    message = str(error.value)
    assert "likely cause: a near-deterministic behaviour" in message
    repeated = np.mean(log.action[1:] == log.action[:-1])
    assert f"{repeated:.0%} of the steps repeat the previous action" in message
    assert "ρ = π/b is up to " in message
    assert "--probabilities estimate_given_previous" in message
    assert "try a smaller --alpha (e.g. 0.0005)" in message  # a tenth of the α used
    # the fix it names works: the same log replays without diverging
    fixed = ReplaySettings(
        log=hold_path, probabilities="estimate_given_previous", trace="importance", alpha=0.005
    )
    assert replay(log, fixed)["probability_source"] == "estimate_given_previous"


def test_a_divergence_with_the_fix_in_place_advises_a_smaller_alpha_only(hold_path) -> None:
    settings = ReplaySettings(
        log=hold_path, probabilities="estimate_given_previous", alpha=5.0, trace="importance"
    )
    with pytest.raises(DivergedError) as error:
        replay(holding_log(), settings)
    message = str(error.value)
    assert "--probabilities" not in message and "try a smaller --alpha (e.g. 0.5)" in message


def test_a_log_without_probabilities_gets_estimated_ones_by_default_and_says_so(
    hold_path, tmp_path, capsys
) -> None:
    out = tmp_path / "hold.json"
    assert main([str(hold_path), "--output", str(out)]) == 0  # with "estimate": exit 3
    err = capsys.readouterr().err
    notes = [line for line in err.splitlines() if line.startswith("note:")]
    assert len(notes) == 2 and "--probabilities estimate_given_previous" in notes[0], err
    assert "the learning does not need it (--trace retrace)" in notes[0]
    assert notes[1].startswith("note: --alpha auto: α = 0.005 ")
    assert json.loads(out.read_text())["probability_source"] == "estimate_given_previous"
    # retrace's trace does not use b: plain counts are harmless; the importance trace diverges
    assert main([str(hold_path), "--probabilities", "estimate", "--output", str(out)]) == 0
    capsys.readouterr()
    importance = ["--trace", "importance", "--alpha", "0.005"]
    assert main(
        [str(hold_path), "--probabilities", "estimate", *importance, "--output", str(out)]
    ) == (EXIT_DIVERGED)
    assert "estimate_given_previous" in capsys.readouterr().err


def test_the_levels_are_printed_in_the_logs_unit_with_their_steps(
    hold_path, tmp_path, capsys
) -> None:
    out = tmp_path / "hold.json"
    assert main([str(hold_path), "--velocity-scale", "2", "--output", str(out)]) == 0
    printed = capsys.readouterr().out
    levels = json.loads(out.read_text())["levels"]
    assert levels["edges"] == [500.0, 1000.0, 1500.0, 2000.0, 2500.0, 3000.0]  # counts/s ÷ 2
    speed = np.abs(holding_log().velocity)
    assert levels["steps"][0] == int((speed == 0).sum())
    assert levels["steps"][7] == int((speed >= 3000).sum()) and sum(levels["steps"]) == len(speed)
    line = next(line for line in printed.splitlines() if line.startswith("levels"))
    assert f"0: ≤ 0 ({levels['steps'][0]})" in line
    assert f"2: 500–1000 ({levels['steps'][2]})" in line
    assert f"7: ≥ 3000 ({levels['steps'][7]})" in line


def test_a_rad_per_s_log_without_velocity_scale_gets_a_hint(tmp_path, capsys) -> None:
    path = write_log(tmp_path / "rad.csv", holding_log(scale=200.0))  # at most 35 rad/s
    assert main([str(path), "--output", str(tmp_path / "rad.json")]) == 0
    err = capsys.readouterr().err
    hints = [line for line in err.splitlines() if "--velocity-scale" in line]
    assert len(hints) == 1 and "the fastest reading, |velocity| = 35" in hints[0], err
    assert "below the top level's edge 6000" in hints[0]
    assert main([str(path), "--velocity-scale", "200", "--output", str(tmp_path / "r.json")]) == 0
    assert "--velocity-scale" not in capsys.readouterr().err


def test_level_edges_can_be_set_in_the_logs_unit(tmp_path, capsys) -> None:
    path = write_log(tmp_path / "rad.csv", holding_log(scale=200.0))
    edges = "5,10,15,20,25,30"
    out = tmp_path / "rad.json"
    assert main([str(path), "--level-edges", edges, "--output", str(out)]) == 0
    written = json.loads(out.read_text())
    assert written["levels"]["edges"] == [5.0, 10.0, 15.0, 20.0, 25.0, 30.0]
    assert "--velocity-scale" not in capsys.readouterr().err
    scaled = tmp_path / "scaled.json"
    assert main([str(path), "--velocity-scale", "200", "--output", str(scaled)]) == 0
    assert json.loads(scaled.read_text())["stretches"] == written["stretches"]
    for bad in ("1,2,3", "6,5,4,3,2,1", "a,b,c,d,e,f"):
        with pytest.raises(SystemExit) as exit_info:
            main([str(path), "--level-edges", bad])
        assert exit_info.value.code == 2
        assert "6 comma-separated positive increasing speeds" in capsys.readouterr().err
    with pytest.raises(ValueError, match="not both"):
        ReplaySettings(log=path, level_edges=(5, 10, 15, 20, 25, 30), velocity_scale=200.0)


def test_mode_1_on_a_log_without_desired_mode_is_warned_about(hold_path, tmp_path, capsys) -> None:
    assert main([str(hold_path), "--mode", "1", "--output", str(tmp_path / "m.json")]) == 0
    err = capsys.readouterr().err
    assert "--mode 1, but the log has no desired_mode column" in err
    assert main([str(hold_path), "--output", str(tmp_path / "m.json")]) == 0
    assert "desired_mode" not in capsys.readouterr().err


def test_help_says_what_level_7_means(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "7 = at or above the top edge (6000 counts/s by default" in text
    assert "--level-edges E1,...,E6" in text


def _critterbot_text(log: RobotLog, wheel: int) -> str:
    """``log`` as a Critterbot log's text: one placeholder row, then one step per row (10 ms),
    the log's velocity / 400 as MotorSpeed``wheel``, the others' columns zero."""
    names = ["LocalTime", "PowerSource"]
    names += [f"MotorCommand{w}" for w in range(3)] + [f"MotorSpeed{w}" for w in range(3)]
    rows = [" ".join(["1000"] + ["-1.0"] * (len(names) - 1))]
    for t in range(len(log)):
        command = [20.0 * log.action[t] if w == wheel else 0.0 for w in range(3)]
        speed = [log.velocity[t] / 400.0 if w == wheel else 0.0 for w in range(3)]
        values = [repr(float(x)) for x in command + speed]
        rows.append(" ".join([str(1010 + 10 * t), "1.0", *values]))
    return " ".join(names) + "\n" + "\n".join(rows) + "\n"


def test_a_critterbot_log_replays_through_the_critterbot_reader(tmp_path, capsys) -> None:
    from experiments.critterbot import convert
    from horde.logs import read_critterbot_log

    path = tmp_path / "robot.crtrlog.gz"
    path.write_bytes(gzip.compress(_critterbot_text(holding_log(cycles=8), 2).encode()))
    out = tmp_path / "{log}.json"
    assert main([str(path), "--wheel", "2", "--output", str(out)]) == 0, capsys.readouterr().err
    written = json.loads((tmp_path / "robot-wheel2.json").read_text())
    expected = convert(read_critterbot_log(path), 2, 400.0)  # what the experiment replays
    summary = replay(expected, ReplaySettings(log=path, wheel=2))
    assert written["stretches"] == summary["stretches"] and written["rows"] == len(expected)
    assert written["stretches"][0]["empirical_visits"] > 0
    assert main([str(path), "--wheel", "0", "--output", str(out)]) == 0  # wheel 0 never moves
    assert (
        json.loads((tmp_path / "robot-wheel0.json").read_text())["levels"]["steps"][1:] == [0] * 7
    )


@pytest.mark.parametrize(
    ("separator", "hint"),
    [
        (";", "the header looks semicolon-separated: this format separates fields by commas"),
        ("\t", "the header looks tab-separated: this format separates fields by commas"),
        (" ", "this looks like a Critterbot log: name it .crtrlog or .crtrlog.gz"),
    ],
)
def test_a_header_with_another_separator_gets_a_hint(separator, hint, tmp_path, capsys) -> None:
    names = ["LocalTime", "PowerSource"] if separator == " " else ["time_s", "velocity", "action"]
    path = tmp_path / "log.csv"
    path.write_text(separator.join(names) + "\n" + separator.join(["1"] * len(names)) + "\n")
    assert main([str(path), "--output", str(tmp_path / "o.json")]) == EXIT_INPUT
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and hint in err[0], err


@pytest.mark.parametrize("existing", [False, True])
def test_output_to_a_folder_writes_the_logs_json_in_it(existing, hold_path, tmp_path) -> None:
    folder = tmp_path / "results"
    if existing:
        folder.mkdir()
    text = str(folder) if existing else str(folder) + "/"
    assert main([str(hold_path), "--output", text]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["hold.json"]


@pytest.mark.parametrize("what", ["--help", "a replay"])
def test_output_into_a_closed_pipe_ends_without_a_traceback(what, hold_path, tmp_path) -> None:
    args = ["--help"] if what == "--help" else [str(hold_path), "--output", str(tmp_path)]
    read, write = os.pipe()
    os.close(read)  # as `| head` does once it has its lines, here before any
    done = subprocess.run(
        [sys.executable, "-m", "horde.logs.replay", *args],
        stdout=write,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    os.close(write)
    assert "Traceback" not in done.stderr and "Broken pipe" not in done.stderr, done.stderr
    assert "Exception ignored" not in done.stderr, done.stderr


def test_help_has_no_doc_markup(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    for markup in ("``", ":mod:", ":func:", ":class:", "issue"):
        assert markup not in text, markup


def test_blank_surfaces_and_comma_space_separators(tmp_path) -> None:
    rows = ["time_s, velocity, action, surface"]
    rows += [f"{0.1 * t:.1f}, {7000 if t % 4 else 0}, {t % 2}, wood" for t in range(6)]
    rows += [f"{0.1 * t:.1f}, {7000 if t % 4 else 0}, {t % 2}, " for t in range(6, 10)]
    path = tmp_path / "spaces.csv"
    path.write_text("\n".join(rows) + "\n")
    log = read_log(path)
    assert log.surface == ("wood",) * 6 + ("",) * 4
    assert stretches(log) == [("wood", 0, 6), ("(no surface)", 6, 10)]
    no_labels = RobotLog(log.time_s, log.velocity, log.action, log.behaviour_probability)
    assert stretches(no_labels) == [("log", 0, 10)]


# --- a verdict that means agreement (issue 21, point 2) -------------------------------------
def _stretch(predicted: float | None, measured: float | None, visits: int = 50) -> dict:
    return {"predicted_steps": predicted, "empirical_steps": measured, "empirical_visits": visits}


@pytest.mark.parametrize(
    ("predicted", "recent", "agrees", "because"),
    [
        (54.0, [53.0, 55.0], True, None),  # +5.9 %: within 10 %
        (56.5, [56.0, 57.0], False, r"\+10.8% from the measured time"),
        (45.0, [-3.0, 60.0], False, "below 0"),  # swings negative in the last window
        (50.0, [10.0, 900.0], False, "beyond the longest stop in the log"),
    ],
)
def test_agrees_means_within_the_agreement_and_inside_the_logs_range(
    predicted, recent, agrees, because
) -> None:
    from horde.logs.advice import agreement

    out = agreement(_stretch(predicted, 51.0), np.array(recent), 276.0, 0.10)
    assert out["agrees"] is agrees
    assert out["relative_difference"] == round((predicted - 51.0) / 51.0, 6)
    if because is None:
        assert out["disagrees_because"] is None
    else:
        assert out["disagrees_because"] is not None
        assert re.search(because, out["disagrees_because"]), out["disagrees_because"]


def test_no_measured_stop_is_not_agreement() -> None:
    from horde.logs.advice import agreement

    out = agreement(_stretch(20.0, None, visits=0), np.array([20.0]), 276.0, 0.10)
    assert out["agrees"] is False and "no measured stop" in out["disagrees_because"]
    with pytest.raises(ValueError, match="agreement must be finite and > 0"):
        ReplaySettings(log=Path("x.csv"), agreement=0.0)


@pytest.mark.parametrize("wheel", [0, 1, 2])
def test_no_bundled_wheel_says_yes_while_more_than_10pct_off(wheel, tmp_path, capsys) -> None:
    path = REPO_ROOT / "data" / "critterbot" / f"wheel{wheel}.csv.gz"
    if not path.exists():
        pytest.skip("run `make figures` first")
    out = tmp_path / "w.json"
    assert main([str(path), "--alpha", "0.0005", "--output", str(out)]) == 0
    err = capsys.readouterr().err
    for part in json.loads(out.read_text())["stretches"]:
        d = part["relative_difference"]
        assert part["agrees"] == (
            d is not None and abs(d) <= 0.10 and part["disagrees_because"] is None
        )
        if not part["agrees"]:  # the verdict's reason is printed
            assert f"{part['surface']}: does not agree: {part['disagrees_because']}" in err


@pytest.mark.parametrize("window", [50, 200])  # at 50 only the weight fails, at 200 both
def test_not_converged_names_only_the_criterion_that_failed(
    window, hold_path, tmp_path, capsys
) -> None:
    out = tmp_path / "h.json"
    main([str(hold_path), "--alpha", "0.002", "--output", str(out), "--window", str(window)])
    err = capsys.readouterr().err
    (part,) = json.loads(out.read_text())["stretches"]
    assert part["converged"] is False
    (line,) = [x for x in err.splitlines() if f"{part['surface']}: not converged" in x]
    assert ("windows' mean predictions differ" in line) == (part["relative_change"] >= 0.05)
    assert ("still weighs" in line) == (part["initial_weight"] > 0.05)


# --- point 8: a cut gzip, a late comment, Excel's separator line, an epoch clock -------------
def _steps_text(n: int, start: float = 0.0) -> str:
    rows = [f"{start + i * 0.01!r},{7000 if i % 100 < 40 else 0},{1 if i % 100 < 40 else 0}"
            for i in range(n)]  # fmt: skip
    return "time_s,velocity,action\n" + "\n".join(rows) + "\n"


def test_a_cut_gzip_names_the_lines_it_still_holds(tmp_path) -> None:
    text = _steps_text(3000).encode()
    packed = gzip.compress(text)
    path = tmp_path / "cut.csv.gz"
    path.write_bytes(packed[: len(packed) // 2])
    with pytest.raises(ValueError, match=r"cut short \(truncated file\) after (\d+) complete") as e:
        read_log(path)
    complete = int(re.search(r"after (\d+) complete", str(e.value)).group(1))  # type: ignore[union-attr]
    assert complete > 100 and text.split(b"\n")[complete - 1] in text  # lines that decompress


def test_a_comment_after_the_header_says_so(tmp_path) -> None:
    path = tmp_path / "late.csv"
    path.write_text("time_s,velocity,action\n0,1,0\n# a note\n1,2,0\n")
    with pytest.raises(ValueError, match=r"line 3: a comment line after the header"):
        read_log(path)


def test_excels_comma_separator_line_is_read_and_another_is_named(tmp_path) -> None:
    path = tmp_path / "excel.csv"
    path.write_text("sep=,\n" + _steps_text(5))
    assert len(read_log(path)) == 5
    path.write_text("sep=;\ntime_s;velocity;action\n0;1;0\n")
    with pytest.raises(ValueError, match=r"line 1: Excel's separator line 'sep=;'"):
        read_log(path)


def test_an_epoch_clock_is_plotted_from_the_logs_first_row(tmp_path) -> None:
    pytest.importorskip("matplotlib")
    path = tmp_path / "epoch.csv"
    path.write_text(_steps_text(500, start=1_734_700_000.0))
    out = tmp_path / "epoch.json"
    assert main([str(path), "--plot", "--output", str(out)]) == 0
    from horde.logs.plot import draw_trace, new_figure

    fig = new_figure()
    summary = json.loads(out.read_text())
    draw_trace(fig, out.with_suffix(".trace.csv"), summary, tmp_path / "again.png")
    axis = fig.axes[0]
    assert "time since the log's first row" in axis.get_xlabel()
    assert axis.get_xlim()[1] < 10  # seconds from the start, no +1.7e9 offset
