"""The time-to-stop demon on a real robot's log: each wheel of the Critterbot ``wandering`` log,
converted to the :mod:`horde.logs` format and replayed (``python -m experiments.critterbot``)."""

from experiments.critterbot.run import CritterbotSettings, convert, main

__all__ = ["CritterbotSettings", "convert", "main"]
