"""The report's numbers are the data's numbers (experiments/report.py: Jinja2 and pandas)."""

from __future__ import annotations

import json

import jinja2
import pandas as pd
import pytest

from experiments.paths import REPO_ROOT
from experiments.report import collect_results, markdown, render

RESULTS = REPO_ROOT / "data" / "results.json"
TEMPLATE = REPO_ROOT / "paper" / "report.md.j2"
REPORT = REPO_ROOT / "paper" / "report.md"


def test_render_fills_values_with_format_specs() -> None:
    results = {"fig1": {"wood": {"predicted_steps": 6.54321, "n_seeds": 10, "error": -0.0051}}}
    text = render(
        '{{ fig1.wood.predicted_steps|fmt(".2f") }} over {{fig1.wood.n_seeds}},'
        ' {{ fig1.wood.error|fmt("+.1%") }}',
        results,
    )
    assert text == "6.54 over 10, -0.5%"


def test_unknown_values_and_tables_are_errors_not_blanks() -> None:
    with pytest.raises(jinja2.UndefinedError, match="carpet"):
        render("{{ fig1.carpet }}", {"fig1": {"wood": 1}})
    with pytest.raises(ModuleNotFoundError, match="nope"):
        render('{{ table("nope.t") }}', {})
    with pytest.raises(AttributeError, match="no_such_table"):
        render('{{ table("fig1.no_such_table") }}', {})


def test_a_key_of_the_data_wins_over_a_dict_method() -> None:
    assert render("{{ x.values }} {{ x['a@b'] }}", {"x": {"values": 3, "a@b": 4}}) == "3 4"


def test_sections_are_included_in_the_order_of_their_names(tmp_path) -> None:
    (tmp_path / "sections").mkdir()
    (tmp_path / "sections" / "20_b.md.j2").write_text("B={{ x|fmt('.1f') }}\n")
    (tmp_path / "sections" / "10_a.md.j2").write_text("A\n")
    text = render("{% for s in sections %}{% include s %}{% endfor %}", {"x": 2}, tmp_path)
    assert text == "A\nB=2.0\n"


def test_a_table_cell_must_be_text_that_keeps_the_row() -> None:
    assert markdown(pd.DataFrame({"a": ["0.10", 3]})).splitlines()[2:] == ["| 0.10 |", "| 3    |"]
    for bad in (0.1, None, "a|b", "two\nlines"):
        with pytest.raises(ValueError, match="row 0"):
            markdown(pd.DataFrame({"a": [bad]}))


def test_collect_results_refuses_two_experiments_writing_one_key(tmp_path) -> None:
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "results.json").write_text(json.dumps({"fig1": {}}))
    with pytest.raises(ValueError, match="repeats top-level keys"):
        collect_results(tmp_path)


def test_committed_report_matches_the_data() -> None:
    assert RESULTS.exists(), f"{RESULTS} is missing: run `make figures`"
    assert REPORT.exists(), f"{REPORT} is missing: run `make paper`"
    expected = render(TEMPLATE.read_text(), json.loads(RESULTS.read_text()), TEMPLATE.parent)
    assert REPORT.read_text() == expected, "paper/report.md is stale: run `make paper`"
    assert collect_results(RESULTS.parent) == json.loads(RESULTS.read_text())


def test_committed_benchmark_page_matches_its_summary() -> None:
    from experiments.benchmarks import render_page

    summary = REPO_ROOT / "data" / "bench" / "summary.json"
    page = REPO_ROOT / "paper" / "benchmarks.md"
    assert summary.exists() and page.exists(), "run `make bench`"
    expected = render_page(json.loads(summary.read_text()))
    assert page.read_text() == expected, "paper/benchmarks.md is stale: run `make bench`"
