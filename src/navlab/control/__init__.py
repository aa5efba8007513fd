"""Control: PID loops, the position controller that turns positions into RC sticks, timing.

:class:`Pid` is one loop on timestamped samples (2-DOF, filtered derivative on the
measurement, anti-windup, bumpless); :class:`PositionController` runs three of them
in the world frame and maps their demands to a Pluto's sticks (tilt limit, heading
rotation, the altitude-hold deadband); :func:`sample_time_s` is the paper's loop
sample-time budget; :mod:`~navlab.control.autotune` (relay + rule table),
:mod:`~navlab.control.identify` (a plant model fitted to the relay record),
:mod:`~navlab.control.design` (gains from that model) and
:mod:`~navlab.control.iterative` (the paper's iterative procedure) tune the gains,
:mod:`~navlab.control.experiments` flies the relay. Nothing
here imports the simulator or keeps a clock.
"""

from navlab.control.autotune import (
    RelayResult,
    SweepPoint,
    TuningRule,
    oscillation_growth,
    relay_analysis,
    rule_gains,
    ultimate_from_sweep,
)
from navlab.control.design import LoopMargins, h2_gains, loop_margins, simc_gains
from navlab.control.identify import PlantModel, fit_relay_model, simulate_plant
from navlab.control.iterative import (
    GainRange,
    IterativeConfig,
    IterativeResult,
    Trial,
    iterative_tune,
)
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
    "GainRange",
    "IterativeConfig",
    "IterativeResult",
    "LoopMargins",
    "Pid",
    "PidGains",
    "PidTerms",
    "PlantModel",
    "PositionController",
    "RelayResult",
    "SampleTime",
    "SweepPoint",
    "ThrottleMode",
    "Trial",
    "TuningRule",
    "fit_relay_model",
    "h2_gains",
    "iterative_tune",
    "loop_margins",
    "oscillation_growth",
    "relay_analysis",
    "rule_gains",
    "sample_time_s",
    "simc_gains",
    "simulate_plant",
    "ultimate_from_sweep",
]
