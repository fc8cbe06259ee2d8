"""Exception types of pvtplan.

Every error derives from :class:`PvtplanError` and from the matching built-in,
so callers may catch either ``pvtplan.errors.InvalidInput`` or ``ValueError``.
"""

from __future__ import annotations


class PvtplanError(Exception):
    """Base class of every error raised by pvtplan."""


class InvalidInput(PvtplanError, ValueError):
    """An argument or a field of an input is out of its domain.

    The message names the field (and the robot or index) and the bad value.
    """


class InvalidScenario(InvalidInput):
    """A scenario file or mapping does not validate; the message names the file."""


class InvalidPlan(InvalidInput):
    """A plan file does not parse or does not match its scenario."""


class Infeasible(PvtplanError):
    """No motion satisfies the constraints (before the horizon, if one is set).

    ``reason`` repeats the message in a form suitable for a plan file.
    """

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason
