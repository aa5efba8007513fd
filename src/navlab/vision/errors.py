"""Errors of the vision package."""

from __future__ import annotations

from navlab.errors import InputError, NavlabError

__all__ = ["VisionError", "VisionInputError"]


class VisionError(NavlabError):
    """Any error raised on purpose by :mod:`navlab.vision`."""


class VisionInputError(VisionError, InputError, ValueError):
    """A bad argument to a vision function: wrong shape, dtype or out-of-range option.

    Also a :class:`ValueError`, as numpy-style array functions raise, and an
    :class:`~navlab.errors.InputError`, which the command line maps to exit code 2.
    """
