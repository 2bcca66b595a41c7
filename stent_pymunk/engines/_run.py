"""The per-step checks every engine's run loop shares, written once.

* :func:`drive`: ``Engine.run`` as a loop over the stepping interface.
* :class:`Guard`: NaN/inf, the one-step displacement limit, and the energy check every
  :data:`ENERGY_EVERY` steps (the model has no energy source, so the total energy may only
  fall; a run that gains more than half its initial energy has blown up).
* Settling: :class:`SettleMonitor` (window-average speed, the reference engine's rule) and
  :class:`CalmSettle` (instantaneous speed below the threshold for a hold time, the pymunk
  engine's rule: pymunk's contacts do not jitter).
* :class:`ContactWindow`: the contact impulses summed over the settle window, read out as a
  mean force.
* :class:`Frames`: the frames of an expansion animation.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import SimulationUnstable
from .base import Diagnostics, Progress, RawRun, Run, RunState

if TYPE_CHECKING:
    from .equilibrium import Residual
    from .model import Model

__all__ = [
    "ENERGY_EVERY",
    "drive",
    "Stepper",
    "Guard",
    "SettleMonitor",
    "CalmSettle",
    "ContactWindow",
    "Frames",
    "n_steps_max",
]

#: Steps between two energy checks.
ENERGY_EVERY = 25
#: Steps advanced between two progress calls of :func:`drive`.
CHUNK = 1000
Poses = tuple[np.ndarray, np.ndarray]


def drive(run: Run, t_max: float, progress: Progress | None = None) -> RawRun:
    """Advance ``run`` to its end in chunks of :data:`CHUNK` steps; return its record."""
    while not run.step(CHUNK):
        if progress is not None:
            progress(run.state().t_s, t_max)
    return run.finish()


class Stepper:
    """The stepping loop of a :class:`.base.Run`: subclasses define ``_one()``, one step.

    Sets ``done`` when the run ends; a :class:`SimulationUnstable` raised by ``_one`` ends
    the run and is raised again by every later :meth:`step` (and by ``finish``).
    ``wall_time_s`` sums the wall time spent stepping. :meth:`_state` and :meth:`_raw` build
    the read-outs from ``steps``, ``dt``, ``status`` and ``frames``.
    """

    done: bool = False
    error: SimulationUnstable | None = None
    wall_time_s: float = 0.0
    steps: int = 0
    status: str = "time_limit"
    dt: float
    model: Model
    frames: Frames

    def _one(self) -> None:  # pragma: no cover - defined by the engines
        raise NotImplementedError

    def step(self, n: int = 1) -> bool:
        """Advance up to ``n`` steps; True once the run has ended (see :class:`.base.Run`)."""
        if self.error is not None:
            raise self.error
        t0 = time.perf_counter()
        try:
            for _ in range(int(n)):
                if self.done:
                    break
                self._one()
        except SimulationUnstable as exc:
            self.error = exc
            self.done = True
            raise
        finally:
            self.wall_time_s += time.perf_counter() - t0
        return self.done

    def _state(self, xy: Poses, energy: float, force: Any) -> RunState:
        """A copy of the poses ``xy`` and the read-outs (see :class:`.base.RunState`)."""
        s, a = (x.copy() for x in xy)
        settled, t = self.status == "settled", self.steps * self.dt
        return RunState(self.steps, t, self.dt, s, a, energy, settled, self.done, force)

    def _raw(
        self,
        xy: Poses,
        force: Any,
        flags: tuple[str, ...],
        diag: Diagnostics,
        res: Residual,
        gap: float = 0.0,
    ) -> RawRun:
        """The run's record (:class:`.base.Run`): the final poses ``xy``, the crowns' forces."""
        s, a, t = xy[0].copy(), xy[1].copy(), self.steps * self.dt
        f, crowns = self.frames.frames, res.stent_force_mN
        return RawRun(self.status, self.steps, t, self.dt, s, a, force, diag, f, flags, gap, crowns)

    def _diag[D: Diagnostics](
        self, cls: type[D], e: tuple[float, ...], src: str, bound: float, res: Residual, **kw: Any
    ) -> D:
        """Diagnostics ``cls``: energies ``e`` (initial, final, max), the step's source, bound."""
        e0, e1, e_max = e
        return cls(
            energy_initial_mNmm=e0,
            energy_final_mNmm=e1,
            energy_max_mNmm=e_max,
            wall_time_loop_s=self.wall_time_s,
            dt_source=src,
            dt_bound_s=bound,
            solver=self.model.solver,
            residual_rel=res.rel,
            residual_max_mN=res.max_mN,
            **{"kinetic_resets": 0, **kw},
        )


def n_steps_max(t_max: float, dt: float) -> int:
    """Number of steps of a run that never settles, ``ceil(t_max / dt)``."""
    return int(math.ceil(t_max / dt))


