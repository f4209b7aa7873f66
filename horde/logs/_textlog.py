"""Reading a text log, plain or gzip-compressed, with errors that name the file and its line.

Both log readers (:func:`horde.logs.read_log` for the CSV robot-log format and
:func:`horde.logs.critterbot.read_critterbot_log` for Critterbot logs) read their file through
:func:`read_lines` and report every malformed input as a :class:`LogFormatError`: a
``ValueError`` whose message starts with the file, the 1-based line of the file (comment
lines and the header count) and, where there is one, the column, as an editor or a compiler
would name them.
"""

from __future__ import annotations

import gzip
import io
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "LogFormatError",
    "TextTable",
    "check_column_names",
    "check_field_count",
    "check_is_file",
    "parse_numbers",
    "read_lines",
    "read_nonblank_lines",
]

_GZIP_MAGIC = b"\x1f\x8b"
_CHUNK_BYTES = 1 << 20


class LogFormatError(ValueError):
    """A malformed log: ``"{path}, line {line}, column {column}: {problem}"``.

    ``line`` is the 1-based line of the file (``None`` when the problem is the file as a whole,
    e.g. a ``.gz`` file that is not gzip) and ``column`` names the column where there is one.
    """

    def __init__(
        self, path: Path | str, line: int | None, problem: str, column: str | None = None
    ) -> None:
        self.path = Path(path)
        self.line = line
        self.column = column
        self.problem = problem
        where = str(path)
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column}"
        super().__init__(f"{where}: {problem}")


def check_is_file(path: Path) -> None:
    """Raise ``FileNotFoundError`` or ``IsADirectoryError`` naming ``path`` unless it is a file."""
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a directory, not a log file")
    if not path.is_file():
        raise FileNotFoundError(f"log {path} does not exist")


def _read_bytes(path: Path) -> tuple[bytes, bool]:
    """The file's bytes, decompressed if its name ends in ``.gz``; and whether it was cut short."""
    raw = path.read_bytes()
    if path.suffix != ".gz":
        return raw, False
    if not raw.startswith(_GZIP_MAGIC):
        raise LogFormatError(path, None, "not a gzip file, although its name ends in .gz")
    out = bytearray()
    try:
        with gzip.GzipFile(fileobj=io.BytesIO(raw), mode="rb") as packed:
            while chunk := packed.read(_CHUNK_BYTES):
                out += chunk
    except EOFError:
        return bytes(out), True
    except (gzip.BadGzipFile, zlib.error) as error:
        n = bytes(out).count(b"\n")
        raise LogFormatError(
            path, n + 1, f"corrupt gzip data after {n} complete line(s) ({error})"
        ) from None
    return bytes(out), False


def read_lines(path: Path | str) -> list[str]:
    """The lines of the text file at ``path`` (gunzipped if it ends in ``.gz``), unterminated.

    A final newline ends the last line (it does not start an empty one); ``\\r\\n`` endings are
    accepted. The text must be UTF-8 (a leading byte-order mark is dropped).

    Raises:
        FileNotFoundError: nothing at ``path``.
        IsADirectoryError: ``path`` is a directory.
        LogFormatError: a ``.gz`` file that is not gzip, is corrupt or is cut short (the line
            named is the one the data stops in), a line that is not UTF-8 or holds a NUL byte.
    """
    path = Path(path)
    check_is_file(path)
    data, truncated = _read_bytes(path)
    chunks = data.split(b"\n")
    if truncated:
        n = len(chunks) - 1
        raise LogFormatError(
            path, n + 1, f"the gzip data is cut short (truncated file) after {n} complete line(s)"
        )
    if chunks and chunks[-1] == b"":
        chunks.pop()
    lines = []
    for number, chunk in enumerate(chunks, start=1):
        if chunk.endswith(b"\r"):
            chunk = chunk[:-1]
        if b"\x00" in chunk:
            raise LogFormatError(path, number, "holds a NUL byte: this is not a text log")
        try:
            text = chunk.decode("utf-8-sig" if number == 1 else "utf-8")
        except UnicodeDecodeError as error:
            raise LogFormatError(
                path, number, f"is not UTF-8 text (byte {error.start + 1} of the line)"
            ) from None
        lines.append(text)
    return lines


