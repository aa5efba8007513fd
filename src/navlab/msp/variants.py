"""Firmware families that speak MSP v1, and where their payloads differ.

navlab talks to Pluto drones (Magis for Pluto X, MagisV2 for Pluto X2) and to
Cleanflight-family firmware (Betaflight, INAV, Cleanflight, including their
software-in-the-loop builds). The variant is identified from MSP_FC_VARIANT
(``"MAGIS"``, ``"MAGIS V2"``, ``"BTFL"``, ``"INAV"``, ``"CLFL"``) and, failing
that, MSP_API_VERSION; decoders take it as an argument.

Differences handled (sources: Magis ``serial_msp.cpp`` @ec6244a, MagisV2 @0b171fe,
Betaflight ``msp.c`` @115ff2c):

* MSP_ANALOG: Magis 7 bytes (0.1 V first); MagisV2 10 bytes (mV first, state of
  charge); Betaflight 9 bytes (7 + voltage in 0.01 V).
* MSP_RC channel order: Magis roll, pitch, throttle, yaw; Betaflight/INAV roll,
  pitch, yaw, throttle.
* MSP_STATUS: Magis's first u16 is the flight-indicator bit field, Betaflight's the
  cycle time; the box-flag bits follow each firmware's own box list.
* MSP_BOARD_INFO: Magis prefixes the board name with its u16 length.
* Ids 123, 124, 217, 218 and 255 exist only on Pluto firmware.
* Largest reply payload (:attr:`FirmwareVariant.max_payload`): Magis and MagisV2 never
  send more than 64 bytes (``INBUF_SIZE 64``; their longest reply, MSP_BOXNAMES, fits)
  and do not speak MSP v2; Betaflight's reply buffer is ``MSP_PORT_OUTBUF_SIZE_MIN`` 320
  (its 307-byte MSP_BOXNAMES page is the longest we could ask for). A header announcing
  more is garbage and is dropped at once instead of waiting for its bytes.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["FirmwareVariant"]


class FirmwareVariant(Enum):
    """A firmware family, valued by its MSP_FC_VARIANT identifier."""

    MAGIS = "MAGIS"
    MAGIS_V2 = "MAGIS V2"
    BETAFLIGHT = "BTFL"
    INAV = "INAV"
    CLEANFLIGHT = "CLFL"
    UNKNOWN = ""

    @classmethod
    def from_identifier(cls, identifier: str | None) -> FirmwareVariant:
        """Variant for an FC_VARIANT string (trailing NULs and spaces ignored)."""
        if identifier is None:
            return cls.UNKNOWN
        text = identifier.rstrip("\x00 ").upper()
        for variant in cls:
            if variant.value and text == variant.value:
                return variant
        if text.startswith("MAGIS"):
            return cls.MAGIS_V2 if "V2" in text else cls.MAGIS
        return cls.UNKNOWN

    @property
    def is_pluto(self) -> bool:
        """Pluto firmware: take-off/land commands, flight status, Magis payloads."""
        return self in (FirmwareVariant.MAGIS, FirmwareVariant.MAGIS_V2)

    @property
    def max_payload(self) -> int:
        """Largest reply payload this firmware sends, bytes (64 for Pluto, 320 otherwise)."""
        if self.is_pluto:
            return 64
        if self is FirmwareVariant.UNKNOWN:
            return 254
        return 320

    @property
    def rc_order(self) -> tuple[str, ...]:
        """Names of the first four MSP_RC channels as this firmware reports them."""
        if self in (FirmwareVariant.BETAFLIGHT, FirmwareVariant.INAV, FirmwareVariant.CLEANFLIGHT):
            return ("roll", "pitch", "yaw", "throttle")
        return ("roll", "pitch", "throttle", "yaw")
