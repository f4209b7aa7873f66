"""A report table declared as its columns: each column is a header and how to write one cell.

Every table of ``paper/report.md`` and ``paper/benchmarks.md`` is one row per *record* (a dict
from ``results.json``: a surface, a learner, a benchmark case) and one :class:`Column` per
column. A column holds its header beside its cell, so the two cannot drift apart, and
:func:`records_table` does the rest (one row per record, then the Markdown). The cell is

- a **template**: ``str.format`` fields that name the record's values by their dotted path, as
  the report's ``{{ fig1.wood.predicted_steps :.2f }}`` placeholders do, with an f-string's
  format spec; or
- a **function** of the record returning the cell's text, where the cell needs logic.

Example::

    from experiments.table_columns import Column, keyed_records, records_table

    SURFACE_COLUMNS = (
        Column("surface", "{surface}"),
        Column("predicted (95% t-interval)", "{predicted_steps:.2f} ± {predicted_ci95:.2f}"),
        Column("error", "{relative_error:+.1%}"),
        Column("agrees", lambda r: "yes" if r["agrees"] else "**no**"),
        Column("converged after (steps)", "{converged_after_steps}", missing="not met"),
    )

    @table("fig1_surfaces")
    def surfaces_table(results):
        return records_table(SURFACE_COLUMNS, keyed_records(results["fig1"], "surface", SURFACES))

writes::

    | surface | predicted (95% t-interval) | error | agrees | converged after (steps) |
    |---|---|---|---|---|
    | wood | 12.31 ± 0.05 | +0.4% | yes | 4000 |
    | suspended | 46.80 ± 0.42 | -1.2% | yes | not met |

The rules:

- ``{x:.1%}`` is an f-string's ``{100 * x:.1f}%``, to the last bit (Python's ``%`` spec
  multiplies by 100 in the same floating-point operation).
- A field whose value is ``None`` (nothing measured) writes the column's ``missing`` text, when
  every field of the template is ``None``. Without a ``missing`` text, or with only some fields
  ``None``, it is a ``ValueError``: the report never shows a silent ``None``.
- A record without a field the template names, a value its spec cannot format, a function that
  fails on a record, or a cell holding ``|`` or a line break (which would break the Markdown row)
  is a ``ValueError`` naming the column and the row.

Columns that several tables share are module-level constants (``SIZE`` in
``experiments/benchmarks.py``, ``PREDICTED`` in ``experiments/fig1/tables.py``); a header that
depends on the data (``within 10%``) is built in the table's function.

This module sits beside ``experiments/tables.py`` (the ``@table`` registry), not in
``experiments/common/``: the experiments' make rules rerun a run when ``experiments/common/*.py``
changes, and a table's formatting must rerun nothing (the report redraws from the data).
"""

from __future__ import annotations

import string
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from experiments.report import resolve
from experiments.tables import markdown_table

__all__ = ["Column", "Record", "keyed_records", "records_table"]

Record = Mapping[str, Any]
_FORMATTER = string.Formatter()


