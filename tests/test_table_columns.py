"""The report tables' column specs (experiments/table_columns.py): what a cell writes, and that
bad input fails with a ValueError that names the column."""

from __future__ import annotations

import math
import textwrap

import pytest
from hypothesis import given
from hypothesis import strategies as st

from experiments.table_columns import Column, keyed_records, records_table

WOOD = {
    "surface": "wood",
    "predicted_steps": 12.3149,
    "predicted_ci95": 0.0512,
    "relative_error": 0.00449,
    "agrees": True,
    "converged_after_steps": 4000,
    "after_change": {"n_converged": 7, "n_seeds": 10},
}


def test_a_template_writes_the_record_fields_with_their_format_specs() -> None:
    column = Column("predicted", "{predicted_steps:.2f} ± {predicted_ci95:.2f}")
    assert column.write(WOOD) == "12.31 ± 0.05"
    assert Column("surface", "`{surface}`").write(WOOD) == "`wood`"
    assert Column("steps", "{converged_after_steps}").write(WOOD) == "4000"
    assert Column("quoted", "{surface!r}").write(WOOD) == "'wood'"


def test_a_dotted_path_reaches_into_a_nested_record() -> None:
    column = Column("converged", "{after_change.n_converged}/{after_change.n_seeds}")
    assert column.fields() == ["after_change.n_converged", "after_change.n_seeds"]
    assert column.write(WOOD) == "7/10"


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6))
def test_the_percent_spec_is_the_f_string_of_a_hundred_times_the_value(x: float) -> None:
    # the tables rely on this to write {relative_error:+.1%} for f"{100 * x:+.1f}%"
    for spec in ("+.1", ".0", ".2"):
        assert Column("error", f"{{x:{spec}%}}").write({"x": x}) == f"{100 * x:{spec}f}%"


def test_a_function_cell_gets_the_whole_record() -> None:
    column = Column("within 5%", lambda r: "yes" if r["agrees"] else "**no**")
    assert column.write(WOOD) == "yes"
    assert column.write({**WOOD, "agrees": False}) == "**no**"


def test_a_table_has_the_headers_then_one_row_per_record() -> None:
    columns = (
        Column("surface", "{surface}"),
        Column("error", "{relative_error:+.1%}"),
        Column("converged after", "{converged_after_steps}", missing="not met"),
    )
    suspended = {**WOOD, "surface": "suspended", "relative_error": -0.012}
    suspended["converged_after_steps"] = None
    assert records_table(columns, [WOOD, suspended]) == (
        "| surface | error | converged after |\n"
        "|---|---|---|\n"
        "| wood | +0.4% | 4000 |\n"
        "| suspended | -1.2% | not met |"
    )
    assert records_table(columns, []) == "| surface | error | converged after |\n|---|---|---|"


def test_missing_text_is_written_only_when_every_field_is_none() -> None:
    column = Column("p [Holm]", "{p:.2g} [{holm:.2g}]", missing="—")
    assert column.write({"p": None, "holm": None}) == "—"
    assert column.write({"p": 0.01234, "holm": 0.05}) == "0.012 [0.05]"
    with pytest.raises(ValueError, match=r"column 'p \[Holm\]': holm is None but p is not"):
        column.write({"p": 0.01, "holm": None})


def test_none_without_missing_text_is_an_error_naming_the_column() -> None:
    with pytest.raises(ValueError, match="column 'seeds': n_seeds is None and the column has no"):
        Column("seeds", "{n_seeds}").write({"n_seeds": None})


def test_the_table_names_the_row_of_a_bad_record() -> None:
    columns = (Column("surface", "{surface}"), Column("seeds", "{n_seeds}"))
    records = [{"surface": "wood", "n_seeds": 30}, {"surface": "carpet", "n_seeds": None}]
    with pytest.raises(ValueError, match="table row 1: column 'seeds': n_seeds is None"):
        records_table(columns, records)


def test_a_record_without_the_field_is_an_error_naming_column_and_field() -> None:
    with pytest.raises(ValueError, match="column 'seeds': the record has no 'n_seeds'") as err:
        Column("seeds", "{n_seeds}").write({"seeds": 30})
    assert "has ['seeds']" in str(err.value)
    with pytest.raises(ValueError, match=r"column 'c': the record has no 'after_change\.n'"):
        Column("c", "{after_change.n}").write(WOOD)


