"""Where the experiments read and write, relative to this checkout (never the working directory).

``REPO_ROOT`` is the folder holding ``experiments/``; every default output path of an experiment
is built from it, and the vendored Critterbot log is read from ``CRITTERBOT_LOG``. Read that log
only through :func:`horde.logs.critterbot.read_critterbot_log` (the library's validating reader,
re-exported here: one reader for nexting and critterbot).
"""

from __future__ import annotations

from pathlib import Path

from horde.logs.critterbot import read_critterbot_log

__all__ = ["CRITTERBOT_LOG", "DATA_DIR", "FIGURES_DIR", "REPO_ROOT", "read_critterbot_log"]

REPO_ROOT = Path(__file__).resolve().parent.parent
DATA_DIR = REPO_ROOT / "data"
FIGURES_DIR = REPO_ROOT / "figures"
CRITTERBOT_LOG = DATA_DIR / "raw" / "critterbot" / "wandering-2010-10-05.crtrlog.gz"
"""the real Critterbot log (rlpark's wandering.crtrlog, see data/raw/critterbot/README.md)"""
