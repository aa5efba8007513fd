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
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import ClassVar, Final, Self

from navlab.msp.errors import MspDecodeError, MspEncodeError
from navlab.msp.framing import encode
from navlab.msp.ids import MspId, PlutoCommand, PlutoCommandStatus
from navlab.msp.rc import RcCommand
from navlab.msp.variants import FirmwareVariant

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

_DECIDEG: Final = math.pi / 1800.0
_DEG: Final = math.pi / 180.0
V = FirmwareVariant


def _need(payload: bytes, size: int, name: str, *, at_least: bool = False) -> None:
    ok = len(payload) >= size if at_least else len(payload) == size
    if not ok:
        rule = "at least " if at_least else ""
        raise MspDecodeError(f"MSP_{name} payload must be {rule}{size} bytes, got {len(payload)}")


def _i16(value: float, name: str) -> int:
    iv = round(value)
    if not -32768 <= iv <= 32767:
        raise MspEncodeError(f"{name}={value} does not fit int16 on the wire")
    return iv


def _u(value: float, bits: int, name: str) -> int:
    iv = round(value)
    if not 0 <= iv < (1 << bits):
        raise MspEncodeError(f"{name}={value} does not fit u{bits} on the wire")
    return iv


def _ascii(text: str, name: str) -> bytes:
    try:
        return text.encode("ascii")
    except UnicodeEncodeError as err:
        raise MspEncodeError(f"{name}={text!r} is not ASCII, as MSP strings must be") from err


class Message:
    """Base of catalogue messages: an id and a payload codec."""

    __slots__ = ()
    ID: ClassVar[MspId]

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        """Decode a payload (raises :class:`MspDecodeError` on a bad layout)."""
        raise NotImplementedError

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        """Encode to the payload this firmware variant sends."""
        raise NotImplementedError


class _Empty(Message):
    __slots__ = ()

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 0, cls.ID.name)
        return cls()

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return b""


# -- identity --------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ApiVersion(Message):
    """MSP_API_VERSION: protocol version and API major.minor (Magis 0 / 2.0)."""

    ID: ClassVar[MspId] = MspId.API_VERSION
    protocol: int
    major: int
    minor: int

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 3, "API_VERSION", at_least=True)
        return cls(payload[0], payload[1], payload[2])

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return bytes(
            (
                _u(self.protocol, 8, "protocol"),
                _u(self.major, 8, "major"),
                _u(self.minor, 8, "minor"),
            )
        )


@dataclass(frozen=True, slots=True)
class FcVariant(Message):
    """MSP_FC_VARIANT: firmware identifier (``MAGIS``, ``MAGIS V2``, ``BTFL``, ``INAV``)."""

    ID: ClassVar[MspId] = MspId.FC_VARIANT
    identifier: str

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        return cls(payload.decode("ascii", errors="replace"))

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return _ascii(self.identifier, "identifier")

    @property
    def variant(self) -> FirmwareVariant:
        """The firmware family this identifier names."""
        return FirmwareVariant.from_identifier(self.identifier)


@dataclass(frozen=True, slots=True)
class FcVersion(Message):
    """MSP_FC_VERSION: firmware version major.minor.patch."""

    ID: ClassVar[MspId] = MspId.FC_VERSION
    major: int
    minor: int
    patch: int

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 3, "FC_VERSION")
        return cls(payload[0], payload[1], payload[2])

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return bytes(
            (_u(self.major, 8, "major"), _u(self.minor, 8, "minor"), _u(self.patch, 8, "patch"))
        )

    def __str__(self) -> str:
        return f"{self.major}.{self.minor}.{self.patch}"


@dataclass(frozen=True, slots=True)
class BoardInfo(Message):
    """MSP_BOARD_INFO: board identifier and hardware revision.

    Magis sends ``u16 length`` + name + ``u16`` revision; Betaflight four name bytes,
    ``u16`` revision and more fields, kept raw in ``extra``.
    """

    ID: ClassVar[MspId] = MspId.BOARD_INFO
    identifier: str
    hardware_revision: int = 0
    extra: bytes = b""

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        if variant.is_pluto:
            _need(payload, 4, "BOARD_INFO", at_least=True)
            (length,) = struct.unpack_from("<H", payload)
            _need(payload, 4 + length, "BOARD_INFO", at_least=True)
            name = payload[2 : 2 + length]
            (rev,) = struct.unpack_from("<H", payload, 2 + length)
            return cls(name.decode("ascii", errors="replace"), rev, payload[4 + length :])
        _need(payload, 6, "BOARD_INFO", at_least=True)
        (rev,) = struct.unpack_from("<H", payload, 4)
        return cls(payload[:4].decode("ascii", errors="replace"), rev, payload[6:])

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        name = _ascii(self.identifier, "identifier")
        rev = struct.pack("<H", _u(self.hardware_revision, 16, "hardware_revision"))
        if variant.is_pluto:
            return struct.pack("<H", len(name)) + name + rev + self.extra
        if len(name) != 4:
            raise MspEncodeError(f"board identifier must be 4 characters, got {self.identifier!r}")
        return name + rev + self.extra