@dataclass(frozen=True)
class Column:
    """One column of a report table: its header, and how one record's cell is written."""

    header: str
    """the column's header, as the table shows it"""
    cell: str | Callable[[Record], str]
    """a ``str.format`` template over the record's fields by dotted path
    (``"{after_change.n_converged}/{after_change.n_seeds}"``), or a function of the record"""
    missing: str | None = None
    """the cell's text when the template's fields are all ``None``; ``None``: such a record is
    an error"""

    def __post_init__(self) -> None:
        if not isinstance(self.header, str) or not self.header.strip():
            raise ValueError(f"Column header must be a non-empty string; got {self.header!r}")
        _check_cell_text(self.header, f"Column header {self.header!r}")
        if isinstance(self.cell, str):
            fields = self.fields()  # parses the template: a malformed one fails here, not later
            if not fields:
                raise ValueError(
                    f"column {self.header!r}: template {self.cell!r} names no field of the record"
                    " (write a constant column as a function)"
                )
            if any(not path or path.isdigit() for path in fields):
                raise ValueError(
                    f"column {self.header!r}: template {self.cell!r} has a positional field; name"
                    " the record's field ({name} or {name.sub})"
                )
        elif not callable(self.cell):
            raise TypeError(
                f"column {self.header!r}: cell must be a template string or a function of the"
                f" record; got {type(self.cell).__name__}"
            )
        elif self.missing is not None:
            raise ValueError(
                f"column {self.header!r}: missing= applies to a template; a function writes its"
                " own text for a missing value"
            )

    def fields(self) -> list[str]:
        """The dotted paths that the template names, in order (empty for a function)."""
        if not isinstance(self.cell, str):
            return []
        try:
            parsed = list(_FORMATTER.parse(self.cell))
        except ValueError as err:
            raise ValueError(
                f"column {self.header!r}: template {self.cell!r} is malformed: {err}"
            ) from err
        return [path for _, path, _, _ in parsed if path is not None]

    def write(self, record: Record) -> str:
        """This column's cell for ``record``."""
        if not isinstance(self.cell, str):
            try:
                text = self.cell(record)
            except (ArithmeticError, KeyError, IndexError, TypeError, ValueError) as err:
                raise ValueError(f"column {self.header!r}: {type(err).__name__}: {err}") from err
            if not isinstance(text, str):
                raise ValueError(
                    f"column {self.header!r}: the cell function returned"
                    f" {type(text).__name__} {text!r}, not a string"
                )
            return text
        parsed = list(_FORMATTER.parse(self.cell))
        values = [self._value(record, path) for _, path, _, _ in parsed if path is not None]
        if any(value is None for value in values):
            return self._missing(values)
        out, given = [], iter(values)
        for literal, path, spec, conversion in parsed:
            out.append(literal)
            if path is None:
                continue
            value = _FORMATTER.convert_field(next(given), conversion)
            try:
                out.append(format(value, spec or ""))
            except (TypeError, ValueError) as err:
                raise ValueError(
                    f"column {self.header!r}: cannot write {path} = {value!r} with format"
                    f" {spec!r}: {err}"
                ) from err
        return "".join(out)

    def _value(self, record: Record, path: str) -> Any:
        try:
            return resolve(dict(record), path)
        except KeyError as err:
            why = str(err.args[0]).partition(": ")[2]  # "no 'x' under a.b; has [...]"
            raise ValueError(f"column {self.header!r}: the record has no {path!r} ({why})") from err

    def _missing(self, values: list[Any]) -> str:
        fields = self.fields()
        absent = [path for path, value in zip(fields, values, strict=True) if value is None]
        if self.missing is None:
            raise ValueError(
                f"column {self.header!r}: {', '.join(absent)} is None and the column has no"
                " missing= text for it"
            )
        if len(absent) < len(fields):
            raise ValueError(
                f"column {self.header!r}: {', '.join(absent)} is None but"
                f" {', '.join(p for p in fields if p not in absent)} is not; the cell can say"
                f" {self.missing!r} only when all are None"
            )
        return self.missing


def _check_cell_text(text: str, where: str) -> None:
    if "|" in text or "\n" in text:
        raise ValueError(f"{where}: {text!r} holds '|' or a line break, which breaks the row")


def records_table(columns: Sequence[Column], records: Iterable[Record]) -> str:
    """A GitHub-flavoured Markdown table: ``columns``' headers, then one row per record."""
    if not columns:
        raise ValueError("records_table needs at least one column; got none")
    rows = []
    for i, record in enumerate(records):
        if not isinstance(record, Mapping):
            raise TypeError(f"records_table: record {i} must be a mapping; got {record!r}")
        row = []
        for column in columns:
            try:
                text = column.write(record)
            except ValueError as err:
                raise ValueError(f"table row {i}: {err}") from err
            _check_cell_text(text, f"table row {i}, column {column.header!r}")
            row.append(text)
        rows.append(row)
    return markdown_table([column.header for column in columns], rows)


def keyed_records(
    by_key: Mapping[str, Record], key: str, order: Iterable[str] | None = None
) -> list[dict[str, Any]]:
    """Records from a mapping of name → record, each with its name under ``key``.

    ``order`` lists the names to take, in order (default: all, in the mapping's order):
    ``keyed_records(results["fig1"], "surface", SURFACES)`` is one record per surface.
    """
    names = list(by_key) if order is None else list(order)
    out = []
    for name in names:
        if name not in by_key:
            raise ValueError(f"keyed_records: no record {name!r}; has {sorted(by_key)}")
        record = by_key[name]
        if key in record:
            raise ValueError(f"keyed_records: record {name!r} already has a field {key!r}")
        out.append({key: name, **record})
    return out
