"""Base error of navlab; every package derives its own errors from it.

The command line catches :class:`NavlabError` once and maps :class:`InputError`
subclasses to exit code 2 (bad input, config, address) and everything else to 1.
"""

from __future__ import annotations

__all__ = ["InputError", "NavlabError"]


class NavlabError(Exception):
    """Any error raised on purpose by navlab."""


class InputError(NavlabError):
    """Bad input from the user: an argument, a file, a config field or an address."""
