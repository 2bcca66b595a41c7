"""The pymunk engine's physical-time run on the space of :mod:`.space`."""

from __future__ import annotations

import math
import time

import numpy as np
import pymunk
from pymunk.batch import BodyFields, Buffer, get_body_layout, get_space_bodies

from ...errors import SimulationUnstable
from ...geometry import edge_lengths
from .._run import CalmSettle, ContactWindow, Frames, Guard, Stepper, n_steps_max
from ..base import PymunkDiagnostics, RawRun, RunState
from ..equilibrium import Residual, residual
from ..model import Model
from . import adapter
from .contacts import WallImpulses, check_sides
from .space import (
    STENT_TYPE,
    WALL_TYPE,
    Energy,
    Pressure,
    RingBodies,
    Segments,
    static_wall,
    stent_self_contact,
)

__all__ = ["PymunkRun", "start", "choose_dt"]

_BODY_FIELDS = (
    BodyFields.POSITION | BodyFields.VELOCITY | BodyFields.ANGLE | BodyFields.ANGULAR_VELOCITY
)


def _derotated_speeds(p: np.ndarray, v: np.ndarray, ns: int, rigid: bool) -> np.ndarray:
    """Node speeds after removing each ring's rigid rotation about its centroid."""
    out = np.empty(len(p))
    for sl in (slice(0, ns),) if rigid else (slice(0, ns), slice(ns, len(p))):
        r = p[sl] - p[sl].mean(axis=0)
        vs = v[sl]
        omega = np.sum(r[:, 0] * vs[:, 1] - r[:, 1] * vs[:, 0]) / max(np.sum(r * r), 1e-300)
        u = vs - omega * np.stack([-r[:, 1], r[:, 0]], axis=1)
        out[sl] = np.hypot(u[:, 0], u[:, 1])
    return out


