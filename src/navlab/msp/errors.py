"""Errors of the MSP layer.

Misuse of the API (an RC value out of range, an unknown command, a payload that
does not fit its frame) raises :class:`MspEncodeError` or :class:`MspDecodeError`.
The stream parser never raises on bad bytes: it counts them instead.
"""

from __future__ import annotations

from navlab.errors import InputError, NavlabError

__all__ = [
    "LinkError",
    "LinkUnreachableError",
    "MspDecodeError",
    "MspEncodeError",
    "MspError",
]


class MspError(NavlabError):
    """Base class of the MSP layer's errors."""


class MspEncodeError(MspError, ValueError):
    """A message or frame cannot be encoded (bad id, value out of range, too long)."""


class MspDecodeError(MspError, ValueError):
    """A payload does not match the layout of its message."""


class LinkError(MspError):
    """The drone link failed while running (timeout, connection lost for good)."""


class LinkUnreachableError(LinkError, InputError):
    """The address given for a drone cannot be reached, refuses, or does not speak MSP."""
