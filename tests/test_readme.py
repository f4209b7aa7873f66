"""The README's example runs and prints what it says it prints."""

from __future__ import annotations

import contextlib
import io
import re

from horde.provenance import REPO_ROOT


def test_readme_example_runs_and_learns_the_stopping_time() -> None:
    text = (REPO_ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has no python example"
    example = blocks[0]
    assert len(example.strip().splitlines()) <= 15
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(example, "README.md", "exec"), {})
    first = float(re.findall(r"[-+0-9.e]+", out.getvalue())[0])
    assert abs(first - 7.0) < 0.1, out.getvalue()
