"""Fill the report from the data with Jinja2: ``paper/report.md.j2`` → ``paper/report.md``.

A template sees the keys of ``data/results.json`` (the merge of every ``data/<name>/results.json``)
as variables, a key before a dict method (``x.values`` is ``x["values"]``), a missing one an
error; ``{{ x|fmt(".2f") }}`` formats a number. Each ``paper/sections/NN_<name>.md.j2`` is a
section, included in the order of the file names. ``{{ table("fig1.surfaces") }}`` is the
Markdown of ``surfaces(results)`` in ``experiments/fig1/tables.py`` (or in the single-module
``experiments/<name>.py``), a DataFrame of cells written as text.
"""

import importlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import pandas as pd
import tyro

from experiments.paths import REPO_ROOT
from horde.provenance import atomic_write, atomic_write_json

PAPER = REPO_ROOT / "paper"


def markdown(frame: pd.DataFrame) -> str:
    """``frame`` as a GitHub Markdown table; its cells must be text (or ints) without ``|`` or a
    line break, and are never re-parsed."""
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
    main(tyro.cli(ReportSettings, prog="python -m experiments.report"))
