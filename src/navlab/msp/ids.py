"""MSP message ids used by navlab (Cleanflight numbering, shared by Pluto's Magis firmware)."""

from __future__ import annotations

from enum import IntEnum

__all__ = ["MspId", "PlutoCommand", "PlutoCommandStatus"]


class MspId(IntEnum):
    """MSP v1 message ids.

    ``FLIGHT_STATUS`` (255) exists only in Magis; Betaflight uses 255 to tunnel MSP v2
    inside v1 frames.
    """

    API_VERSION = 1
    FC_VARIANT = 2
    FC_VERSION = 3
    BOARD_INFO = 4
    BUILD_INFO = 5
    STATUS = 101
    RAW_IMU = 102
    MOTOR = 104
    RC = 105
    ATTITUDE = 108
    ALTITUDE = 109
    ANALOG = 110
    MAX_ALT = 123
    COMMAND = 124
    SET_RAW_RC = 200
    ACC_CALIBRATION = 205
    MAG_CALIBRATION = 206
    SET_MOTOR = 214
    SET_COMMAND = 217
    SET_MAX_ALT = 218
    SET_ACC_TRIM = 239
    ACC_TRIM = 240
    EEPROM_WRITE = 250
    DEBUG = 254
    FLIGHT_STATUS = 255


class PlutoCommand(IntEnum):
    """Codes of MSP_SET_COMMAND (217) in Magis/MagisV2 ``command/command.h``."""

    NONE = 0
    TAKE_OFF = 1
    LAND = 2
    BACK_FLIP = 3
    FRONT_FLIP = 4
    RIGHT_FLIP = 5
    LEFT_FLIP = 6


class PlutoCommandStatus(IntEnum):
    """Status byte of MSP_COMMAND (124): progress of the current command."""

    FINISHED = 0
    RUNNING = 1
    ABORTED = 2
