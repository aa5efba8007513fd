"""A virtual Pluto: answers MSP v1 exactly as Magis firmware does, for a simulated drone.

One :class:`VirtualPluto` serves one connection to drone ``index`` of a
:class:`~navlab.sim.backend.DroneBackend`. Bytes in, reply bytes out: every request
gets its payload, every accepted command an empty ``$M>`` acknowledgement, and
unknown ids an empty ``$M!`` error. Like the firmware, it accepts only ``$M<``
frames of at most 64 bytes of payload (larger ones and MSP v2 are dropped
silently) and ignores bad checksums.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Final

from navlab.msp.errors import MspDecodeError
from navlab.msp.framing import encode
from navlab.msp.ids import MspId
from navlab.msp.messages import (
    AccTrim,
    Altitude,
    Analog,
    ApiVersion,
    Attitude,
    BoardInfo,
    BuildInfo,
    CommandState,
    Debug,
    FcVariant,
    FcVersion,
    FlightStatus,
    MaxAlt,
    Message,
    Motor,
    RawImu,
    RcChannels,
    SetAccTrim,
    SetCommand,
    SetMaxAlt,
    SetRawRc,
    Status,
)
from navlab.msp.parser import Parser
from navlab.msp.variants import FirmwareVariant
from navlab.sim.backend import DroneBackend, DroneReadout

__all__ = ["PlutoIdentity", "VirtualPluto"]

INBUF_SIZE: Final = 64
MAX_RC_CHANNELS: Final = 18
ACC_1G: Final = 512
_SENSORS: Final = 0b111  # ACC, BARO, MAG
# flight-indicator bits (runtime_config.h FlightStatus_e)
_FSI_CRASH, _FSI_LOW_BAT, _FSI_SIGNAL_LOSS, _FSI_NOT_OK, _FSI_OK, _FSI_ARMED = 2, 3, 5, 6, 7, 8
# MSP_FLIGHT_STATUS one-hot codes, newest Magis (App enum)
_APP_BIT: Final = {
    0: 0,
    1: 1,
    _FSI_CRASH: 6,
    _FSI_LOW_BAT: 8,
    4: 7,
    _FSI_SIGNAL_LOSS: 5,
    _FSI_NOT_OK: 4,
    _FSI_OK: 3,
    _FSI_ARMED: 2,
}


@dataclass(frozen=True, slots=True)
class PlutoIdentity:
    """What a virtual Pluto reports about itself (Magis on a Pluto X by default)."""

    variant: FirmwareVariant = FirmwareVariant.MAGIS
    api: ApiVersion = field(default_factory=lambda: ApiVersion(0, 2, 0))
    version: FcVersion = field(default_factory=lambda: FcVersion(2, 0, 0))
    board: str = "PRIMUSX"
    build: BuildInfo = field(
        default_factory=lambda: BuildInfo("Jan 22 2025", "12:00:00", "navlab0")
    )


def _indicators(r: DroneReadout) -> int:
    bits = 0
    if r.crashed:
        bits |= 1 << _FSI_CRASH
    if r.low_battery:
        bits |= 1 << _FSI_LOW_BAT
    if r.signal_loss:
        bits |= 1 << _FSI_SIGNAL_LOSS
    bits |= 1 << (_FSI_OK if r.ok_to_arm else _FSI_NOT_OK)
    if r.armed:
        bits |= 1 << _FSI_ARMED
    return bits


def _box_flags(r: DroneReadout) -> int:
    # bit order of mspInit for ACC+BARO+MAG: ARM, ANGLE, HORIZON, BARO, MAG, HEADFREE
    flags = 0
    if r.armed:
        flags |= 1 | 1 << 1
        flags |= (1 << 3) if r.alt_hold else 0
        flags |= (1 << 4) if r.mag_hold else 0
        flags |= (1 << 5) if r.headfree else 0
    return flags


class VirtualPluto:
    """The MSP endpoint of one simulated Pluto.

    Parameters
    ----------
    backend : DroneBackend
        The simulated drones.
    index : int
        Which drone this endpoint speaks for.
    identity : PlutoIdentity, optional
    """

    def __init__(
        self, backend: DroneBackend, index: int, identity: PlutoIdentity | None = None
    ) -> None:
        if not 0 <= index < backend.n:
            raise ValueError(f"drone index {index} outside 0..{backend.n - 1}")
        self.backend = backend
        self.index = index
        self.identity = identity or PlutoIdentity()
        self.parser = Parser(max_payload=255)
        self.requests = 0
        self.errors = 0
        self._max_alt_m = 5.0

    def handle(self, data: bytes) -> bytes:
        """Process received bytes; return the bytes the firmware sends back."""
        out: list[bytes] = []
        for frame in self.parser.feed(data):
            if frame.version != 1 or frame.direction != "<" or len(frame.payload) > INBUF_SIZE:
                continue
            self.requests += 1
            out.append(self._dispatch(frame.cmd, frame.payload))
        return b"".join(out)

    def _reply(self, message: Message) -> bytes:
        return encode(int(message.ID), message.to_payload(self.identity.variant), direction=">")

    def _ack(self, cmd: int) -> bytes:
        return encode(cmd, direction=">")

    def _error(self, cmd: int) -> bytes:
        self.errors += 1
        return encode(cmd, direction="!")

    def _dispatch(self, cmd: int, payload: bytes) -> bytes:
        try:
            reply = self._reply_for(cmd)
            if reply is not None:
                return self._reply(reply)
            return self._command(cmd, payload)
        except MspDecodeError:
            return self._error(cmd)

    def _reply_for(self, cmd: int) -> Message | None:
        ident = self.identity
        if cmd == MspId.API_VERSION:
            return ident.api
        if cmd == MspId.FC_VARIANT:
            return FcVariant(ident.variant.value)
        if cmd == MspId.FC_VERSION:
            return ident.version
        if cmd == MspId.BOARD_INFO:
            return BoardInfo(ident.board, 0)
        if cmd == MspId.BUILD_INFO:
            return ident.build
        if cmd not in _TELEMETRY:
            return None
        r = self.backend.readout(self.index)
        if cmd == MspId.STATUS:
            return Status(None, _indicators(r), 0, _SENSORS, _box_flags(r), 0, b"", ident.variant)
        if cmd == MspId.ATTITUDE:
            heading = math.degrees(r.heading_rad) % 360.0
            return Attitude(r.roll_rad, r.pitch_rad, math.radians(round(heading) % 360))
        if cmd == MspId.ALTITUDE:
            return Altitude(r.altitude_m, r.vario_m_s)
        if cmd == MspId.ANALOG:
            return Analog(
                voltage_v=r.battery_v, drawn_mah=round(r.drawn_mah), rssi=1023, current_a=0.0
            )
        if cmd == MspId.RC:
            return RcChannels(r.rc, ident.variant)
        if cmd == MspId.RAW_IMU:
            acc = (
                round(-ACC_1G * math.sin(r.pitch_rad)),
                round(ACC_1G * math.sin(r.roll_rad)),
                round(ACC_1G * math.cos(r.roll_rad) * math.cos(r.pitch_rad)),
            )
            mag = (
                round(300 * math.cos(r.heading_rad)),
                round(-300 * math.sin(r.heading_rad)),
                -400,
            )
            return RawImu(acc, (0, 0, 0), mag)
        if cmd == MspId.MOTOR:
            level = 1500 if r.armed else 1000
            return Motor((level,) * 4 + (0,) * 4)
        if cmd == MspId.COMMAND:
            return CommandState(r.command, r.command_status)
        if cmd == MspId.ACC_TRIM:
            pitch_dd, roll_dd = r.acc_trim
            return AccTrim(math.radians(pitch_dd / 10.0), math.radians(roll_dd / 10.0))
        if cmd == MspId.MAX_ALT:
            return MaxAlt(self._max_alt_m)
        if cmd == MspId.FLIGHT_STATUS:
            ind = _indicators(r)
            lowest = (ind & -ind).bit_length() - 1 if ind else -1
            return FlightStatus(1 << _APP_BIT[lowest] if lowest >= 0 else 0)
        return Debug((0, 0, 0, 0))

    def _command(self, cmd: int, payload: bytes) -> bytes:
        backend, i = self.backend, self.index
        if cmd == MspId.SET_RAW_RC:
            rc = SetRawRc.from_payload(payload)
            if len(rc.channels_us) > MAX_RC_CHANNELS:
                return self._error(cmd)
            backend.receive_rc(i, rc.channels_us)
        elif cmd == MspId.SET_COMMAND:
            backend.receive_command(i, SetCommand.from_payload(payload).command)
        elif cmd == MspId.ACC_CALIBRATION:
            backend.calibrate_acc(i)  # acknowledged even when ignored (armed)
        elif cmd == MspId.SET_ACC_TRIM:
            trim = SetAccTrim.from_payload(payload)
            backend.set_acc_trim(
                i, round(math.degrees(trim.pitch_rad) * 10), round(math.degrees(trim.roll_rad) * 10)
            )
        elif cmd == MspId.EEPROM_WRITE:
            if backend.readout(i).armed:
                return self._error(cmd)
        elif cmd == MspId.SET_MAX_ALT:
            self._max_alt_m = SetMaxAlt.from_payload(payload).max_altitude_m
        elif cmd not in (MspId.MAG_CALIBRATION, MspId.SET_MOTOR):
            return self._error(cmd)
        return self._ack(cmd)


_TELEMETRY: Final = frozenset(
    {
        MspId.STATUS,
        MspId.RAW_IMU,
        MspId.MOTOR,
        MspId.RC,
        MspId.ATTITUDE,
        MspId.ALTITUDE,
        MspId.ANALOG,
        MspId.MAX_ALT,
        MspId.COMMAND,
        MspId.ACC_TRIM,
        MspId.FLIGHT_STATUS,
        MspId.DEBUG,
    }
)
