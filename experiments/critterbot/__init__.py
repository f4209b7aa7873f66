"""The time-to-stop demon on a real robot's log: the Critterbot ``wandering`` log, replayed.

    python -m experiments.critterbot [--help]

(modules: ``run``, the conversion and the replay; ``tables``, the report's table)

Converts each wheel of the real Critterbot log (``data/raw/critterbot/``, 100 Hz; see its
README) to the log format of :mod:`horde.logs` and replays it (:mod:`horde.logs.replay`):

* ``time_s`` = (LocalTime − first LocalTime) / 1000, after the header rows (PowerSource < 0)
  are dropped;
* ``velocity`` = MotorSpeedN × ``counts_per_s_per_unit`` (assumed: one firmware unit is about
  4 encoder clicks per 10 ms cycle, i.e. 400 counts/s, README), so the simulated wheel's level
  edges apply and the robot's cruise (15–18 units) reads level 7;
* ``action`` = ROTATE if MotorCommandN ≠ 0 else STOP (the log's commands are −20, 0, +20);
* ``behaviour_probability``: not recorded, so left empty, and the replay estimates it from the
  log's own counts (Laplace's rule) of (state, previous action, action): the wandering
  behaviour holds a command for many steps, so b(STOP|s) is near 1 once a stop has begun and
  near 0 before, and the plain per-state counts would make ρ grow without bound along a stop;
* no ``desired_mode`` (the wandering behaviour has none): every state has mode 0.

This is a demonstration that the pipeline runs on a real robot's data, not a reproduction of
Fig. 1: the robot never stops outright and is never suspended; its per-wheel stops are few and
happen while the other wheels may drag the stopping one; a step is 10 ms, not 100 ms. The
empirical stopping times come from the log's own STOP segments.
"""

from experiments.critterbot.run import CritterbotSettings, convert, main

__all__ = ["CritterbotSettings", "convert", "main"]
