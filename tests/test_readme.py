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
