"""Fill the report from the data with Jinja2: ``paper/report.md.j2`` → ``paper/report.md``.

Every number in ``paper/`` comes from ``data/results.json``, the merge of the experiments' own
``data/<name>/results.json`` (one top-level key each, :func:`collect_results`). A template sees
its keys as variables and writes a number with the ``fmt`` filter, a Python format spec::

    {{ fig1.wood.predicted_steps|fmt(".2f") }} of {{ fig1.wood.n_seeds }} seeds
    {{ curiosity["curiosity_q@distractors"].fig1_state.n_converged }}
    {% if curiosity_study.overall.no %}No{% endif %}

The environment is ``StrictUndefined``: a key that is not in the data is an error, never a
blank; and a key wins over a dict method of the same name (``x.values`` is ``x["values"]``).

The conventions, so that adding an experiment ``<name>`` touches only its own package, its make
rule and its report section:

- **Sections.** Every ``paper/sections/NN_<name>.md.j2`` is a section; ``report.md.j2`` includes
  them all in the order of their file names (its ``sections`` loop). There is no list to keep.
- **Tables.** ``{{ table("fig1.surfaces") }}`` calls ``surfaces(results)`` in
  ``experiments/fig1/tables.py`` (or in ``experiments/fig1.py``, a single-module experiment such
  as :mod:`experiments.benchmarks`). The function returns a :class:`pandas.DataFrame` whose cells
  it has written as text from the data, so each number's rounding is in that one function; it
  is written with ``DataFrame.to_markdown``. A cell that is not text (an int is fine), or that
  holds ``|`` or a line break, is an error.

``tests/test_report.py`` re-renders the report from the data and fails if the committed one
differs. Run ``python -m experiments.report --help``.
"""

from __future__ import annotations

import importlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import pandas as pd

from experiments.common.cli import cli
from experiments.paths import REPO_ROOT
from horde.provenance import atomic_write, atomic_write_json

__all__ = ["ReportSettings", "collect_results", "markdown", "render", "table"]

PAPER = REPO_ROOT / "paper"


def markdown(frame: pd.DataFrame) -> str:
    """``frame`` as a GitHub Markdown table; its cells are text already, never re-parsed."""
    header = [("header", h) for h in frame.columns]
    body = [(f"row {i}", c) for i, row in enumerate(frame.itertuples(index=False)) for c in row]
    for where, cell in header + body:
        if not isinstance(cell, str | int) or isinstance(cell, bool):
            raise ValueError(f"table {where}: {cell!r} is not written as text")
        if isinstance(cell, str) and ("|" in cell or "\n" in cell):
            raise ValueError(f"table {where}: {cell!r} holds '|' or a line break")
    return str(frame.to_markdown(index=False, disable_numparse=True))


def table(name: str, results: dict[str, Any]) -> str:
    """The Markdown of table ``"<experiment>.<function>"`` built from ``results``."""
    experiment, _, function = name.rpartition(".")
    try:
        module = importlib.import_module(f"experiments.{experiment}.tables")
    except ModuleNotFoundError as err:  # a single-module experiment holds its own tables
        if err.name != f"experiments.{experiment}.tables":
            raise
        module = importlib.import_module(f"experiments.{experiment}")
    return markdown(getattr(module, function)(results))


class _Environment(jinja2.Environment):
    def getattr(self, obj: Any, attribute: str) -> Any:  # the data's keys before dict methods
        return self.getitem(obj, attribute)


def render(template: str, results: dict[str, Any], folder: Path = PAPER) -> str:
    """``template``'s text rendered from ``results``; includes are relative to ``folder``."""
    env = _Environment(
        loader=jinja2.FileSystemLoader(folder),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )
    env.filters["fmt"] = format
    env.globals["table"] = lambda name: table(name, results)
    sections = sorted(p.relative_to(folder).as_posix() for p in folder.glob("sections/*.md.j2"))
    return env.from_string(template).render(results, sections=sections)


def collect_results(data_dir: Path) -> dict[str, Any]:
    """Merge ``data/<experiment>/results.json`` files into one dict, one key per experiment."""
    merged: dict[str, Any] = {}
    for path in sorted(data_dir.glob("*/results.json")):
        part = json.loads(path.read_text())
        clash = set(part) & set(merged)
        if clash:
            raise ValueError(f"{path} repeats top-level keys already given: {sorted(clash)}")
        merged.update(part)
    return merged


@dataclass
class ReportSettings:
    """Assemble data/results.json and fill the report's numbers from it."""

    data_dir: Path = REPO_ROOT / "data"
    """folder holding one sub-folder per experiment, each with a results.json"""
    template: Path = PAPER / "report.md.j2"
    """the report's template; its sections are paper/sections/*.md.j2"""
    output: Path = PAPER / "report.md"
    """the filled-in report"""


def main(settings: ReportSettings) -> None:
    results = collect_results(settings.data_dir)
    if not results:
        raise SystemExit(f"no results under {settings.data_dir}: run `make figures` first")
    atomic_write_json(settings.data_dir / "results.json", results)
    text = render(settings.template.read_text(), results, settings.template.parent)
    atomic_write(settings.output, lambda tmp: tmp.write_text(text))
    print(f"wrote {settings.data_dir / 'results.json'} and {settings.output}")


if __name__ == "__main__":
    main(cli(ReportSettings, "experiments.report"))
