"""OMPL behind one door: the lazy import, its log level, and the seed of its RNGs.

OMPL (the ``plan`` extra) is imported only here, inside functions, so the rest of
navlab imports without it.

Determinism
-----------
Every OMPL object that draws random numbers (state samplers, planners, the path
simplifier, nearest-neighbour structures) owns an ``RNG`` seeded, when it is built, from
one process-wide seed generator. ``RNG.setSeed(n)`` re-seeds that generator. OMPL
complains ("Random number generation already started") when some RNG already exists,
but OMPL 2.0.1 re-seeds it all the same (the error is only logged), so the objects
built *afterwards* draw exactly the same numbers as in a fresh process (checked by
the tests: a seed planned again after other seeds, and in a fresh interpreter, gives
bit-identical points). :func:`reseed` does that, with the log muted, before each
leg builds its space, planner and simplifier; a leg stopped by a count of checks (not by
a clock) is then bit-identical in the same process, across calls and across processes.
Not thread-safe: two legs planned at once in one process share the generator.
"""

from __future__ import annotations

from types import ModuleType
from typing import NamedTuple

from navlab.plan.errors import MissingExtraError

__all__ = ["Ompl", "load_ompl", "reseed"]

INSTALL_HINT = 'pip install "navlab[plan]"'


class Ompl(NamedTuple):
    """The three OMPL modules the planner uses."""

    base: ModuleType
    geometric: ModuleType
    util: ModuleType


def load_ompl() -> Ompl:
    """Import OMPL's Python bindings (2.x).

    Raises
    ------
    MissingExtraError
        An :class:`~navlab.errors.InputError` naming ``pip install "navlab[plan]"`` when
        OMPL is not installed.
    """
    try:
        from ompl import base, geometric, util  # noqa: PLC0415 (optional extra, lazily)
    except ImportError as err:
        raise MissingExtraError(
            f"path planning needs OMPL, which is not installed: {INSTALL_HINT}"
        ) from err
    return Ompl(base, geometric, util)


def reseed(ompl: Ompl, seed: int) -> None:
    """Re-seed OMPL's seed generator (``seed`` in 1..2**32-1); see the module notes."""
    util = ompl.util
    level = util.getLogLevel()
    util.setLogLevel(util.LOG_NONE)
    try:
        util.RNG.setSeed(seed)
    finally:
        util.setLogLevel(level)
