"""The reference engine's quasi-static run: one Newton iteration a step."""

from __future__ import annotations

import math

import numpy as np

from .._run import Frames, Stepper
from ..base import RawRun, ReferenceDiagnostics, RunState
from ..equilibrium import residual
from ..model import Model
from . import QS_MAX_ITER, QS_TOL, qs_flags
from .newton import VARIANTS, NewtonSolver

__all__ = ["NewtonRun", "start"]


class NewtonRun(Stepper):
    """One :class:`.newton.NewtonSolver` iteration a step (:func:`.newton.solve`'s variants).

    Settled when the residual falls below ``tol``; an unconverged solve ends at
    ``max_iter`` with status ``time_limit`` and its residual.
    """

    engine = "reference"

    def __init__(self, model: Model, tol: float, max_iter: int, flags: tuple[str, ...] = ()):
        self.model, self.tol, self.n_max, self.flags = model, tol, int(max_iter), flags
        self.solver = NewtonSolver(model, tol=tol, gap=0.0, variant=VARIANTS[0])
        self._done_before, self.ns, self.dt = 0, model.stent.n, 1.0
        self.frames = Frames(1.0 if model.record_every else None, 1.0)
        self.frames.after(0, *self._split())
        self.e0 = self._energy()

    def _split(self) -> tuple[np.ndarray, np.ndarray]:
        x = self.solver.x
        return x[: self.ns], x[self.ns :]

    def _energy(self) -> float:
        return self.solver.sys.energy(self.solver.x, self.solver._zeros)

    def _one(self) -> None:
        s = self.solver
        if s.variant != VARIANTS[-1] and (s.iterations >= self.n_max // len(VARIANTS) or s.stalled):
            self._done_before += s.iterations  # the other contact formulation, afresh
            s = self.solver = NewtonSolver(self.model, tol=self.tol, gap=0.0, variant=VARIANTS[-1])
        conv = s.iterate()
        self.steps = self._done_before + s.iterations
        self.frames.after(self.steps, *self._split())
        if conv:
            self.status = "settled"
        self.done = conv or self.steps >= self.n_max

    def state(self) -> RunState:
        """A copy of the current poses (see :class:`.base.RunState`); time = iterations."""
        return self._state(self._split(), self._energy(), np.zeros(self.model.aorta.n))

    def finish(self) -> RawRun:
        """The record of the solve; the contact force is the residual's reactions."""
        xy = self._split()
        self.frames.last(self.steps, *xy)
        res = residual(self.model, *xy, 0.0, system=self.solver.sys)
        e, src = self._energy(), "quasi-static (Newton iterations)"
        kw = {"settle_speed_last_window_mm_per_s": 0.0}
        diag = self._diag(
            ReferenceDiagnostics, (self.e0, e, max(self.e0, e)), src, math.inf, res, **kw
        )
        return self._raw(xy, res.wall_force_mN, self.flags, diag, res)


def start(model: Model, knobs: object = None) -> NewtonRun:
    """The Newton solve to the preset's residual tolerance, one iteration a step."""
    q = model.quality
    return NewtonRun(model, QS_TOL[q], QS_MAX_ITER[q], qs_flags(model.dt_user))
