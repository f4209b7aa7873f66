"""The README's examples run, and print what they say they print."""

from __future__ import annotations

import contextlib
import io
import re

import pytest

from horde.provenance import REPO_ROOT

BLOCKS = re.findall(r"```python\n(.*?)```", (REPO_ROOT / "README.md").read_text(), flags=re.S)


def _run(code: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    return out.getvalue()


def test_readme_has_a_15_line_two_demon_example() -> None:
    assert BLOCKS, "README.md has no python example"
    assert len(BLOCKS[0].strip().splitlines()) <= 15


def test_readme_two_demon_example_learns_the_stopping_time() -> None:
    printed = _run(BLOCKS[0])
    first = float(re.findall(r"[-+0-9.e]+", printed)[0])
    assert abs(first - 7.0) < 0.1, printed


@pytest.mark.parametrize("index", range(1, len(BLOCKS)))
def test_other_readme_examples_run(index: int) -> None:
    _run(BLOCKS[index])


SH_BLOCKS = re.findall(r"```sh\n(.*?)```", (REPO_ROOT / "README.md").read_text(), flags=re.S)


def test_readme_replay_commands_parse(tmp_path) -> None:
    import shlex

    from horde.logs.replay import parse_args

    commands = [
        shlex.split(line.split("#")[0])
        for block in SH_BLOCKS
        for line in block.splitlines()
        if line.startswith("python -m horde.logs.replay")
    ]
    assert commands, "README.md shows no python -m horde.logs.replay command"
    for words in commands:
        args = words[3:]
        if args == ["--help"]:
            continue
        settings = parse_args(args)
        assert settings.log.name.startswith("my_robot.csv")


def test_readme_states_the_figures_budget_that_ci_enforces() -> None:
    ci = (REPO_ROOT / ".ci" / "run").read_text()
    budget_s = int(re.search(r"FIGURES_BUDGET_S=\$\{FIGURES_BUDGET_S:-(\d+)\}", ci).group(1))
    readme = " ".join((REPO_ROOT / "README.md").read_text().split())
    assert f"`make figures` runs in under {budget_s // 60} minutes on 2 cores" in readme
    assert "fails past that budget" in readme
