"""Critterbot logs (RLPark's ``.crtrlog``, see ``data/raw/critterbot/README.md``), validated.

Plain text, optionally gzip-compressed (``.gz``): line 1 names the columns (the real log has 64:
``LocalTime``, ``PowerSource``, each wheel's ``MotorCommandN``, ``MotorSpeedN``, ..., the
behaviour's ``a[0..2]``), separated by whitespace; each later line is one step of the robot's
loop (about 100 Hz), one number per column. Leading rows before the robot's data starts hold
−1.0 in every sensor and are recognised by ``PowerSource < 0``.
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

REQUIRED_COLUMNS = ("LocalTime", "PowerSource")


def read_critterbot_log(path: Path | str) -> pd.DataFrame:
    """The steps of the Critterbot log at ``path`` after its leading placeholder rows, one
    column per column of the file: ``LocalTime`` (ms since the Unix epoch) as int64, the others
    float64; row i is file line ``frame.attrs["first_line"] + i``, ``frame.attrs["source"]``
    the path.

    Raises FileNotFoundError, IsADirectoryError, or a :class:`LogFormatError` (a ``ValueError``)
    naming the file, line (the header is line 1) and column of anything malformed: a missing or
    repeated column, a line with too many or too few fields, a value that is not a finite
    number, a ``LocalTime`` that is not whole or does not increase strictly, a placeholder row
    after the data began or only placeholder rows, and what :func:`read_lines` rejects.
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
    """The column names on line 1, checked, and followed by at least one step."""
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
    """The first row with PowerSource ≥ 0, checked: it exists and no placeholder follows."""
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