def test_a_value_the_spec_cannot_format_is_an_error_naming_the_column() -> None:
    with pytest.raises(ValueError, match="column 'error': cannot write relative_error = 'big'"):
        Column("error", "{relative_error:+.1%}").write({"relative_error": "big"})


def test_a_failing_or_non_text_function_is_an_error_naming_the_column() -> None:
    with pytest.raises(ValueError, match="column 'ratio': ZeroDivisionError"):
        Column("ratio", lambda r: f"{r['a'] / r['b']:.2f}").write({"a": 1.0, "b": 0.0})
    with pytest.raises(ValueError, match="column 'label': KeyError"):
        Column("label", lambda r: r["label"]).write({})
    with pytest.raises(ValueError, match="column 'n': the cell function returned int 3"):
        Column("n", lambda r: r["n"]).write({"n": 3})


def test_a_bar_or_line_break_in_a_cell_or_header_is_an_error() -> None:
    with pytest.raises(ValueError, match=r"table row 0, column 'family': 'speed\|STOP' holds '\|'"):
        records_table([Column("family", "{family}")], [{"family": "speed|STOP"}])
    with pytest.raises(ValueError, match="line break"):
        records_table([Column("note", "{note}")], [{"note": "two\nlines"}])
    with pytest.raises(ValueError, match=r"Column header 'a \| b'"):
        Column("a | b", "{a}")


@pytest.mark.parametrize(
    ("header", "cell", "missing", "error", "message"),
    [
        ("x", "{x:.2f", None, ValueError, "column 'x': template '{x:.2f' is malformed"),
        ("x", "constant", None, ValueError, "column 'x': template 'constant' names no field"),
        ("x", "{} steps", None, ValueError, "column 'x': template '{} steps' has a positional"),
        ("x", "{0}", None, ValueError, "has a positional field"),
        ("x", 3, None, TypeError, "column 'x': cell must be a template string or a function"),
        ("x", str, "—", ValueError, "column 'x': missing= applies to a template"),
        ("", "{x}", None, ValueError, "Column header must be a non-empty string; got ''"),
    ],
)
def test_a_bad_column_fails_when_it_is_declared(
    header: str, cell: object, missing: str | None, error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=message.replace("[", r"\[").replace("{", r"\{")):
        Column(header, cell, missing=missing)  # type: ignore[arg-type]


def test_records_table_needs_columns_and_mapping_records() -> None:
    with pytest.raises(ValueError, match="at least one column"):
        records_table([], [WOOD])
    with pytest.raises(TypeError, match="record 0 must be a mapping; got"):
        records_table([Column("x", "{x}")], [[1, 2]])  # type: ignore[list-item]


def test_keyed_records_puts_each_name_in_its_record_in_the_asked_order() -> None:
    by_surface = {"wood": {"steps": 6.0}, "carpet": {"steps": 4.9}, "ice": {"steps": math.inf}}
    assert keyed_records(by_surface, "surface") == [
        {"surface": "wood", "steps": 6.0},
        {"surface": "carpet", "steps": 4.9},
        {"surface": "ice", "steps": math.inf},
    ]
    ordered = keyed_records(by_surface, "surface", ["carpet", "wood"])
    assert [r["surface"] for r in ordered] == ["carpet", "wood"]
    with pytest.raises(ValueError, match="keyed_records: no record 'sand'; has"):
        keyed_records(by_surface, "surface", ["sand"])
    with pytest.raises(ValueError, match="record 'wood' already has a field 'steps'"):
        keyed_records(by_surface, "steps")


def test_the_module_docstring_example_writes_what_it_shows() -> None:
    import experiments.table_columns as module

    # the example's own code, up to the decorated function (whose names it does not define)
    example = (module.__doc__ or "").split("Example::", 1)[1].split("@table", 1)[0]
    namespace: dict[str, object] = {}
    exec(textwrap.dedent(example), namespace)  # the docstring is ours: run what it shows
    columns = namespace["SURFACE_COLUMNS"]
    fig1 = {
        "wood": {k: v for k, v in WOOD.items() if k != "surface"},
        "suspended": {
            "predicted_steps": 46.8,
            "predicted_ci95": 0.42,
            "relative_error": -0.012,
            "agrees": True,
            "converged_after_steps": None,
        },
    }
    text = records_table(columns, keyed_records(fig1, "surface", ["wood", "suspended"]))
    shown = "\n".join(line.strip() for line in text.splitlines())
    docstring = "\n".join(line.strip() for line in (module.__doc__ or "").splitlines())
    assert shown in docstring
