"""Shared input checks of the pure-physics modules (``laws/``, ``sizing/``).

Each raises :class:`~stent_pymunk.errors.InputError` naming the field, the value and what is
allowed, so the CLI can print one line and exit 2.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError

__all__ = ["num", "arr", "out", "positive_number", "n_nodes"]


def num(name: str, value, *, positive: bool = False, nonneg: bool = False) -> float:
    """A finite number, optionally > 0 or >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(f"{name} = {value!r}: must be a number")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{name} = {value!r}: must be finite")
    if positive and v <= 0.0:
        raise InputError(f"{name} = {value!r}: must be > 0")
    if nonneg and v < 0.0:
        raise InputError(f"{name} = {value!r}: must be >= 0")
    return v


def arr(name: str, value, *, positive: bool = False) -> np.ndarray:
    """A finite float array, optionally > 0."""
    a = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} = {value!r}: must be finite")
    if positive and np.any(a <= 0.0):
        raise InputError(f"{name} = {value!r}: must be > 0")
    return a


def out(a: np.ndarray):
    """A 0-d array as a float, anything else unchanged."""
    return float(a) if np.ndim(a) == 0 else a


def positive_number(name: str, value) -> float:
    """A finite number > 0 (the physio-mode check)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InputError(f"{name} = {value!r}: must be a number")
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise InputError(f"{name} = {value!r}: must be finite and > 0")
    return v


def n_nodes(value) -> int:
    """A ring node count, an integer >= 3."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 3:
        raise InputError(f"n_nodes = {value!r}: must be an integer >= 3")
    return int(value)