def read_nonblank_lines(path: Path, columns_hint: str = "") -> list[str]:
    """:func:`read_lines` without the trailing blank lines (they end the file); a file with
    nothing else raises :class:`LogFormatError` at line 1, ``columns_hint`` completing "line 1
    should name the columns"."""
    lines = read_lines(path)
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise LogFormatError(
            path, 1, f"the file is empty; line 1 should name the columns{columns_hint}"
        )
    return lines


def check_column_names(path: Path, line: int, header: list[str]) -> None:
    """Raise :class:`LogFormatError` at the header's ``line`` for the first column (by
    position) without a name or with the name of an earlier one."""
    for position, name in enumerate(header, start=1):
        if not name:
            raise LogFormatError(path, line, "no column name", f"{position}")
        if header.index(name) != position - 1:
            raise LogFormatError(path, line, f"the column name {name!r} is repeated", f"{position}")


@dataclass(frozen=True)
class TextTable:
    """A log's steps as text: one list of fields per step, one field per column of ``header``
    (distinct names), and each step's 1-based line in the file, for the messages."""

    path: Path
    header: list[str]
    rows: list[list[str]]
    lines: list[int]
    """``lines[i]`` is the file line of ``rows[i]``"""

    def label(self, name: str) -> str:
        """How a message names the column: its 1-based position and its name."""
        return f"{self.header.index(name) + 1} {name!r}"

    def field(self, i: int, name: str) -> str:
        """The text of column ``name`` in step i."""
        return self.rows[i][self.header.index(name)]

    def texts(self, name: str) -> list[str]:
        """The text of column ``name`` in every step."""
        j = self.header.index(name)
        return [row[j] for row in self.rows]

    def numbers(self, name: str, what: str = "a number") -> NDArray[np.float64]:
        """Column ``name`` as finite floats (:func:`parse_numbers`)."""
        return parse_numbers(self.path, self.texts(name), self.lines, self.label(name), what)

    def fail(self, i: int, name: str, problem: str) -> NoReturn:
        """Raise :class:`LogFormatError` for step i's value of column ``name``."""
        raise LogFormatError(self.path, self.lines[i], problem, self.label(name))


def parse_numbers(
    path: Path, values: list[str], lines: list[int], column: str, what: str = "a number"
) -> NDArray[np.float64]:
    """``values`` (the text of one column, one per row) as finite floats.

    A blank, unparsable or non-finite value raises :class:`LogFormatError` naming its line
    (``lines[i]`` is the file line of ``values[i]``) and ``column``.
    """
    try:
        numbers = np.array(values, dtype=np.float64)
    except ValueError:
        numbers = None
    if numbers is not None and np.all(np.isfinite(numbers)):
        return numbers
    for value, line in zip(values, lines, strict=True):
        if not value.strip():
            raise LogFormatError(path, line, f"blank value; expected {what}", column)
        try:
            number = float(value)
        except ValueError:
            raise LogFormatError(path, line, f"{value!r} is not {what}", column) from None
        if not np.isfinite(number):
            raise LogFormatError(path, line, f"{value!r} is not finite; expected {what}", column)
    raise AssertionError("unreachable: some value failed to parse")  # pragma: no cover


def check_field_count(
    path: Path, line: int, fields: list[str], header: list[str], header_words: str = "the header"
) -> None:
    """Raise :class:`LogFormatError` unless the step on ``line`` has one field per column of
    ``header`` (a blank line, an extra field or a missing value, each named);
    ``header_words`` says where the header is in the message."""
    if len(fields) == len(header):
        return
    if not fields:
        raise LogFormatError(path, line, "blank line; each line is one step")
    where = f"{len(fields)} fields where {header_words} names {len(header)} columns"
    if len(fields) > len(header):
        raise LogFormatError(
            path, line, f"{where}: extra field {fields[len(header)]!r}", f"{len(header) + 1}"
        )
    absent = header[len(fields)]
    raise LogFormatError(
        path, line, f"{where}: no value for {absent!r}", f"{len(fields) + 1} {absent!r}"
    )