@dataclass(frozen=True, slots=True)
class BuildInfo(Message):
    """MSP_BUILD_INFO: build date (11 chars), time (8) and git revision (7)."""

    ID: ClassVar[MspId] = MspId.BUILD_INFO
    date: str
    time: str
    git: str

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 26, "BUILD_INFO", at_least=True)

        def text(raw: bytes) -> str:
            return raw.decode("ascii", errors="replace")

        return cls(text(payload[:11]), text(payload[11:19]), text(payload[19:26]))

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        parts = [("date", self.date, 11), ("time", self.time, 8), ("git", self.git, 7)]
        return b"".join(_ascii(text, name)[:n].ljust(n, b"\x00") for name, text, n in parts)


# -- state -----------------------------------------------------------------------------
_STATUS: Final = struct.Struct("<HHHIB")
SENSOR_ACC, SENSOR_BARO, SENSOR_MAG = 1, 2, 4
FSI_CRASH, FSI_LOW_BATTERY, FSI_LOW_BATTERY_IN_FLIGHT, FSI_SIGNAL_LOSS = 2, 3, 4, 5
FSI_NOT_OK_TO_ARM, FSI_OK_TO_ARM, FSI_ARMED = 6, 7, 8


def _magis_box_bits(sensors: int) -> dict[str, int]:
    """STATUS flag bit of each box for a Magis build with these sensors (mspInit order)."""
    order = ["ARM"]
    if sensors & SENSOR_ACC:
        order += ["ANGLE", "HORIZON"]
    if sensors & SENSOR_BARO:
        order.append("BARO")
    if sensors & SENSOR_MAG:
        order += ["MAG", "HEADFREE", "HEADADJ"]
    return {name: bit for bit, name in enumerate(order)}


@dataclass(frozen=True, slots=True)
class Status(Message):
    """MSP_STATUS: armed state, active modes, sensors.

    Attributes
    ----------
    cycle_time_s : float or None
        Control-loop period, s (Betaflight, INAV; Magis sends flight indicators instead).
    indicators : int or None
        Magis flight-indicator bit field (crash, low battery, signal loss, OK to arm,
        armed), bit numbers ``FSI_*``.
    i2c_errors : int
    sensors : int
        Bit field: 1 ACC, 2 BARO, 4 MAG, 8 GPS, 16 sonar/rangefinder.
    box_flags : int
        Active boxes, one bit per box of the firmware's own box list.
    profile : int
    extra : bytes
        Trailing Betaflight fields, kept raw.
    variant : FirmwareVariant
        Which firmware sent it (decides the meaning of the bits).
    """

    ID: ClassVar[MspId] = MspId.STATUS
    cycle_time_s: float | None
    indicators: int | None
    i2c_errors: int
    sensors: int
    box_flags: int
    profile: int = 0
    extra: bytes = b""
    variant: FirmwareVariant = V.MAGIS

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 11, "STATUS", at_least=True)
        word0, i2c, sensors, flags, profile = _STATUS.unpack_from(payload)
        if variant.is_pluto:
            return cls(None, word0, i2c, sensors, flags, profile, payload[11:], variant)
        return cls(word0 * 1e-6, None, i2c, sensors, flags, profile, payload[11:], variant)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        if variant.is_pluto:
            word0 = _u(self.indicators or 0, 16, "indicators")
        else:
            word0 = _u((self.cycle_time_s or 0.0) * 1e6, 16, "cycle_time_us")
        return (
            _STATUS.pack(
                word0,
                _u(self.i2c_errors, 16, "i2c_errors"),
                _u(self.sensors, 16, "sensors"),
                _u(self.box_flags, 32, "box_flags"),
                _u(self.profile, 8, "profile"),
            )
            + self.extra
        )

    def _box(self, name: str) -> bool | None:
        if self.variant.is_pluto:
            bit = _magis_box_bits(self.sensors).get(name)
        elif name == "ARM":
            bit = 0
        elif name in ("ANGLE", "HORIZON") and self.sensors & SENSOR_ACC:
            bit = 1 if name == "ANGLE" else 2
        else:
            bit = None
        return None if bit is None else bool(self.box_flags >> bit & 1)

    @property
    def armed(self) -> bool:
        """The motors are armed."""
        return bool(self._box("ARM"))

    @property
    def angle_mode(self) -> bool | None:
        """Self-levelling angle mode is active (None if the bit layout is unknown)."""
        return self._box("ANGLE")

    @property
    def alt_hold(self) -> bool | None:
        """Altitude hold (BARO box) is active; None where the firmware has no such box."""
        return self._box("BARO")

    @property
    def mag_hold(self) -> bool | None:
        """Magnetic heading hold is active."""
        return self._box("MAG")

    @property
    def headfree(self) -> bool | None:
        """Headfree mode is active."""
        return self._box("HEADFREE")

    def indicator(self, bit: int) -> bool | None:
        """One Magis flight indicator (``FSI_*`` bit), None on other firmware."""
        return None if self.indicators is None else bool(self.indicators >> bit & 1)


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
class MaxAlt(Message):
    """MSP_MAX_ALT (Pluto): altitude-hold ceiling, m (wire u16 cm, unit unverified)."""

    ID: ClassVar[MspId] = MspId.MAX_ALT
    max_altitude_m: float

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 2, cls.ID.name)
        return cls(struct.unpack("<H", payload)[0] / 100.0)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack("<H", _u(self.max_altitude_m * 100.0, 16, "max_altitude_cm"))