class Guard:
    """Blow-up checks after every step.

    ``engine`` names the engine in the messages; ``e0`` is the initial pose's total energy, mN
    mm, ``energy()`` the current one (called every :data:`ENERGY_EVERY` steps); ``dt`` the time
    step, s; ``dt_hint``, appended to the NaN message, the bound the step was checked against.
    """

    def __init__(
        self, engine: str, e0: float, energy: Callable[[], float], dt: float, dt_hint: str
    ):
        self.engine = engine
        self.e0 = e0
        self.e_allowed = e0 + 0.5 * abs(e0) + 1e-9
        self.e_max = e0
        self.e_last = e0
        self._energy = energy
        self.dt = dt
        self.dt_hint = dt_hint

    def finite(self, step: int, *arrays: np.ndarray) -> None:
        """Raise if any array holds NaN or inf."""
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise SimulationUnstable(
                f"{self.engine} engine: NaN or inf at step {step} (t = {step * self.dt:.4g} s); "
                f"dt_s = {self.dt:g} against {self.dt_hint}"
            )

    def displacement(self, step: int, disp: float, limit: float, why: str) -> None:
        """Raise if a node moved ``disp`` mm in one step, more than ``limit`` mm."""
        if disp > limit:
            raise SimulationUnstable(
                f"{self.engine} engine: a node moved {disp:.3g} mm in one step at t = "
                f"{step * self.dt:.4g} s, more than {why} ({limit:.3g} mm); lower dt_s (now "
                f"{self.dt:g})"
            )

    def energy_due(self, step: int) -> bool:
        """True on the steps the energy is checked."""
        return step % ENERGY_EVERY == 0

    def energy_check(self, step: int) -> None:
        """Measure the energy; raise if it grew above 1.5x the initial (plus 1e-9)."""
        en = self._energy()
        self.e_last = en
        self.e_max = max(self.e_max, en)
        if en > self.e_allowed:
            raise SimulationUnstable(
                f"{self.engine} engine: energy grew from {self.e0:.4g} to {en:.4g} mN mm by "
                f"t = {step * self.dt:.4g} s (the model has no energy source); "
                f"dt_s = {self.dt:g}"
            )


class SettleMonitor:
    """The window-average settle rule.

    A run has settled when, over one window of ``hold_s`` seconds, no node moved faster
    on average than ``settle_speed`` (mm/s): ``max_i |x_i(t) - x_i(t - hold)| / hold``.
    A window average, not the instantaneous speed, because a node resting on the wall
    under the rigid response (4.4.2) bounces by a few ``a dt`` every step while the pose
    no longer changes.

    Call :meth:`update` after every step; it returns True once settled.
    ``window_start`` is True on the step that opens a new window (the contact-force
    average is reset there, so the read-out covers the last window).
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


class CalmSettle:
    """The hold-time settle rule: every node slower than ``settle_speed`` for ``hold_s``.

    Counted only after ``t > hold_s`` and after ``after_step`` (the end of a release
    ramp). :meth:`update` returns ``(calm, settled)``: whether this step was calm (the
    contact window accumulates on calm steps and is reset otherwise) and whether the run
    has settled.
    """

    def __init__(self, settle_speed: float, hold_s: float, dt: float, after_step: int = 0):
        self.speed = settle_speed
        self.hold_s = hold_s
        self.hold_steps = max(1, int(round(hold_s / dt)))
        self.after_step = after_step
        self.calm = 0

    def update(self, step: int, t: float, v_max: float) -> tuple[bool, bool]:
        """Record the largest node speed after ``step`` (time ``t``)."""
        if v_max < self.speed and t > self.hold_s and step > self.after_step:
            self.calm += 1
            return True, self.calm >= self.hold_steps
        self.calm = 0
        return False, False


class ContactWindow:
    """Normal contact impulses per aorta node summed over a window, read as a mean force."""

    def __init__(self, n: int, dt: float):
        self.sum = np.zeros(n)
        self.steps = 0
        self.dt = dt

    def add(self, impulse: np.ndarray) -> None:
        """Add one step's impulses (mN s per node)."""
        self.sum += impulse
        self.steps += 1

    def reset(self) -> None:
        """Open a new window."""
        self.sum[:] = 0
        self.steps = 0

    def mean_force(self) -> np.ndarray:
        """Mean normal force per node over the window, mN (zeros for an empty window)."""
        if not self.steps:
            return np.zeros(len(self.sum))
        return self.sum / max(self.steps * self.dt, 1e-300)


class Frames:
    """Frames ``(stent_xy, aorta_xy)`` every ``record_every`` s (None: no recording)."""

    def __init__(self, record_every: float | None, dt: float):
        self.every = max(1, int(round(record_every / dt))) if record_every else None
        self.frames: list[tuple[np.ndarray, np.ndarray]] = []

    def after(self, step: int, stent_xy: np.ndarray, aorta_xy: np.ndarray) -> None:
        """Record the pose after ``step`` if a frame is due."""
        if self.every and step % self.every == 0:
            self.frames.append((stent_xy.copy(), aorta_xy.copy()))

    def last(self, step: int, stent_xy: np.ndarray, aorta_xy: np.ndarray) -> None:
        """Record the final pose unless it was the last frame."""
        if self.every and (not self.frames or step % self.every):
            self.frames.append((stent_xy.copy(), aorta_xy.copy()))
