"""Where the experiments read and write: this checkout, never the working directory. Read the
vendored Critterbot log only through :func:`~horde.logs.critterbot.read_critterbot_log`."""

from pathlib import Path

from horde.logs.critterbot import read_critterbot_log

__all__ = ["CRITTERBOT_LOG", "DATA_DIR", "FIGURES_DIR", "REPO_ROOT", "read_critterbot_log"]

REPO_ROOT = Path(__file__).resolve().parent.parent
DATA_DIR = REPO_ROOT / "data"
FIGURES_DIR = REPO_ROOT / "figures"
CRITTERBOT_LOG = DATA_DIR / "raw" / "critterbot" / "wandering-2010-10-05.crtrlog.gz"
"""the real Critterbot log (rlpark's wandering.crtrlog, see data/raw/critterbot/README.md)"""
