"""The engine interface shared by the numpy reference engine and the pymunk engine.

An :class:`Engine` starts a :class:`Run` on a :class:`~.model.Model`; the run is advanced
with :meth:`Run.step`, read with :meth:`Run.state` at any time, and closed with
:meth:`Run.finish`, which returns the :class:`RawRun` record. ``Engine.run`` is the loop
over that interface (:func:`._run.drive`), so a run advanced in any chunks of steps ends
with the same numbers, bit for bit. The registry is in :mod:`stent_pymunk.engines`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .model import Model

__all__ = [
    "Engine",
    "Run",
    "RunState",
    "RawRun",
    "Diagnostics",
    "ReferenceDiagnostics",
    "PymunkDiagnostics",
    "Progress",
]

#: ``progress(t_s, t_max_s)``, called now and then during :meth:`Engine.run`.
Progress = Callable[[float, float], None]


@dataclass(frozen=True)
class Diagnostics:
    """What every engine reports about a finished run (``result.json`` ``diagnostics``).

    Energies in mN mm (= micro-joule), times in s. ``dt_bound_s`` is the engine's own
    stability bound that its step was checked against; ``dt_source`` says whether the
    step came from a quality preset or from the user. ``solver`` is ``'dynamic'``
    (physical time) or ``'quasi_static'`` (dynamic relaxation, :mod:`.relax`).
    ``residual_rel`` is the final pose's residual force relative to its largest spring
    force (:func:`.equilibrium.residual`); ``kinetic_resets`` counts the relaxation's
    velocity resets (0 in physical time).
    """

    energy_initial_mNmm: float
    energy_final_mNmm: float
    energy_max_mNmm: float
    wall_time_loop_s: float
    dt_source: str
    dt_bound_s: float
    solver: str
    residual_rel: float
    residual_max_mN: float
    kinetic_resets: int

    def to_dict(self) -> dict[str, float | str]:
        """The record as a plain dict (JSON-safe values: numbers and strings)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class ReferenceDiagnostics(Diagnostics):
    """Diagnostics of the reference engine."""

    #: The largest window-average node speed of the last settle window, mm/s.
    settle_speed_last_window_mm_per_s: float


@dataclass(frozen=True)
class PymunkDiagnostics(Diagnostics):
    """Diagnostics of the pymunk engine: its time-step bounds, construction and knobs."""

    dt_stable_s: float
    dt_damping_s: float
    dt_contact_s: float
    segment_radius_stent_mm: float
    segment_radius_aorta_mm: float
    collision_slop_mm: float
    max_step_displacement_mm: float
    n_bodies: int
    n_constraints: int
    n_shapes: int
    wall_time_space_step_s: float
    pymunk_version: str
    iterations: int
    space_damping: float
    ramp_s: float
    settle_hold_s: float


@dataclass(frozen=True)
class RawRun:
    """What an engine returns: final poses and how the run ended.

    Coordinates are ``(n, 2)`` arrays, mm, world frame. ``contact_force_mN`` is the mean
    normal contact force the stent exerts on each aorta node over the last settle window
    (engine force unit, mN, per slice), shape ``(n_aorta,)``. ``flags`` are the engine's
    notes for the user (e.g. a forced time step). ``contact_thickness_mm`` is how far the
    engine's contact surfaces keep the two centrelines apart (0 for the reference engine,
    ``r_s + r_w`` for the pymunk engine); the seal is judged on the stent offset by it.
    ``stent_force_mN``: the final pose's contact reaction on each stent node (its crowns),
    mN (:func:`.equilibrium.residual`), shape ``(n_stent,)``.
    """

    status: str
    steps: int
    sim_time_s: float
    dt_s: float
    stent_xy: np.ndarray
    aorta_xy: np.ndarray
    contact_force_mN: np.ndarray
    diagnostics: Diagnostics
    frames: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    flags: tuple[str, ...] = ()
    contact_thickness_mm: float = 0.0
    stent_force_mN: np.ndarray | None = None


@dataclass(frozen=True)
class RunState:
    """A snapshot of a run between steps (copies; the run goes on unaffected).

    ``energy_mNmm`` is the total energy at the last energy check (every 25 steps).
    ``contact_force_mN`` is the mean contact force on each aorta node over the current
    settle window so far (zeros before the window opens).
    """

    steps: int
    t_s: float
    dt_s: float
    stent_xy: np.ndarray
    aorta_xy: np.ndarray
    energy_mNmm: float
    settled: bool
    done: bool
    contact_force_mN: np.ndarray


class Run(Protocol):
    """One run of one engine on one model, advanced step by step."""

    def step(self, n: int = 1) -> bool:
        """Advance up to ``n`` steps; True once the run has ended (settled or time limit).

        Raises ``SimulationUnstable`` on blow-up; the run is over, :meth:`finish` raises again.
        """
        ...

    def state(self) -> RunState:
        """The current poses, time, energy, settled flag and contact read-out."""
        ...

    def finish(self) -> RawRun:
        """The record of the run so far (its end, once :meth:`step` returned True)."""
        ...


class StepChoice(Protocol):
    """The time step an engine chose for a model (``.dt``, s)."""

    @property
    def dt(self) -> float:
        """The time step, s."""
        ...


class Engine(Protocol):
    """A simulation engine: starts runs of a :class:`~stent_pymunk.engines.model.Model`."""

    name: str

    def choose_dt(self, model: Model) -> StepChoice:
        """The time step the engine will use for ``model`` (InputError if refused)."""
        ...

    def start(self, model: Model) -> Run:
        """Check the model against the engine's bounds, choose its step, build the run.

        Raises InputError if a user-given time step is above the engine's stability bound and
        ``model.stability_check == 'refuse'``.
        """
        ...

    def run(self, model: Model, *, progress: Progress | None = None) -> RawRun:
        """Simulate until settled or ``model.t_max``; raise ``SimulationUnstable`` on blow-up."""
        ...
