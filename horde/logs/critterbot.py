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
    RobotLog,
    TextTable,
    check_column_names,
    check_field_count,
    first_true,
    read_lines,
)

__all__ = [
    "COUNTS_PER_S_PER_UNIT",
    "REQUIRED_COLUMNS",
    "critterbot_wheel_log",
    "is_critterbot_log",
    "read_critterbot_log",
]

REQUIRED_COLUMNS = ("LocalTime", "PowerSource")
COUNTS_PER_S_PER_UNIT = 400.0
"""encoder counts per second per unit of MotorSpeedN (assumed: about 4 clicks per 10 ms)"""


def is_critterbot_log(path: Path | str) -> bool:
    """True if ``path`` is named as a Critterbot log: ``.crtrlog`` or ``.crtrlog.gz``."""
    return Path(path).name.removesuffix(".gz").endswith(".crtrlog")


def critterbot_wheel_log(
    frame: pd.DataFrame, wheel: int, counts_per_s_per_unit: float = COUNTS_PER_S_PER_UNIT
) -> RobotLog:
    """One wheel (0, 1 or 2) of a Critterbot log read by :func:`read_critterbot_log` as a robot
    log: ``time_s`` from ``LocalTime``, ``velocity`` = MotorSpeedN × ``counts_per_s_per_unit``
    (counts/s), ``action`` ROTATE iff MotorCommandN ≠ 0, no probabilities or desired mode, one
    surface ``floor`` (what ``python -m experiments.critterbot`` replays)."""
    needed = [f"MotorCommand{wheel}", f"MotorSpeed{wheel}"]
    if missing := [c for c in needed if c not in frame.columns]:
        source = frame.attrs.get("source", "the Critterbot log")
        raise ValueError(f"{source} lacks column(s) {missing} (wheel {wheel})")
    local = frame["LocalTime"].to_numpy(dtype=np.float64)
    n = len(frame)
    return RobotLog(
        time_s=(local - local[0]) / 1000.0,
        velocity=frame[f"MotorSpeed{wheel}"].to_numpy(dtype=np.float64) * counts_per_s_per_unit,
        action=(frame[f"MotorCommand{wheel}"].to_numpy() != 0).astype(np.int64),
        behaviour_probability=np.full(n, np.nan),
        surface=("floor",) * n,
        metadata={"source": f"{frame.attrs.get('source', '')}, wheel {wheel}"},
    )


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
    header = lines[0].split()
    if not header:
        raise LogFormatError(path, 1, "blank header; line 1 should name the columns")
    check_column_names(path, 1, header)
    if missing := [c for c in REQUIRED_COLUMNS if c not in header]:
        names = list(REQUIRED_COLUMNS)
        raise LogFormatError(path, 1, f"the header lacks {missing}; a Critterbot log names {names}")
    if len(lines) == 1:
        raise LogFormatError(path, 1, "the header names the columns but no step follows")
    rows = [line.split() for line in lines[1:]]
    for number, fields in enumerate(rows, start=2):
        check_field_count(path, number, fields, header)
    table = TextTable(path, header, rows, list(range(2, len(lines) + 1)))
    columns = {name: table.numbers(name) for name in header}
    placeholder = columns["PowerSource"] < 0
    if placeholder.all():
        problem = "every step is a placeholder row (PowerSource < 0): the robot's data never begins"
        raise table.error(len(rows) - 1, "PowerSource", problem)
    first = int(np.argmin(placeholder))
    if (i := first_true(placeholder[first:])) is not None:
        problem = (
            f"a placeholder row (PowerSource {table.texts('PowerSource')[first + i]}) after the "
            f"robot's data began on line {table.lines[first]}"
        )
        raise table.error(first + i, "PowerSource", problem)
    local = columns["LocalTime"][first:]
    if (i := first_true((local % 1 != 0) | (np.abs(local) >= 2.0**53))) is not None:  # exact
        text = table.texts("LocalTime")[first + i]
        problem = f"{text!r} is not a whole number of milliseconds (below 2^53)"
        raise table.error(first + i, "LocalTime", problem)
    if (i := first_true(np.diff(local) <= 0)) is not None:
        problem = (
            f"time goes backwards or stands still: {int(local[i + 1])} ms after "
            f"{int(local[i])} ms (LocalTime must increase strictly)"
        )
        raise table.error(first + i + 1, "LocalTime", problem)
    frame = pd.DataFrame({name: values[first:] for name, values in columns.items()})
    frame["LocalTime"] = local.astype(np.int64)
    frame.attrs["source"] = str(path)
    frame.attrs["first_line"] = table.lines[first]
    return frame
