"""A simulated robot's stream written as a robot log (:mod:`horde.logs`), to replay it like a
real robot's."""

import numpy as np

from experiments.common.stream import DEFAULT_WHEEL, StreamRecord, WheelSettings
from horde.logs import RobotLog


def record_to_log(rec: StreamRecord, robot: int, wheel: WheelSettings = DEFAULT_WHEEL) -> RobotLog:
    """Robot ``robot`` of a simulated stream as a log (velocity in counts/s, b known).

    Row t holds the reading the state s_t was built from (0 at t = 0: the wheel starts at
    rest) and a_t, b(a_t|s_t), m_t; replaying it gives the stream's own first T − 1 updates.
    """
    n_steps, batch_size = rec.action.shape
    if not (isinstance(robot, int) and 0 <= robot < batch_size):
        raise ValueError(f"robot must be an int in 0..{batch_size - 1}; got {robot!r}")
    period = wheel.control_period_s
    velocity = np.zeros(n_steps)
    velocity[1:] = rec.ticks[:-1, robot] / period
    return RobotLog(
        time_s=np.arange(n_steps, dtype=np.float64) * period,
        velocity=velocity,
        action=rec.action[:, robot].astype(np.int64),
        behaviour_probability=rec.behaviour_probability[:, robot].astype(np.float64),
        desired_mode=rec.mode[:, robot].astype(np.int64),
        surface=tuple(rec.surface),
        metadata={
            "source": "horde simulator (experiments.common.stream)",
            "velocity_unit": "encoder counts per second",
            "control_period_s": repr(period),
            "robot": str(robot),
        },
    )
