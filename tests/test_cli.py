"""Every experiment's command line: usage `python -m experiments.<name>`, help that exits 0."""

from __future__ import annotations

import contextlib
import io

import pytest

from experiments.common.cli import cli
from experiments.critterbot.run import CritterbotSettings
from experiments.curiosity.plot import PlotSettings as CuriosityPlotSettings
from experiments.curiosity.settings import StudySettings
from experiments.fig1.plot import PlotSettings as Fig1PlotSettings
from experiments.fig1.run import Fig1Settings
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