@dataclass(frozen=True, slots=True)
class SetMaxAlt(MaxAlt):
    """MSP_SET_MAX_ALT (Pluto): set the altitude-hold ceiling, m."""

    ID: ClassVar[MspId] = MspId.SET_MAX_ALT


@dataclass(frozen=True, slots=True)
class CommandState(Message):
    """MSP_COMMAND (Pluto): the running take-off/land/flip command and its status."""

    ID: ClassVar[MspId] = MspId.COMMAND
    command: int
    status: int

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 3, "COMMAND")
        command, status = struct.unpack("<HB", payload)
        return cls(command, status)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack("<HB", _u(self.command, 16, "command"), _u(self.status, 8, "status"))

    @property
    def running(self) -> bool:
        """A command is in progress."""
        return self.command != PlutoCommand.NONE and self.status == PlutoCommandStatus.RUNNING


@dataclass(frozen=True, slots=True)
class FlightStatus(Message):
    """MSP_FLIGHT_STATUS (Pluto): one-hot code of the highest-priority flight state."""

    ID: ClassVar[MspId] = MspId.FLIGHT_STATUS
    bits: int

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 2, "FLIGHT_STATUS")
        return cls(struct.unpack("<H", payload)[0])

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack("<H", _u(self.bits, 16, "bits"))


@dataclass(frozen=True, slots=True)
class AccTrim(Message):
    """MSP_ACC_TRIM: accelerometer level trims, rad (wire int16 0.1°, pitch then roll)."""

    ID: ClassVar[MspId] = MspId.ACC_TRIM
    pitch_rad: float
    roll_rad: float

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        _need(payload, 4, cls.ID.name)
        pitch, roll = struct.unpack("<2h", payload)
        return cls(pitch * _DECIDEG, roll * _DECIDEG)

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack(
            "<2h", _i16(self.pitch_rad / _DECIDEG, "pitch"), _i16(self.roll_rad / _DECIDEG, "roll")
        )


@dataclass(frozen=True, slots=True)
class SetAccTrim(AccTrim):
    """MSP_SET_ACC_TRIM: store level trims (persist with :class:`EepromWrite`)."""

    ID: ClassVar[MspId] = MspId.SET_ACC_TRIM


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


# -- commands to the flight controller -------------------------------------------------
@dataclass(frozen=True, slots=True)
class SetRawRc(Message):
    """MSP_SET_RAW_RC: RC channels in wire order (roll, pitch, throttle, yaw, AUX1..), µs."""

    ID: ClassVar[MspId] = MspId.SET_RAW_RC
    channels_us: tuple[int, ...]

    @classmethod
    def of(cls, rc: RcCommand) -> SetRawRc:
        """The frame that sends ``rc``."""
        return cls(rc.channels)

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        if len(payload) % 2:
            raise MspDecodeError(
                f"MSP_SET_RAW_RC payload must have an even length, got {len(payload)}"
            )
        return cls(struct.unpack(f"<{len(payload) // 2}H", payload))

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack(
            f"<{len(self.channels_us)}H", *(_u(c, 16, "channel") for c in self.channels_us)
        )

    def command(self) -> RcCommand:
        """As an :class:`RcCommand` (raises if a channel is outside 1000..2000)."""
        return RcCommand.from_channels(self.channels_us)


