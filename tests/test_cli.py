"""Every experiment's command line: usage `python -m experiments.<name>`, help in paragraphs."""

from __future__ import annotations

import contextlib
import io

import pytest
from tyro import _docstrings

from experiments.common.cli import cli, join_lines
from experiments.critterbot.run import CritterbotSettings
from experiments.curiosity.plot import PlotSettings as CuriosityPlotSettings
from experiments.curiosity.settings import StudySettings
from experiments.fig1.plot import PlotSettings as Fig1PlotSettings
from experiments.fig1.settings import Fig1Settings
from experiments.many_questions.plot import PlotSettings as ManyQuestionsPlotSettings
from experiments.many_questions.settings import ManyQuestionsSettings
from experiments.nexting.plot import NextingPlotSettings
from experiments.nexting.run import NextingSettings
from experiments.report import ReportSettings
from experiments.soak.settings import SoakSettings

COMMANDS = [
    (Fig1Settings, "experiments.fig1"),
    (Fig1PlotSettings, "experiments.fig1.plot"),
    (StudySettings, "experiments.curiosity"),
    (CuriosityPlotSettings, "experiments.curiosity.plot"),
    (NextingSettings, "experiments.nexting"),
    (NextingPlotSettings, "experiments.nexting.plot"),
    (CritterbotSettings, "experiments.critterbot"),
    (ManyQuestionsSettings, "experiments.many_questions"),
    (ManyQuestionsPlotSettings, "experiments.many_questions.plot"),
    (ReportSettings, "experiments.report"),
    (SoakSettings, "experiments.soak"),
]


@pytest.mark.parametrize(("settings", "module"), COMMANDS)
def test_help_shows_the_module_command(settings: type, module: str) -> None:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as stop:
        cli(settings, module, args=["--help"])
    assert stop.value.code == 0
    assert out.getvalue().startswith(f"usage: python -m {module} ")


def test_field_docstrings_become_paragraphs_not_broken_lines() -> None:
    text = "part, so\n    b(STOP|s) ≥ ε/2 and\n    ‖Δθ‖ is small\n\n    - an item\n    - another"
    assert join_lines(text) == "part, so b(STOP|s) ≥ ε/2 and ‖Δθ‖ is small\n\n- an item\n- another"
    # the help tyro shows for a field whose docstring spans three source lines: one paragraph
    helptext = _docstrings.get_field_docstring(Fig1Settings, "alpha", ())
    assert helptext is not None and "\n" not in helptext
    assert "bias the estimate of an aliased state" in helptext
