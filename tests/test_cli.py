"""Every experiment's command line: usage `python -m experiments.<name>`, help that exits 0."""

from __future__ import annotations

import contextlib
import io
import runpy
import sys
import warnings

import pytest

COMMANDS = [
    "experiments.fig1",
    "experiments.fig1.plot",
    "experiments.fig1_full_speed",
    "experiments.fig1_full_speed.plot",
    "experiments.adaptation",
    "experiments.adaptation.plot",
    "experiments.stopping_curve",
    "experiments.stopping_curve.plot",
    "experiments.curiosity",
    "experiments.curiosity.plot",
    "experiments.curiosity_introspective",
    "experiments.curiosity_introspective.plot",
    "experiments.nexting",
    "experiments.nexting.plot",
    "experiments.critterbot",
    "experiments.many_questions",
    "experiments.many_questions.plot",
    "experiments.report",
    "experiments.soak",
    "experiments.aliasing",
    "experiments.aliasing.plot",
    "experiments.behaviour_regimes",
    "experiments.behaviour_regimes.plot",
]


@pytest.mark.parametrize("module", COMMANDS)
def test_help_shows_the_module_command(module: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """``python -m module --help``, run in this process as ``-m`` runs it."""
    monkeypatch.setattr(sys, "argv", [module, "--help"])
    out = io.StringIO()
    with (
        contextlib.redirect_stdout(out),
        pytest.raises(SystemExit) as stop,
        warnings.catch_warnings(),  # runpy's warning: a plot module may be imported already
    ):
        warnings.simplefilter("ignore", RuntimeWarning)
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    assert stop.value.code == 0
    assert out.getvalue().startswith(f"usage: python -m {module} ")