@dataclass(frozen=True, slots=True)
class SetCommand(Message):
    """MSP_SET_COMMAND (Pluto): take-off, land or flip (:class:`~navlab.msp.ids.PlutoCommand`).

    Sent as a u16; the firmware uses the low byte. One-byte payloads are accepted.
    """

    ID: ClassVar[MspId] = MspId.SET_COMMAND
    command: int

    @classmethod
    def from_payload(cls, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Self:
        if len(payload) not in (1, 2):
            raise MspDecodeError(
                f"MSP_SET_COMMAND payload must be 1 or 2 bytes, got {len(payload)}"
            )
        return cls(payload[0])

    def to_payload(self, variant: FirmwareVariant = V.MAGIS) -> bytes:
        return struct.pack("<H", _u(self.command, 8, "command"))


@dataclass(frozen=True, slots=True)
class AccCalibration(_Empty):
    """MSP_ACC_CALIBRATION: level the accelerometer (accepted only while disarmed)."""

    ID: ClassVar[MspId] = MspId.ACC_CALIBRATION


@dataclass(frozen=True, slots=True)
class MagCalibration(_Empty):
    """MSP_MAG_CALIBRATION: start a compass calibration (only while disarmed)."""

    ID: ClassVar[MspId] = MspId.MAG_CALIBRATION


@dataclass(frozen=True, slots=True)
class EepromWrite(_Empty):
    """MSP_EEPROM_WRITE: persist settings (refused while armed)."""

    ID: ClassVar[MspId] = MspId.EEPROM_WRITE


@dataclass(frozen=True, slots=True)
class RawMessage:
    """A message navlab has no decoder for (or one whose id means something else here)."""

    cmd: int
    payload: bytes


_ALL: Final[tuple[type[Message], ...]] = (
    ApiVersion,
    FcVariant,
    FcVersion,
    BoardInfo,
    BuildInfo,
    Status,
    RawImu,
    Motor,
    RcChannels,
    Attitude,
    Altitude,
    Analog,
    MaxAlt,
    CommandState,
    SetRawRc,
    AccCalibration,
    MagCalibration,
    SetCommand,
    SetMaxAlt,
    SetAccTrim,
    AccTrim,
    EepromWrite,
    Debug,
    FlightStatus,
)
CATALOGUE: Final[dict[int, type[Message]]] = {int(cls.ID): cls for cls in _ALL}
"""Message class by id."""

_PLUTO_ONLY: Final = frozenset(
    {MspId.MAX_ALT, MspId.COMMAND, MspId.SET_COMMAND, MspId.SET_MAX_ALT, MspId.FLIGHT_STATUS}
)


def decode(cmd: int, payload: bytes, variant: FirmwareVariant = V.MAGIS) -> Message | RawMessage:
    """Decode one payload by id for this firmware variant.

    Ids that navlab does not know, or that mean something else on this variant
    (Pluto-only ids on Betaflight), come back as :class:`RawMessage`.

    Raises
    ------
    MspDecodeError
        If the payload does not match the layout of a known message.
    """
    cls = CATALOGUE.get(cmd)
    if cls is None or (cmd in _PLUTO_ONLY and variant not in (V.MAGIS, V.MAGIS_V2, V.UNKNOWN)):
        return RawMessage(cmd, bytes(payload))
    return cls.from_payload(bytes(payload), variant)


def request_frame(cmd: int | MspId) -> bytes:
    """The empty MSP v1 request that asks for message ``cmd``."""
    return encode(int(cmd))


_RC_FRAME: Final = struct.Struct("<3sBB8HB")


def rc_frame(rc: RcCommand) -> bytes:
    """The MSP_SET_RAW_RC request for ``rc``: the hot path of the RC stream.

    Same bytes as ``command_frame(SetRawRc.of(rc))``; the XOR of the payload bytes
    is computed on the eight u16 channels at once (low byte ⊕ high byte of their XOR).

    Examples
    --------
    >>> rc_frame(RcCommand(throttle=1500, aux1=1200, aux3=1500, aux4=1200)).hex()[-6:]
    'b004ea'
    """
    c = rc.channels
    x = c[0] ^ c[1] ^ c[2] ^ c[3] ^ c[4] ^ c[5] ^ c[6] ^ c[7]
    check = (x & 0xFF) ^ (x >> 8) ^ 16 ^ 200
    return _RC_FRAME.pack(b"$M<", 16, 200, *c, check)


def command_frame(message: Message, variant: FirmwareVariant = V.MAGIS) -> bytes:
    """The MSP v1 request frame carrying ``message`` to the flight controller."""
    return encode(int(message.ID), message.to_payload(variant))
