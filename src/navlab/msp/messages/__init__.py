"""The MSP message catalogue: typed payloads with SI units out, firmware units inside.

Every message is a frozen dataclass with its id in ``ID``, a
``from_payload(payload, variant)`` class method and a ``to_payload(variant)``
method; :func:`decode` picks the class by id. Units on the wire and in the
fields:

=================  =====================================  ==========================
message            wire                                    field
=================  =====================================  ==========================
ATTITUDE           roll/pitch 0.1°, heading 1°             rad
ALTITUDE           int32 cm, int16 cm/s                    m, m/s
ANALOG             0.1 V / mV / 0.01 V, 0.01 A, mAh       V, A, mAh (unit in name)
ACC_TRIM           int16 0.1°                              rad
STATUS             cycle time µs                           s
=================  =====================================  ==========================

Attitude signs are the firmware's: roll > 0 right side down, pitch > 0 nose down,
heading clockwise from north.

The classes live in private modules by kind (``_identity``, ``_status``, ``_telemetry``,
``_settings``, ``_commands``; their base and payload helpers in ``_base``), the catalogue,
:func:`decode` and the frame builders in ``_decode``; import them from here.
"""

from navlab.msp.messages._base import Message
from navlab.msp.messages._commands import (
    AccCalibration,
    EepromWrite,
    MagCalibration,
    SetCommand,
    SetRawRc,
)
from navlab.msp.messages._decode import (
    CATALOGUE,
    RawMessage,
    command_frame,
    decode,
    rc_frame,
    request_frame,
)
from navlab.msp.messages._identity import ApiVersion, BoardInfo, BuildInfo, FcVariant, FcVersion
from navlab.msp.messages._settings import AccTrim, MaxAlt, SetAccTrim, SetMaxAlt
from navlab.msp.messages._status import FSI_ARMED as FSI_ARMED
from navlab.msp.messages._status import FSI_CRASH as FSI_CRASH
from navlab.msp.messages._status import FSI_LOW_BATTERY as FSI_LOW_BATTERY
from navlab.msp.messages._status import FSI_LOW_BATTERY_IN_FLIGHT as FSI_LOW_BATTERY_IN_FLIGHT
from navlab.msp.messages._status import FSI_NOT_OK_TO_ARM as FSI_NOT_OK_TO_ARM
from navlab.msp.messages._status import FSI_OK_TO_ARM as FSI_OK_TO_ARM
from navlab.msp.messages._status import FSI_SIGNAL_LOSS as FSI_SIGNAL_LOSS
from navlab.msp.messages._status import SENSOR_ACC as SENSOR_ACC
from navlab.msp.messages._status import SENSOR_BARO as SENSOR_BARO
from navlab.msp.messages._status import SENSOR_MAG as SENSOR_MAG
from navlab.msp.messages._status import CommandState, FlightStatus, Status
from navlab.msp.messages._telemetry import (
    Altitude,
    Analog,
    Attitude,
    Debug,
    Motor,
    RawImu,
    RcChannels,
)

__all__ = [
    "CATALOGUE",
    "AccCalibration",
    "AccTrim",
    "Altitude",
    "Analog",
    "ApiVersion",
    "Attitude",
    "BoardInfo",
    "BuildInfo",
    "CommandState",
    "Debug",
    "EepromWrite",
    "FcVariant",
    "FcVersion",
    "FlightStatus",
    "MagCalibration",
    "MaxAlt",
    "Message",
    "Motor",
    "RawImu",
    "RawMessage",
    "RcChannels",
    "SetAccTrim",
    "SetCommand",
    "SetMaxAlt",
    "SetRawRc",
    "Status",
    "command_frame",
    "decode",
    "rc_frame",
    "request_frame",
]
