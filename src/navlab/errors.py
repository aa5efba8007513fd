"""Base error of navlab; every package derives its own errors from it.

The command line catches :class:`NavlabError` once and maps :class:`InputError`
subclasses to exit code 2 (bad input, config, address) and everything else to 1.
:func:`unknown_field` words the message for a key that a file should not have.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

__all__ = ["InputError", "NavlabError", "unknown_field"]


class NavlabError(Exception):
    """Any error raised on purpose by navlab."""


class InputError(NavlabError):
    """Bad input from the user: an argument, a file, a config field or an address."""


def unknown_field(where: str, known: Iterable[str]) -> str:
    """The message for an unknown key, with the closest known name as a suggestion.

    Parameters
    ----------
    where : str
        The dotted path of the key, e.g. ``drones.0.adress``; its last part is
        compared with ``known``.
    known : iterable of str
        The names allowed beside it (the same nesting level).

    Returns
    -------
    str
        ``unknown field 'drones.0.adress'; did you mean 'address'?``, or with no close
        name ``unknown field 'x' (known: a, b)``.
    """
    names = sorted(set(known))
    last = where.rsplit(".", 1)[-1]
    by_lower = {name.lower(): name for name in names}
    close = difflib.get_close_matches(last.lower(), list(by_lower), n=1, cutoff=0.6)
    if close:
        return f"unknown field '{where}'; did you mean '{by_lower[close[0]]}'?"
    if not names:
        return f"unknown field '{where}' (this section takes no fields)"
    return f"unknown field '{where}' (known: {', '.join(names)})"
