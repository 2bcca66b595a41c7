"""Exception types that users of stent_pymunk catch."""

from __future__ import annotations

__all__ = ["StentPymunkError", "InputError", "SimulationUnstable"]


class StentPymunkError(Exception):
    """Base class of every error raised on purpose by stent_pymunk."""


class InputError(StentPymunkError, ValueError):
    """Bad input: a field, its value and what is allowed are named in the message.

    The CLI prints the message on one line and exits with code 2.
    """


class SimulationUnstable(StentPymunkError, RuntimeError):
    """A simulation blew up (NaN, inf, energy growth or tunnelling) and was stopped.

    The CLI prints the message and exits with code 3; no result is written.
    """
