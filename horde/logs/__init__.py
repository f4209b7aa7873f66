"""The log side of horde: robot logs (:mod:`~horde.logs.format`), Critterbot logs
(:mod:`~horde.logs.critterbot`), the time-to-stop demon learnt from a log
(:mod:`~horde.logs.demon`) and ``python -m horde.logs.replay LOG`` over them."""

from horde.logs.critterbot import critterbot_wheel_log, read_critterbot_log
from horde.logs.demon import (
    ReplayResult,
    StoppingTimes,
    empirical_stopping_times,
    estimate_behaviour_probabilities,
    learn_stopping_demon,
    stopping_steps,
    velocity_levels,
)
from horde.logs.format import LogFormatError, RobotLog, read_log, write_log

__all__ = [
    "LogFormatError",
    "ReplayResult",
    "RobotLog",
    "StoppingTimes",
    "critterbot_wheel_log",
    "empirical_stopping_times",
    "estimate_behaviour_probabilities",
    "learn_stopping_demon",
    "read_critterbot_log",
    "read_log",
    "stopping_steps",
    "velocity_levels",
    "write_log",
]
