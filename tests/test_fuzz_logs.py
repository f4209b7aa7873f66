"""Fuzzing both log readers: any file either parses or raises a ValueError naming file and line.

Random files (CSV-like text and raw bytes) and valid logs with random mutations (a byte
changed, a range cut out or repeated, text inserted, the file cut short, compressed bytes
damaged) go through :func:`horde.logs.read_log` and
:func:`horde.logs.critterbot.read_critterbot_log`. The only exception allowed is
:class:`horde.logs.LogFormatError` (a ``ValueError``) whose message starts with the file and,
for any file with content, names a line of it. A value broken on a known line is named there.
"""

from __future__ import annotations

import gzip
import tempfile
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from horde.logs import LogFormatError, RobotLog, read_log
from horde.logs.critterbot import read_critterbot_log

FUZZ = settings(
    max_examples=120,
    deadline=None,
    derandomize=True,  # the same examples on every run: CI reproduces what a developer saw
    suppress_health_check=[HealthCheck.too_slow],
)

CSV_WORDS = ["time_s", "velocity", "action", "behaviour_probability", "desired_mode", "surface"]
CSV_ALPHABET = st.sampled_from([*"0123456789.-+e,#\n\r \"'x:nai", *CSV_WORDS])
CRTR_ALPHABET = st.sampled_from([*"0123456789.-+e \n\tx", "LocalTime", "PowerSource", "-1.0"])


@contextmanager
def _file(name: str, content: bytes) -> Iterator[Path]:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / name
        path.write_bytes(content)
        yield path


def _parses_or_names_file_and_line(read: Callable[[Path], Any], name: str, data: bytes) -> None:
    with _file(name, data) as path:
        try:
            read(path)
        except LogFormatError as error:
            assert str(error).startswith(str(path)), str(error)
            if error.line is None:  # only a .gz that is not gzip has no line
                assert path.suffix == ".gz" and "not a gzip file" in str(error), str(error)
            else:
                assert f"{path}, line {error.line}" in str(error)
                n_lines = _text(path).count(b"\n") + 1
                assert 1 <= error.line <= n_lines + 1, (error.line, n_lines, str(error))


def _text(path: Path) -> bytes:
    data = path.read_bytes()
    if path.suffix == ".gz":
        try:
            return gzip.decompress(data)
        except (OSError, EOFError, ValueError, zlib.error):
            return b"\n" * (10**6)  # damaged: any line number is allowed
    return data


def _valid_csv(n: int, with_optional: bool) -> bytes:
    rng = np.random.default_rng(n)
    action = rng.integers(0, 2, n)
    lines = ["# format: horde robot log v1", "# robot: 0"]
    header = "time_s,velocity,action" + (
        ",behaviour_probability,desired_mode,surface" * with_optional
    )
    lines.append(header)
    for t in range(n):
        row = f"{t * 0.1!r},{float(rng.normal(3000, 2000))!r},{action[t]}"
        if with_optional:
            row += f",{0.5 if t % 3 else ''},{t // 5 % 2},{'wood' if t < n // 2 else 'ice'}"
        lines.append(row)
    return ("\n".join(lines) + "\n").encode()


def _valid_crtr(n: int) -> bytes:
    rng = np.random.default_rng(n)
    lines = ["LocalTime PowerSource MotorCommand0 MotorSpeed0", "1000 -1.0 -1.0 -1.0"]
    for t in range(n):
        lines.append(
            f"{1010 + 10 * t} 1.0 {rng.choice([-20.0, 0.0, 20.0])} {rng.integers(-35, 36)}.0"
        )
    return ("\n".join(lines) + "\n").encode()


@st.composite
def mutated(draw: st.DrawFn, original: bytes) -> bytes:
    data = bytearray(original)
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["byte", "cut", "repeat", "insert", "truncate"]))
        if not data:
            break
        i = draw(st.integers(0, len(data) - 1))
        j = draw(st.integers(i, min(len(data), i + 40)))
        if kind == "byte":
            data[i] = draw(st.integers(0, 255))
        elif kind == "cut":
            del data[i:j]
        elif kind == "repeat":
            data[i:i] = data[i:j]
        elif kind == "insert":
            data[i:i] = (
                draw(st.binary(max_size=12))
                if draw(st.booleans())
                else draw(st.text(alphabet="0123456789,.- \n#xe", max_size=12)).encode()
            )
        else:
            del data[i:]
    return bytes(data)