class PymunkRun(Stepper):
    """One run of the pymunk engine, advanced step by step (the :class:`.base.Run` protocol).

    Settled when the largest node speed, after removing each ring's rigid rotation, stays
    below ``model.settle_speed`` for the preset's settle window (:class:`._run.CalmSettle`:
    pymunk's contacts do not jitter, so the instantaneous speed works here).
    ``contact_force_mN`` is the normal force the stent exerts on each aorta node, from
    pymunk's contact impulses, averaged over that window.
    """

    engine = "pymunk"
    #: Tissue-spring arms in ring circumferences (:meth:`.space.RingBodies._tissue`).
    tissue_arm = adapter.TISSUE_ARM_FACTOR

    def __init__(self, model: Model, choice: adapter.DtChoice, knobs: adapter.Preset):
        t_start = time.perf_counter()
        self.model, self.choice, self.knobs = model, choice, knobs
        self.dt = dt = choice.dt
        stent_r, aorta_r = model.stent, model.aorta
        self.ns = ns = stent_r.n
        na = aorta_r.n
        self.rigid = rigid = bool(aorta_r.rigid)
        self.space = space = pymunk.Space()
        iters = int(model.iterations)
        space.iterations = min(iters, knobs.iterations) if knobs.iterations else iters
        space.damping = float(knobs.drag)
        space.collision_slop = adapter.collision_slop(model)
        e_stent, e_wall = adapter.shape_elasticity(model)
        self.stent = stent = RingBodies(space, stent_r, 1, STENT_TYPE, e_stent, self.tissue_arm)
        self._self_contact_begin = stent_self_contact(space, stent) if model.self_contact else None
        self.wall = wall = None
        if rigid:
            self.r_wall = static_wall(space, aorta_r, 2, e_wall)
        else:
            self.wall = wall = RingBodies(space, aorta_r, 2, WALL_TYPE, e_wall, self.tissue_arm)
            self.r_wall = wall.radius
        self.contact_gap = stent.radius + self.r_wall
        self.rings = rings = [stent] + ([wall] if wall else [])
        self._segs = Segments(rings, [knobs.segment_tolerance * r.gap for r in rings], True)
        self.ramp_steps = int(math.ceil(knobs.ramp_s / dt)) if knobs.ramp_s > 0 else 0
        self.ramp_start = edge_lengths(stent_r.init_xy)
        if self.ramp_steps:
            stent.set_ramp(stent_r, 0.0, self.ramp_start)
        self._configure_space()
        self._map_rows([b for r in rings for b in r.bodies])
        moving = [stent_r] + ([] if rigid else [aorta_r])
        parts = [(stent_r, slice(0, ns)), (aorta_r, slice(ns, ns + na))][: len(moving)]
        self.pressure = Pressure(parts, self.rows, self.n_rows)
        self.mass = np.concatenate([r.mass for r in moving])
        self.moment = np.concatenate([adapter.body_moments(r) for r in moving])
        self._energy = Energy(moving)
        self.aorta_fixed = aorta_r.init_xy.copy()
        self.p, self.v, self.ang, self.w = self._read()
        bound = f"the pymunk stability bound {choice.dt_stable:.3g} s"
        self.guard = Guard("pymunk", self.energy(), self.energy, dt, bound)
        self.n_max = n_steps_max(model.t_max, dt)
        self.settle_hold = knobs.settle_hold_factor * model.settle_hold
        self.settle = CalmSettle(model.settle_speed, self.settle_hold, dt, self.ramp_steps)
        self.frames = Frames(model.record_every, dt)
        self.frames.after(0, *self._split(self.p))
        self.window = ContactWindow(na, dt)
        self.max_step, self.done = 0.0, self.n_max <= 0
        self.t_space = 0.0
        self._law_rings = [
            (rb, sl) for rb, (_, sl) in zip(rings, parts, strict=True) if rb.law is not None
        ]
        self.wall_time_s = time.perf_counter() - t_start

    def _map_rows(self, bodies: list[pymunk.Body]) -> None:
        """Map the batch rows through the body ids, once (docs/pymunk_behaviour.md §6).

        The rows are the dynamic bodies in add order and the static body somewhere once used.
        """
        self.buf = buf = Buffer()
        get_space_bodies(self.space, BodyFields.BODY_ID, buf)
        row_of = {int(i): k for k, i in enumerate(np.frombuffer(buf.int_buf(), dtype=np.uintp))}
        self.n_rows = len(row_of)
        self.rows = np.array([row_of[b.id] for b in bodies])
        self.n_bodies = len(bodies)
        ids = np.array([b.id for b in bodies], dtype=np.uint64)
        self.impulses = WallImpulses(ids, self.ns, self.rigid)
        lay = get_body_layout(_BODY_FIELDS)
        self.stride = lay.float_stride
        self.o_pos, self.o_vel = lay[BodyFields.POSITION][0], lay[BodyFields.VELOCITY][0]
        self.o_ang, self.o_w = lay[BodyFields.ANGLE][0], lay[BodyFields.ANGULAR_VELOCITY][0]

    def _configure_space(self) -> None:
        """Change the space before its batch rows are mapped (a hook: nothing here)."""

    def _advance(self, p: np.ndarray, dt: float) -> None:
        """Segments, edge laws and pressures of the next step (vectorised), then the step."""
        self._segs.update(p)
        for rb, sl in self._law_rings:
            rb.set_law(p[sl], self.v[sl], dt)
        if self.pressure:
            self.pressure.apply(self.space, p)
        t_s0 = time.perf_counter()
        self.space.step(dt)
        self.t_space += time.perf_counter() - t_s0

    def _read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        buf = self.buf
        buf.clear()
        get_space_bodies(self.space, _BODY_FIELDS, buf)
        f = np.frombuffer(buf.float_buf())
        if len(f) != self.n_rows * self.stride:
            raise SimulationUnstable("pymunk engine: the space's body list changed")
        rec = f.reshape(self.n_rows, self.stride)[self.rows]
        p = rec[:, self.o_pos : self.o_pos + 2]
        v = rec[:, self.o_vel : self.o_vel + 2]
        return p, v, rec[:, self.o_ang], rec[:, self.o_w]

    def energy(self) -> float:
        """Total energy of the current state, mN mm."""
        return self._energy(self.p, self.v, self.ang, self.w)

    def _split(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return p[: self.ns], (self.aorta_fixed if self.rigid else p[self.ns :])

    def _one(self) -> None:
        step, dt = self.steps + 1, self.dt
        if step <= self.ramp_steps + 1 and self.ramp_steps:
            self.stent.set_ramp(self.model.stent, (step - 1) / self.ramp_steps, self.ramp_start)
        self._advance(self.p, dt)
        self.steps = step
        self.p, self.v, self.ang, self.w = p, v, _, _ = self._read()
        self.guard.finite(step, p, v)
        vmax = float(np.hypot(v[:, 0], v[:, 1]).max())
        self.max_step = max(self.max_step, vmax * dt)
        self.guard.displacement(
            step,
            vmax * dt,
            self.contact_gap,
            "r_stent + r_wall; pymunk's contacts cannot follow (no continuous collision "
            f"detection, contact bound {self.choice.dt_contact:.3g} s)",
        )
        if self.guard.energy_due(step):
            self.guard.energy_check(step)
            check_sides(*self._split(p), step * dt)
        # Settling ignores each ring's rigid rotation: a frictionless stent in a round or
        # rigid wall may turn for ever at constant shape.
        v_settle = float(_derotated_speeds(p, v, self.ns, self.rigid).max())
        calm, settled = self.settle.update(step, step * dt, v_settle)
        if calm:
            self.window.add(self.impulses(self.space, self._split(p)[1]))
        else:
            self.window.reset()
        self.frames.after(step, *self._split(p))
        if settled:
            self.status = "settled"
        self.done = settled or step >= self.n_max

    def state(self) -> RunState:
        """A copy of the current poses and read-outs (see :class:`.base.RunState`)."""
        return self._state(self._split(self.p), self.guard.e_last, self.window.mean_force())

    def finish(self) -> RawRun:
        """The record of the run (see :class:`.base.Run`)."""
        if self.error is not None:
            raise self.error
        xy = self._split(self.p)
        self.frames.last(self.steps, *xy)
        check_sides(*xy, self.steps * self.dt)
        res = residual(self.model, *xy, self.contact_gap)
        space, c, g = self.space, self.choice, self.guard
        diag = self._diag(
            PymunkDiagnostics,
            (g.e0, self.energy(), g.e_max),
            c.source,
            c.dt_stable,
            res,
            dt_stable_s=c.dt_stable,
            dt_damping_s=c.dt_damping,
            dt_contact_s=c.dt_contact,
            segment_radius_stent_mm=self.stent.radius,
            segment_radius_aorta_mm=self.r_wall,
            collision_slop_mm=space.collision_slop,
            max_step_displacement_mm=self.max_step,
            n_bodies=self.n_bodies,
            n_constraints=len(space.constraints),
            n_shapes=len(space.shapes),
            wall_time_space_step_s=self.t_space,
            pymunk_version=pymunk.version,
            iterations=space.iterations,
            space_damping=space.damping,
            ramp_s=self.knobs.ramp_s,
            settle_hold_s=self.settle_hold,
        )
        force = self._wall_force(res)
        return self._raw(xy, force, tuple(c.flags), diag, res, self.contact_gap)

    def _wall_force(self, res: Residual) -> np.ndarray:
        """The contact force on each wall node: pymunk's impulses over the settle window."""
        return self.window.mean_force()


def choose_dt(model: Model, knobs: adapter.Preset | None = None) -> adapter.DtChoice:
    """The time step of a pymunk run of ``model`` (:func:`.adapter.choose_dt`)."""
    return adapter.choose_dt(model, model.quality, model.dt_user, model.stability_check, knobs)


def start(model: Model, knobs: adapter.Preset | None = None) -> PymunkRun:
    """The physical-time run: the step (a user step above the pymunk bound refused), the space.

    ``knobs`` replaces the quality preset's (time-step fraction, solver iterations, ramp,
    drag, settle window, segment tolerance; for benchmarks).
    """
    return PymunkRun(model, choose_dt(model, knobs), knobs or adapter.preset(model.quality))
