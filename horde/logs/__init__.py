"""The log side of horde: a robot's log on disk, and what the time-to-stop demon learns from it.

* :mod:`horde.logs.format`: the CSV robot-log format (read, validate, write);
* :mod:`horde.logs.critterbot`: a validating reader of Critterbot (RLPark ``.crtrlog``) logs;
* :mod:`horde.logs.demon`: the demon learnt from a log, and the log's own stopping times;
* :mod:`horde.logs.replay`: ``python -m horde.logs.replay LOG``, the command line over them.
"""

from horde.logs.critterbot import read_critterbot_log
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
    "empirical_stopping_times",
    "estimate_behaviour_probabilities",
    "learn_stopping_demon",
    "read_critterbot_log",
    "read_log",
    "stopping_steps",
    "velocity_levels",
    "write_log",
]