@FUZZ
@given(st.lists(CSV_ALPHABET, max_size=80).map("".join))
def test_read_log_on_random_text(text: str) -> None:
    _parses_or_names_file_and_line(read_log, "random.csv", text.encode())


@FUZZ
@given(st.binary(max_size=200))
def test_read_log_on_random_bytes(data: bytes) -> None:
    _parses_or_names_file_and_line(read_log, "random.csv", data)


@FUZZ
@given(st.integers(2, 12), st.booleans(), st.data())
def test_read_log_on_mutated_logs(n: int, with_optional: bool, data: st.DataObject) -> None:
    content = data.draw(mutated(_valid_csv(n, with_optional)))
    _parses_or_names_file_and_line(read_log, "mutated.csv", content)


@FUZZ
@given(st.integers(2, 12), st.data())
def test_read_log_on_mutated_gzip(n: int, data: st.DataObject) -> None:
    packed = gzip.compress(_valid_csv(n, True), mtime=0)
    if data.draw(st.booleans()):
        packed = data.draw(mutated(packed))
    else:
        packed = gzip.compress(data.draw(mutated(_valid_csv(n, True))), mtime=0)
    _parses_or_names_file_and_line(read_log, "mutated.csv.gz", packed)


@FUZZ
@given(st.lists(CRTR_ALPHABET, max_size=80).map("".join))
def test_critterbot_reader_on_random_text(text: str) -> None:
    _parses_or_names_file_and_line(read_critterbot_log, "random.crtrlog", text.encode())


@FUZZ
@given(st.binary(max_size=200))
def test_critterbot_reader_on_random_bytes(data: bytes) -> None:
    _parses_or_names_file_and_line(read_critterbot_log, "random.crtrlog", data)


@FUZZ
@given(st.integers(1, 12), st.data())
def test_critterbot_reader_on_mutated_logs(n: int, data: st.DataObject) -> None:
    content = data.draw(mutated(_valid_crtr(n)))
    _parses_or_names_file_and_line(read_critterbot_log, "mutated.crtrlog", content)
    packed = data.draw(mutated(gzip.compress(_valid_crtr(n), mtime=0)))
    _parses_or_names_file_and_line(read_critterbot_log, "mutated.crtrlog.gz", packed)


@FUZZ
@given(st.integers(2, 12), st.data(), st.sampled_from(["x", "", "nan", "1e999", "--1"]))
def test_a_value_broken_on_a_known_line_is_named_there(
    n: int, data: st.DataObject, bad: str
) -> None:
    lines = _valid_csv(n, True).decode().splitlines()
    row = data.draw(st.integers(3, len(lines) - 1))  # 0-based index of a data line
    column = data.draw(st.sampled_from([0, 1]))  # time_s or velocity
    fields = lines[row].split(",")
    fields[column] = bad
    lines[row] = ",".join(fields)
    with _file("one.csv", ("\n".join(lines) + "\n").encode()) as path:
        try:
            read_log(path)
        except LogFormatError as error:
            assert (error.line, error.column) == (
                row + 1,
                f"{column + 1} {fields and ['time_s', 'velocity'][column]!r}",
            )
        else:
            raise AssertionError(f"{bad!r} on line {row + 1} was accepted")
    crtr = _valid_crtr(n).decode().splitlines()
    row = data.draw(st.integers(2, len(crtr) - 1))
    fields = crtr[row].split(" ")
    fields[3] = bad or "x"
    crtr[row] = " ".join(fields)
    with _file("one.crtrlog", ("\n".join(crtr) + "\n").encode()) as path:
        try:
            read_critterbot_log(path)
        except LogFormatError as error:
            assert (error.line, error.column) == (row + 1, "4 'MotorSpeed0'")
        else:
            raise AssertionError(f"{bad!r} on line {row + 1} was accepted")


def test_the_fuzzed_valid_logs_do_parse() -> None:
    """The mutations start from logs that are valid (so a mutation is what breaks them)."""
    with _file("v.csv", _valid_csv(6, True)) as path:
        log = read_log(path)
        assert isinstance(log, RobotLog) and len(log) == 6 and log.surface is not None
    with _file("v.crtrlog", _valid_crtr(6)) as path:
        assert len(read_critterbot_log(path)) == 6
