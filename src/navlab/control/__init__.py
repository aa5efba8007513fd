"""Control: PID loops, the position controller that turns positions into RC sticks, timing.

:class:`Pid` is one loop on timestamped samples (2-DOF, filtered derivative on the
measurement, anti-windup, bumpless); :class:`PositionController` runs three of them
in the world frame and maps their demands to a Pluto's sticks (tilt limit, heading
rotation, the altitude-hold deadband); :func:`sample_time_s` is the paper's loop
sample-time budget. Nothing here imports the simulator or keeps a clock.
"""

from navlab.control.pid import Pid, PidGains, PidTerms
from navlab.control.position import (
    ControllerConfig,
    ControlOutput,
    PositionController,
    ThrottleMode,
)
from navlab.control.sample_time import SampleTime, sample_time_s

__all__ = [
    "ControlOutput",
    "ControllerConfig",
    "Pid",
    "PidGains",
    "PidTerms",
    "PositionController",
    "SampleTime",
    "ThrottleMode",
    "sample_time_s",
]
