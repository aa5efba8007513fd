"""Telemetry messages: raw sensors, outputs and the firmware's estimates, in SI units.

MSP_RAW_IMU, MSP_MOTOR, MSP_RC, MSP_ATTITUDE, MSP_ALTITUDE, MSP_ANALOG and MSP_DEBUG.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import ClassVar, Self

from navlab.msp.errors import MspDecodeError, MspEncodeError
from navlab.msp.ids import MspId
from navlab.msp.messages._base import _DECIDEG, _DEG, Message, V, _i16, _need, _u
from navlab.msp.rc import RcCommand
from navlab.msp.variants import FirmwareVariant

__all__ = ["Altitude", "Analog", "Attitude", "Debug", "Motor", "RawImu", "RcChannels"]


@dataclass(frozen=True, slots=True)
class RawImu(Message):
    """MSP_RAW_IMU: raw sensor counts (scale factors differ per board; kept raw)."""

    ID: ClassVar[MspId] = MspId.RAW_IMU
    acc_raw: tuple[int, int, int]
    gyro_raw: tuple[int, int, int]
    mag_raw: tuple[int, int, int]

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 18, "RAW_IMU")
        v = struct.unpack("<9h", payload)
        return cls((v[0], v[1], v[2]), (v[3], v[4], v[5]), (v[6], v[7], v[8]))

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        values = [*self.acc_raw, *self.gyro_raw, *self.mag_raw]
        return struct.pack("<9h", *(_i16(x, "imu") for x in values))


@dataclass(frozen=True, slots=True)
class Motor(Message):
    """MSP_MOTOR: motor outputs, µs (8 channels)."""

    ID: ClassVar[MspId] = MspId.MOTOR
    motors_us: tuple[int, ...]

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        if len(payload) % 2:
            raise MspDecodeError(f"MSP_MOTOR payload must have an even length, got {len(payload)}")
        fmt = "h" if variant.is_pluto else "H"
        return cls(struct.unpack(f"<{len(payload) // 2}{fmt}", payload))

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        if variant.is_pluto:
            values = [_i16(m, "motors_us") for m in self.motors_us]
            return struct.pack(f"<{len(values)}h", *values)
        return struct.pack(
            f"<{len(self.motors_us)}H", *(_u(m, 16, "motors_us") for m in self.motors_us)
        )


@dataclass(frozen=True, slots=True)
class RcChannels(Message):
    """MSP_RC: the channels the firmware received, µs, in *its* reporting order.

    Use :meth:`command` for a wire-order :class:`~navlab.msp.rc.RcCommand`.
    """

    ID: ClassVar[MspId] = MspId.RC
    channels_us: tuple[int, ...]
    variant: FirmwareVariant = V.MAGIS

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        if len(payload) % 2:
            raise MspDecodeError(f"MSP_RC payload must have an even length, got {len(payload)}")
        return cls(struct.unpack(f"<{len(payload) // 2}H", payload), variant)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack(
            f"<{len(self.channels_us)}H", *(_u(c, 16, "channel") for c in self.channels_us)
        )

    def named(self) -> dict[str, int]:
        """Channels by name: roll, pitch, throttle, yaw, aux1.. (order fixed per variant)."""
        names = [*self.variant.rc_order, *(f"aux{i}" for i in range(1, len(self.channels_us) - 3))]
        return dict(zip(names, self.channels_us, strict=False))

    def command(self) -> RcCommand:
        """The first eight channels as an :class:`RcCommand` (wire order), clipped to 1000..2000."""
        order = ("roll", "pitch", "throttle", "yaw", "aux1", "aux2", "aux3", "aux4")
        values = {k: min(max(v, 1000), 2000) for k, v in self.named().items() if k in order}
        return RcCommand(**values)


@dataclass(frozen=True, slots=True)
class Attitude(Message):
    """MSP_ATTITUDE: the firmware's attitude estimate.

    Attributes
    ----------
    roll_rad, pitch_rad : float
        rad; wire 0.1°; roll > 0 right side down, pitch > 0 nose down.
    heading_rad : float
        rad; wire whole degrees, clockwise from north.
    """

    ID: ClassVar[MspId] = MspId.ATTITUDE
    roll_rad: float
    pitch_rad: float
    heading_rad: float

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 6, "ATTITUDE")
        roll, pitch, heading = struct.unpack("<3h", payload)
        return cls(roll * _DECIDEG, pitch * _DECIDEG, heading * _DEG)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack(
            "<3h",
            _i16(self.roll_rad / _DECIDEG, "roll"),
            _i16(self.pitch_rad / _DECIDEG, "pitch"),
            _i16(self.heading_rad / _DEG, "heading"),
        )


@dataclass(frozen=True, slots=True)
class Altitude(Message):
    """MSP_ALTITUDE: estimated altitude (m; wire int32 cm) and vertical speed (m/s; int16 cm/s).

    INAV appends the barometric altitude (``baro_altitude_m``).
    """

    ID: ClassVar[MspId] = MspId.ALTITUDE
    altitude_m: float
    vario_m_s: float
    baro_altitude_m: float | None = None

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        if len(payload) == 10:
            alt, vario, baro = struct.unpack("<ihi", payload)
            return cls(alt / 100.0, vario / 100.0, baro / 100.0)
        _need(payload, 6, "ALTITUDE")
        alt, vario = struct.unpack("<ih", payload)
        return cls(alt / 100.0, vario / 100.0)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        cm = round(self.altitude_m * 100.0)
        if not -(2**31) <= cm < 2**31:
            raise MspEncodeError(f"altitude_m={self.altitude_m} does not fit int32 cm")
        head = struct.pack("<ih", cm, _i16(self.vario_m_s * 100.0, "vario"))
        if self.baro_altitude_m is None:
            return head
        baro_cm = round(self.baro_altitude_m * 100.0)
        if not -(2**31) <= baro_cm < 2**31:
            raise MspEncodeError(f"baro_altitude_m={self.baro_altitude_m} does not fit int32 cm")
        return head + struct.pack("<i", baro_cm)


@dataclass(frozen=True, slots=True)
class Analog(Message):
    """MSP_ANALOG: battery and signal.

    Attributes
    ----------
    voltage_v : float
        Battery voltage, V.
    drawn_mah : int or None
        Charge drawn, mAh.
    rssi : int or None
        Received signal strength, 0..1023.
    current_a : float or None
        Current, A.
    remaining_mah : int or None
        Charge remaining, mAh (MagisV2).
    state_of_charge : float or None
        0..1 (MagisV2).
    battery_warning : int or None
        0 OK, 1 warning, 2 critical (MagisV2).
    """

    ID: ClassVar[MspId] = MspId.ANALOG
    voltage_v: float
    drawn_mah: int | None = None
    rssi: int | None = None
    current_a: float | None = None
    remaining_mah: int | None = None
    state_of_charge: float | None = None
    battery_warning: int | None = None

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        n = len(payload)
        if (variant is V.MAGIS_V2 and n >= 10) or (variant is V.UNKNOWN and n == 10):
            mv, ma, drawn, remain, soc, warn = struct.unpack_from("<4HBB", payload)
            return cls(mv / 1000.0, drawn, None, ma / 1000.0, remain, soc / 100.0, warn)
        _need(payload, 7, "ANALOG", at_least=True)
        vbat, drawn, rssi, amps = struct.unpack_from("<BHHh", payload)
        if n >= 9 and variant is not V.MAGIS:
            (v_centi,) = struct.unpack_from("<H", payload, 7)
            return cls(v_centi / 100.0, drawn, rssi, amps / 100.0)
        return cls(vbat / 10.0, drawn, rssi, amps / 100.0)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        if variant is V.MAGIS_V2:
            return struct.pack(
                "<4HBB",
                _u(self.voltage_v * 1000.0, 16, "voltage_mv"),
                _u((self.current_a or 0.0) * 1000.0, 16, "current_ma"),
                _u(self.drawn_mah or 0, 16, "drawn_mah"),
                _u(self.remaining_mah or 0, 16, "remaining_mah"),
                _u((self.state_of_charge or 0.0) * 100.0, 8, "state_of_charge"),
                _u(self.battery_warning or 0, 8, "battery_warning"),
            )
        if variant is V.BETAFLIGHT:  # msp.c: (centivolts + 5) / 10
            decivolts = (_u(self.voltage_v * 100.0, 16, "voltage_cv") + 5) // 10
        else:
            decivolts = _u(self.voltage_v * 10.0, 16, "voltage_dv")
        head = struct.pack(
            "<BHHh",
            min(decivolts, 255),
            _u(self.drawn_mah or 0, 16, "drawn_mah"),
            _u(self.rssi or 0, 16, "rssi"),
            _i16((self.current_a or 0.0) * 100.0, "current_ca"),
        )
        if variant is V.BETAFLIGHT:
            return head + struct.pack("<H", _u(self.voltage_v * 100.0, 16, "voltage_cv"))
        return head


@dataclass(frozen=True, slots=True)
class Debug(Message):
    """MSP_DEBUG: firmware debug values (int16)."""

    ID: ClassVar[MspId] = MspId.DEBUG
    values: tuple[int, ...]

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        if len(payload) % 2:
            raise MspDecodeError(f"MSP_DEBUG payload must have an even length, got {len(payload)}")
        return cls(struct.unpack(f"<{len(payload) // 2}h", payload))

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack(f"<{len(self.values)}h", *(_i16(v, "debug") for v in self.values))
