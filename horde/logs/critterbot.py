"""Critterbot logs (RLPark's ``.crtrlog``): read and validate one into a DataFrame.

The format (see ``data/raw/critterbot/README.md`` for the log shipped with horde): plain text,
optionally gzip-compressed (``.gz``). Line 1 names the columns, separated by whitespace (the
real log has 64: ``LocalTime``, ``PowerSource``, the three wheels' ``MotorCommandN``,
``MotorSpeedN``, ``MotorCurrentN``, ``MotorTemperatureN``, the other sensors and the
behaviour's ``a[0..2]``, ``ActionMode``, ``optionIndex``). Each line after it is one step of the
robot's loop (about 100 Hz), one number per column. The first rows can hold −1.0 in every
sensor: they come before the robot's data starts, and are recognised by ``PowerSource < 0``.

:func:`read_critterbot_log` drops those leading rows and checks the rest: one finite number per
column on every line, ``LocalTime`` (milliseconds since the Unix epoch) a whole number that
increases strictly from line to line, and no placeholder row (``PowerSource < 0``) once the
data has begun. Every malformed input raises a :class:`~horde.logs.format.LogFormatError` (a
``ValueError``) naming the file, its 1-based line (the header is line 1) and the column.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from horde.logs.format import (
    LogFormatError,
    TextTable,
    check_column_names,
    check_field_count,
    read_lines,
)

__all__ = ["REQUIRED_COLUMNS", "read_critterbot_log"]

#: Columns every Critterbot log must have: the clock and the marker of placeholder rows.
REQUIRED_COLUMNS = ("LocalTime", "PowerSource")


def read_critterbot_log(path: Path | str) -> pd.DataFrame:
    """The steps of the Critterbot log at ``path``, validated, without its placeholder rows.

    Returns one row per step and one column per column of the file, in the file's order:
    ``LocalTime`` as int64 (ms), every other column as float64. The index runs from 0; the
    file line of row i is ``frame.attrs["first_line"] + i`` and ``frame.attrs["source"]`` is
    the path.

    Raises:
        FileNotFoundError: nothing at ``path``.
        IsADirectoryError: ``path`` is a directory.
        LogFormatError: (a ``ValueError``) an empty file, a header without steps or without
            ``LocalTime``/``PowerSource``, a repeated column name, a line with more or fewer
            fields than the header, a blank line, a value that is not a finite number, a
            ``LocalTime`` that is fractional or does not increase, a placeholder row after the
            data has begun, only placeholder rows, a ``.gz`` file that is not gzip or is cut
            short, text that is not UTF-8.
    """
    path = Path(path)
    lines = read_lines(path)
    header = _header(path, lines)
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        fields = line.split()
        check_field_count(path, number, fields, header)
        rows.append(fields)
    table = TextTable(path, header, rows, list(range(2, len(lines) + 1)))
    columns = {name: table.numbers(name) for name in header}
    first = _data_start(table, columns["PowerSource"])
    local = columns["LocalTime"][first:]
    _check_local_time(table, first, local)
    frame = pd.DataFrame({name: values[first:] for name, values in columns.items()})
    frame["LocalTime"] = local.astype(np.int64)
    frame.attrs["source"] = str(path)
    frame.attrs["first_line"] = table.lines[first]
    return frame


def _header(path: Path, lines: list[str]) -> list[str]:
    """The column names on line 1, checked: present, distinct, with the required columns, and
    followed by at least one step."""
    header = lines[0].split()
    if not header:
        raise LogFormatError(path, 1, "blank header; line 1 should name the columns")
    check_column_names(path, 1, header)
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise LogFormatError(
            path, 1, f"the header lacks {missing}; a Critterbot log names {list(REQUIRED_COLUMNS)}"
        )
    if len(lines) == 1:
        raise LogFormatError(path, 1, "the header names the columns but no step follows")
    return header


def _data_start(table: TextTable, power_source: np.ndarray) -> int:
    """The first row of the robot's data (PowerSource ≥ 0), checked: it exists and no
    placeholder row follows it."""
    placeholder = power_source < 0
    if placeholder.all():
        raise table.error(
            len(table.rows) - 1,
            "PowerSource",
            "every step is a placeholder row (PowerSource < 0): the robot's data never begins",
        )
    first = int(np.argmin(placeholder))
    later = placeholder[first:]
    if later.any():
        i = first + int(np.argmax(later))
        raise table.error(
            i,
            "PowerSource",
            f"a placeholder row (PowerSource {table.texts('PowerSource')[i]}) after the robot's "
            f"data began on line {table.lines[first]}",
        )
    return first


def _check_local_time(table: TextTable, first: int, local: np.ndarray) -> None:
    """LocalTime from row ``first`` on: whole milliseconds (below 2⁵³), strictly increasing."""
    fractional = (local % 1 != 0) | (np.abs(local) >= 2.0**53)  # 2⁵³: exact in float64
    if fractional.any():
        i = first + int(np.argmax(fractional))
        raise table.error(
            i,
            "LocalTime",
            f"{table.texts('LocalTime')[i]!r} is not a whole number of milliseconds (below 2^53)",
        )
    backwards = np.diff(local) <= 0
    if backwards.any():
        i = first + 1 + int(np.argmax(backwards))
        raise table.error(
            i,
            "LocalTime",
            f"time goes backwards or stands still: {int(local[i - first])} ms after "
            f"{int(local[i - first - 1])} ms (LocalTime must increase strictly)",
        )
