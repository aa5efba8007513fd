"""RC channel values: the sticks and AUX switches streamed in MSP_SET_RAW_RC.

Wire order (Magis and Betaflight default rc map ``AETR1234``): roll, pitch,
throttle, yaw, AUX1..AUX4, each a PWM width in µs, 1000..2000, neutral 1500.

AUX meanings on Pluto (Magis, ESP receiver):

======  ==========================================  =================================
AUX1    heading: ≤1300 MAG hold, 1300–1700 HEADFREE  :class:`HeadingMode`
AUX2    1450–1550 developer mode (on-board code)    ``developer=True`` sends 1500
AUX3    1300–2100 altitude hold (BARO)              ``alt_hold=True`` sends 1500
AUX4    1300–2100 ARM box; below 1300 disarms       armed 1500, disarmed 1000
======  ==========================================  =================================
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
from enum import IntEnum
from typing import Final

from navlab.msp.errors import MspEncodeError

__all__ = [
    "RC_MAX",
    "RC_MID",
    "RC_MIN",
    "HeadingMode",
    "RcCommand",
]

RC_MIN: Final = 1000
RC_MID: Final = 1500
RC_MAX: Final = 2000
ARM_LOW: Final = 1300
"""AUX4 at or above this (and up to 2100) activates the ARM box."""
THROTTLE_ARM_MAX: Final = 1100
"""Throttle must be below this (``mincheck``) to arm by switch."""
AUX_ON: Final = 1500
AUX_OFF: Final = 1000


class HeadingMode(IntEnum):
    """What AUX1 asks of the firmware's heading control (value is the AUX1 µs sent)."""

    MAG_HOLD = 1200
    HEADFREE = 1500
    FREE = 1800


@dataclass(frozen=True, slots=True)
class RcCommand:
    """One RC frame in µs, 1000..2000 on every channel.

    Attributes
    ----------
    roll, pitch, throttle, yaw : int
        Sticks, µs. Roll right and pitch forward are above 1500.
    aux1, aux2, aux3, aux4 : int
        Switches, µs (see the module docstring).

    Raises
    ------
    MspEncodeError
        If any channel is outside 1000..2000 or not an integer.

    Examples
    --------
    >>> RcCommand.disarmed().channels
    (1500, 1500, 1000, 1500, 1800, 1000, 1500, 1000)
    >>> RcCommand.armed_neutral().with_sticks(pitch=1600).pitch
    1600
    """

    roll: int = RC_MID
    pitch: int = RC_MID
    throttle: int = RC_MIN
    yaw: int = RC_MID
    aux1: int = HeadingMode.FREE.value
    aux2: int = AUX_OFF
    aux3: int = AUX_ON
    aux4: int = AUX_OFF

    def __post_init__(self) -> None:
        for field in fields(self):
            value = getattr(self, field.name)
            if not isinstance(value, int) or isinstance(value, bool):
                raise MspEncodeError(f"RC channel {field.name} must be an int, got {value!r}")
            if not RC_MIN <= value <= RC_MAX:
                raise MspEncodeError(
                    f"RC channel {field.name}={value} outside {RC_MIN}..{RC_MAX} µs"
                )

    @classmethod
    def disarmed(
        cls,
        *,
        alt_hold: bool = True,
        heading: HeadingMode = HeadingMode.FREE,
        developer: bool = False,
    ) -> RcCommand:
        """Centred sticks, throttle low, ARM box off: the safe idle frame."""
        return cls(
            throttle=RC_MIN,
            aux1=heading.value,
            aux2=AUX_ON if developer else AUX_OFF,
            aux3=AUX_ON if alt_hold else AUX_OFF,
            aux4=AUX_OFF,
        )

    @classmethod
    def arming(
        cls,
        *,
        alt_hold: bool = True,
        heading: HeadingMode = HeadingMode.FREE,
        developer: bool = False,
    ) -> RcCommand:
        """ARM box on with throttle low: the frame that arms a drone on the ground."""
        return replace(
            cls.disarmed(alt_hold=alt_hold, heading=heading, developer=developer), aux4=AUX_ON
        )

    @classmethod
    def armed_neutral(
        cls,
        *,
        alt_hold: bool = True,
        heading: HeadingMode = HeadingMode.FREE,
        developer: bool = False,
    ) -> RcCommand:
        """ARM box on, sticks centred.

        With ``alt_hold`` the centred throttle (1500) holds altitude; without it the
        throttle is at idle (1000) so a manual-throttle drone does not climb.
        """
        return replace(
            cls.arming(alt_hold=alt_hold, heading=heading, developer=developer),
            throttle=RC_MID if alt_hold else RC_MIN,
        )

    @classmethod
    def from_channels(cls, channels: Sequence[int]) -> RcCommand:
        """Build from wire-order channels (roll, pitch, throttle, yaw, AUX1..AUX4).

        Missing trailing channels take their defaults; extra channels raise.
        """
        if len(channels) > 8:
            raise MspEncodeError(f"RcCommand has 8 channels, got {len(channels)}")
        names = [f.name for f in fields(cls)]
        try:
            values = {name: operator.index(v) for name, v in zip(names, channels, strict=False)}
        except TypeError as err:
            raise MspEncodeError(
                f"RC channels must be integers (µs), got {list(channels)!r}"
            ) from err
        return cls(**values)

    @property
    def channels(self) -> tuple[int, int, int, int, int, int, int, int]:
        """Channels in wire order: roll, pitch, throttle, yaw, AUX1..AUX4 (µs)."""
        return (
            self.roll,
            self.pitch,
            self.throttle,
            self.yaw,
            self.aux1,
            self.aux2,
            self.aux3,
            self.aux4,
        )

    @property
    def arm_switch(self) -> bool:
        """True if AUX4 is in the ARM range."""
        return self.aux4 >= ARM_LOW

    @property
    def alt_hold(self) -> bool:
        """True if AUX3 selects altitude hold."""
        return self.aux3 >= ARM_LOW

    def with_sticks(
        self,
        *,
        roll: int | None = None,
        pitch: int | None = None,
        throttle: int | None = None,
        yaw: int | None = None,
    ) -> RcCommand:
        """A copy with the given sticks replaced (switches unchanged)."""
        return replace(
            self,
            roll=self.roll if roll is None else roll,
            pitch=self.pitch if pitch is None else pitch,
            throttle=self.throttle if throttle is None else throttle,
            yaw=self.yaw if yaw is None else yaw,
        )

    def neutral(self) -> RcCommand:
        """Sticks centred (throttle 1500 in alt-hold, unchanged otherwise), switches kept."""
        return self.with_sticks(
            roll=RC_MID, pitch=RC_MID, yaw=RC_MID, throttle=RC_MID if self.alt_hold else None
        )
