"""Errors of the planning package."""

from __future__ import annotations

from navlab.errors import InputError, NavlabError

__all__ = ["MissingExtraError", "PlanError", "UnreachableError", "WorldError"]


class PlanError(NavlabError):
    """Any error raised on purpose by :mod:`navlab.plan`."""


class WorldError(PlanError, InputError, ValueError):
    """A planning world, start or goal that cannot be planned in (names the field).

    Also a :class:`ValueError` and an :class:`~navlab.errors.InputError`, which the
    command line maps to exit code 2.
    """


class UnreachableError(PlanError):
    """No exact path for a leg within its budget; the message names the leg.

    A run that failed its purpose (exit code 1), not bad input: a longer budget or
    another seed may find the path.
    """


class MissingExtraError(PlanError, InputError):
    """The optional ``plan`` extra (OMPL) is not installed; the message says how to add it."""
