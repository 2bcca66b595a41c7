"""The engine interface shared by the numpy reference engine and the pymunk engine."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .model import Model

__all__ = ["Engine", "RawRun", "get_engine", "ENGINES"]

ENGINES = ("reference", "pymunk")


@dataclass
class RawRun:
    """What an engine returns: final poses and how the run ended.

    Coordinates are ``(n, 2)`` arrays, mm, world frame. ``contact_force_mN`` is the mean
    normal contact force the stent exerts on each aorta node over the last settle window
    (engine force unit, mN, per slice), shape ``(n_aorta,)``.
    """

    status: str
    steps: int
    sim_time_s: float
    dt_s: float
    stent_xy: np.ndarray
    aorta_xy: np.ndarray
    contact_force_mN: np.ndarray
    frames: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    diagnostics: dict = field(default_factory=dict)


class Engine(Protocol):
    """A simulation engine: runs a :class:`~stent_pymunk.engines.model.Model` to its end."""

    name: str

    def run(self, model: Model, *, progress=None) -> RawRun:
        """Simulate until settled or ``model.t_max``; raise ``SimulationUnstable`` on blow-up."""
        ...


def get_engine(name: str) -> Engine:
    """Return the engine called ``name`` ('reference' or 'pymunk'); pymunk loads lazily."""
    if name == "reference":
        from .reference import ReferenceEngine

        return ReferenceEngine()
    if name == "pymunk":
        from .pymunk_engine import PymunkEngine

        return PymunkEngine()
    from ..errors import InputError

    raise InputError(f"engine = {name!r}: must be one of {list(ENGINES)}")


class SettleMonitor:
    """The settling rule shared by both engines.

    A run has settled when, over one window of ``hold_s`` seconds, no node moved faster
    on average than ``settle_speed`` (mm/s): ``max_i |x_i(t) - x_i(t - hold)| / hold``.
    A window average, not the instantaneous speed, because a node resting on the wall
    under the rigid response (4.4.2) bounces by a few ``a dt`` every step while the pose
    no longer changes.

    Call :meth:`update` after every step; it returns True once settled.
    ``window_start`` is True on the step that opens a new window (engines reset their
    contact-force averages there, so the read-out covers the last window).
    """

    def __init__(self, settle_speed: float, hold_s: float, dt: float):
        self.speed = settle_speed
        self.hold_steps = max(1, int(round(max(hold_s, dt) / dt)))
        self.hold = self.hold_steps * dt
        self.ref: np.ndarray | None = None
        self.window_start = True
        self.last_speed = float("inf")

    def update(self, step: int, x: np.ndarray) -> bool:
        """Record the positions after ``step``; True when the last window was calm."""
        self.window_start = False
        if self.ref is None:
            self.ref = x.copy()
            self.window_start = True
            return False
        if step % self.hold_steps:
            return False
        d = x - self.ref
        self.last_speed = float(np.sqrt(np.max(np.sum(d * d, axis=1)))) / self.hold
        self.ref = x.copy()
        self.window_start = True
        return self.last_speed < self.speed
