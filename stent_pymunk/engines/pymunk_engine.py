"""The pymunk engine: node bodies, springs and pymunk's contact solver (project issue 3).

Construction "A" (``docs/pymunk_behaviour.md`` §0), for each ring that moves:

* one dynamic body per node, mass ``m_i``, moment ``m_i L0_i^2``, angle = direction of
  edge ``i`` (:mod:`.adapter`);
* per edge: a ``GrooveJoint`` that keeps node ``i+1`` on body ``i``'s +x axis (so the
  body angle *is* the edge direction) and a ``DampedSpring`` ``k_edge, b_edge, L0``
  (report 4.1.1);
* per node: a ``DampedRotarySpring`` between bodies ``i-1`` and ``i``: ``a.angle -
  b.angle`` is minus the turning angle of the triple ``(i-1, i, i+1)``, and the grooves
  carry its torque onto the three nodes with the lever arms of report 4.1.2;
* per aorta node with tissue (``k_t`` or ``b_t`` > 0): two orthogonal long
  ``DampedSpring`` to static anchors, an isotropic ``k_t, b_t`` spring to the node's
  initial place (report 5.1.3);
* contact: a ``Circle`` of radius ``r`` on every node body and a ``Segment`` of radius
  ``r`` on body ``i`` from one tip gap past node ``i`` to one tip gap short of node
  ``i+1``, its far end re-set before every step (:data:`.adapter.TIP_GAP_FRACTION`).

A rigid aorta (``model.aorta.rigid``) is a chain of static segments on the space's static
body. Spring-dampers whose stiffness and damping are both zero are not added. The
contact response is pymunk's (rigid, frictionless velocity constraints with the
restitution of :func:`.adapter.shape_elasticity`), not one of the report's chapter 4.4.

This is the only module of stent_pymunk that imports pymunk.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pymunk
from pymunk._chipmunk_cffi import ffi, lib
from pymunk.batch import (
    ArbiterFields,
    BodyFields,
    Buffer,
    get_arbiter_layout,
    get_body_layout,
    get_space_arbiters,
    get_space_bodies,
    set_space_bodies,
)

from ..errors import InputError, SimulationUnstable
from ..geometry import edge_lengths, points_inside, signed_area
from . import adapter, relax
from ._run import CalmSettle, ContactWindow, Frames, Guard, Stepper, drive, n_steps_max
from .base import Progress, PymunkDiagnostics, RawRun, RunState
from .equilibrium import residual
from .model import Model, Ring
from .particles import ParticleSystem

__all__ = ["PymunkEngine", "PymunkRun"]

STENT_TYPE = 1
WALL_TYPE = 2
#: Smallest edge-law tangent given to a linearised edge spring, mN/mm (a flat law's spring).
_K_MIN = 1e-9
_BODY_FIELDS = (
    BodyFields.POSITION | BodyFields.VELOCITY | BodyFields.ANGLE | BodyFields.ANGULAR_VELOCITY
)
_ARB_FIELDS = (
    ArbiterFields.BODY_A_ID
    | ArbiterFields.BODY_B_ID
    | ArbiterFields.TOTAL_IMPULSE
    | ArbiterFields.CONTACT_COUNT
    | ArbiterFields.POINT_A_1
    | ArbiterFields.POINT_B_1
    | ArbiterFields.POINT_A_2
    | ArbiterFields.POINT_B_2
)


class _RingBodies:
    """The pymunk objects of one dynamic ring, in node order."""

    def __init__(self, space: pymunk.Space, ring: Ring, group: int, ctype: int, elast: float):
        n = ring.n
        xy = ring.init_xy
        ang = adapter.body_angles(xy)
        moment = adapter.body_moments(ring)
        self.radius = adapter.segment_radius(ring)
        self.gap = adapter.TIP_GAP_FRACTION * self.radius
        self.bodies = []
        for i in range(n):
            b = pymunk.Body(float(ring.mass[i]), float(moment[i]))
            b.position = (float(xy[i, 0]), float(xy[i, 1]))
            b.angle = float(ang[i])
            self.bodies.append(b)
        space.add(*self.bodies)
        rest_rot = adapter.rotary_rest_angles(ring)
        cons: list[pymunk.Constraint] = []
        #: The edge springs in edge order (None where an edge has no spring).
        self.edge_springs: list[pymunk.DampedSpring | None] = []
        #: Length scale of the edge law during a sheath-release ramp (see ``set_ramp``).
        self.law_scale = np.ones(n)
        self.law, self.name = ring.edge_law, ring.name
        for i in range(n):
            a, b = self.bodies[i], self.bodies[(i + 1) % n]
            L0 = float(ring.rest_length[i])
            cons.append(
                pymunk.GrooveJoint(
                    a,
                    b,
                    (adapter.GROOVE_MIN_FRACTION * L0, 0.0),
                    (adapter.GROOVE_MAX_FRACTION * L0, 0.0),
                    (0.0, 0.0),
                )
            )
            k, c = float(ring.k_edge[i]), float(ring.b_edge[i])
            spring = None
            if k > 0 or c > 0 or ring.edge_law is not None:
                spring = pymunk.DampedSpring(a, b, (0.0, 0.0), (0.0, 0.0), L0, k, c)
                cons.append(spring)
            self.edge_springs.append(spring)
            k, c = float(ring.k_ang[i]), float(ring.b_ang[i])
            if k > 0 or c > 0:
                h = self.bodies[i - 1]
                cons.append(pymunk.DampedRotarySpring(h, self.bodies[i], float(rest_rot[i]), k, c))
        cons += self._tissue(space, ring)
        if ring.fixed is not None:  # calcium: pinned in place, free to turn (engines/tissue.py)
            for j in np.flatnonzero(ring.fixed).tolist():
                pin = self.bodies[j]
                cons.append(pymunk.PivotJoint(pin, space.static_body, pin.position))
        for con in cons:
            con.collide_bodies = False
        space.add(*cons)
        self.constraints = cons
        L = np.hypot(*(np.roll(xy, -1, axis=0) - xy).T)
        self.segments = []
        shapes: list[pymunk.Shape] = []
        for i in range(n):
            seg = pymunk.Segment(
                self.bodies[i], (self.gap, 0.0), (float(L[i]) - self.gap, 0.0), self.radius
            )
            circ = pymunk.Circle(self.bodies[i], self.radius)
            for sh in (seg, circ):
                sh.filter = pymunk.ShapeFilter(group=group)
                sh.collision_type = ctype
                sh.friction = 0.0
                sh.elasticity = elast
            self.segments.append(seg)
            shapes += [seg, circ]
        space.add(*shapes)
        self._cshapes = [s._shape for s in self.segments]
        self._law_c = [sp._constraint for sp in self.edge_springs if sp is not None]
        self._next = np.roll(np.arange(n), -1)

    def set_law(self, p: np.ndarray, v: np.ndarray, dt: float) -> None:
        """Linearise the ring's ``edge_law`` for the next step: one vectorised evaluation.

        pymunk evaluates a spring after moving the bodies by ``(v + v_bias) dt`` (positions
        first, then ``preStep``: docs/pymunk_behaviour.md §1.1). Each edge spring gets the
        law's tangent ``k = -T'(L^)`` at the predicted length ``L^ = |x_j + v_j dt - x_i - v_i
        dt|`` and the rest length ``L^ + T(L^) / k``: pymunk's own ``k (rest - L)`` is then the
        law to second order in ``v_bias dt``, with no Python callback inside ``Space.step``.
        A law that raises or is not finite is an :class:`InputError` naming the edge.
        """
        law, s = self.law, self.law_scale
        assert law is not None  # only called for rings with an edge law
        q = p + v * dt
        d = q[self._next] - q
        L = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
        try:
            t, k = adapter.law_linear(law, L * s)
        except Exception as exc:  # noqa: BLE001 - a user law: one clear error
            raise InputError(f"pymunk engine: {self.name}: edge_law failed: {exc!r}") from exc
        if not np.isfinite(t + k).all():  # inf, nan (or an overflowing sum: a clear error)
            i = int(np.flatnonzero(~np.isfinite(t + k))[0])
            raise InputError(
                f"pymunk engine: {self.name} edge {i}: edge_law({L[i]:.6g} mm) gave push "
                f"{t[i]!r}, tangent {k[i]!r}: must be finite"
            )
        k = s * k
        k[np.abs(k) < _K_MIN] = _K_MIN
        fr, fk = lib.cpDampedSpringSetRestLength, lib.cpDampedSpringSetStiffness
        for c, r, kk in zip(self._law_c, (L + t / k).tolist(), k.tolist(), strict=True):
            fr(c, r)
            fk(c, kk)

    def set_ramp(self, ring: Ring, frac: float, start: np.ndarray) -> None:
        """Sheath release: edge rest lengths at ``start + frac (L0 - start)``, ``frac <= 1``.

        Linear edges get that rest length; an ``edge_law`` is evaluated at ``L L0 / Lr``
        instead (the law's curve stretched so that its rest point moves the same way).
        """
        rest = start + min(frac, 1.0) * (ring.rest_length - start)
        if ring.edge_law is not None:
            self.law_scale[:] = ring.rest_length / rest
            return
        for sp, r in zip(self.edge_springs, rest.tolist(), strict=True):
            if sp is not None:
                sp.rest_length = r

    def _tissue(self, space: pymunk.Space, ring: Ring) -> list[pymunk.Constraint]:
        """Two orthogonal long springs per node to static anchors: isotropic tissue.

        A zero-rest-length ``DampedSpring`` to the node's own initial place would damp only
        along its axis, which is undefined at rest; two springs of rest length ``D`` whose
        anchors sit ``D`` away along +x and +y give force ``-k_t d - b_t v`` to
        O(|d| / D) in every direction (``D`` = :data:`adapter.TISSUE_ARM_FACTOR` ring
        circumferences).
        """
        out: list[pymunk.Constraint] = []
        arm = adapter.TISSUE_ARM_FACTOR * ring.rest_circumference
        for i in range(ring.n):
            k, c = float(ring.k_tissue[i]), float(ring.b_tissue[i])
            if k <= 0 and c <= 0:
                continue
            x0, y0 = (float(v) for v in ring.anchor_xy[i])
            for ax, ay in ((x0 + arm, y0), (x0, y0 + arm)):
                out.append(
                    pymunk.DampedSpring(
                        self.bodies[i], space.static_body, (0.0, 0.0), (ax, ay), arm, k, c
                    )
                )
        return out


def _stent_self_contact(space: pymunk.Space, ring: _RingBodies) -> Callable:
    """Let the stent's shapes of non-adjacent nodes collide (:mod:`.selfcontact`).

    The stent's shapes leave their shared filter group; a ``begin`` handler on the
    stent-stent type pair rejects a pair whose bodies are at most :data:`.selfcontact.SKIP`
    places apart along the ring (``process_collision = False`` in ``begin`` ignores the
    pair until it separates, so the Python callback runs once per new touching pair, not
    per step). Touching shapes of nodes further apart get pymunk's contact: the segment
    radius ``r`` on each side, a centreline separation ``2 r``. Returns the ``begin``
    handler (the relaxation adds its ``pre_solve`` to the same pair).
    """
    from .selfcontact import SKIP

    n = len(ring.bodies)
    index = {b: i for i, b in enumerate(ring.bodies)}
    for b in ring.bodies:
        for sh in b.shapes:
            sh.filter = pymunk.ShapeFilter()

    def begin(arb: pymunk.Arbiter, _space: pymunk.Space, _data) -> None:
        a, b = arb.bodies
        d = abs(index[a] - index[b]) % n
        if min(d, n - d) <= SKIP:
            arb.process_collision = False

    space.on_collision(STENT_TYPE, STENT_TYPE, begin=begin)
    return begin


def _static_wall(space: pymunk.Space, ring: Ring, group: int, elast: float) -> float:
    """A rigid aorta: closed chain of static segments on the static body; returns ``r``."""
    r = adapter.segment_radius(ring)
    xy = ring.init_xy
    segs = []
    for i in range(ring.n):
        a, b = xy[i], xy[(i + 1) % ring.n]
        s = pymunk.Segment(
            space.static_body, (float(a[0]), float(a[1])), (float(b[0]), float(b[1])), r
        )
        s.filter = pymunk.ShapeFilter(group=group)
        s.collision_type = WALL_TYPE
        s.friction = 0.0
        s.elasticity = elast
        segs.append(s)
    space.add(*segs)
    return r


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
    below ``model.settle_speed`` for the preset's settle window (counted from ``t >
    window`` and after the release ramp; :class:`._run.CalmSettle`: pymunk's contacts do not
    jitter, so the instantaneous speed works here, where the reference engine needs the
    window average). ``contact_force_mN`` is the normal force the stent exerts on each aorta
    node, from pymunk's contact impulses, averaged over that window.
    """

    engine = "pymunk"

    def __init__(self, model: Model, choice: adapter.DtChoice, knobs: adapter.Preset):
        t_start = time.perf_counter()
        self.model, self.choice, self.knobs = model, choice, knobs
        self.dt = dt = choice.dt
        stent_r, aorta_r = model.stent, model.aorta
        self.ns, self.na = ns, na = stent_r.n, aorta_r.n
        self.rigid = rigid = bool(aorta_r.rigid)

        self.space = space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        iters = int(model.iterations)
        space.iterations = min(iters, knobs.iterations) if knobs.iterations else iters
        space.damping = float(knobs.drag)
        space.collision_slop = adapter.collision_slop(model)
        e_stent, e_wall = adapter.shape_elasticity(model)
        self.stent = stent = _RingBodies(space, stent_r, 1, STENT_TYPE, e_stent)
        self._self_contact_begin = _stent_self_contact(space, stent) if model.self_contact else None
        self.wall = wall = None
        if rigid:
            self.r_wall = _static_wall(space, aorta_r, 2, e_wall)
        else:
            self.wall = wall = _RingBodies(space, aorta_r, 2, WALL_TYPE, e_wall)
            self.r_wall = wall.radius
        self.contact_gap = stent.radius + self.r_wall
        rings = [stent] + ([wall] if wall else [])
        self._segs = _Segments(rings, [knobs.segment_tolerance * r.gap for r in rings], True)
        self.ramp_steps = int(math.ceil(knobs.ramp_s / dt)) if knobs.ramp_s > 0 else 0
        self.ramp_start = edge_lengths(stent_r.init_xy)
        if self.ramp_steps:
            stent.set_ramp(stent_r, 0.0, self.ramp_start)
        self._configure_space()

        # Batch rows: dynamic bodies in add order, the static body somewhere once used
        # (docs/pymunk_behaviour.md §6): map rows through the body ids, once.
        self.buf = buf = Buffer()
        get_space_bodies(space, BodyFields.BODY_ID, buf)
        row_of = {int(i): k for k, i in enumerate(np.frombuffer(buf.int_buf(), dtype=np.uintp))}
        self.n_rows = n_rows = len(row_of)
        all_bodies = stent.bodies + (wall.bodies if wall else [])
        self.rows = rows = np.array([row_of[b.id] for b in all_bodies])
        self.ids = ids = np.array([b.id for b in all_bodies], dtype=np.uint64)
        self.id_order = np.argsort(ids)
        self.n_bodies = len(all_bodies)
        lay = get_body_layout(_BODY_FIELDS)
        self.stride = lay.float_stride
        self.o_pos, self.o_vel = lay[BodyFields.POSITION][0], lay[BodyFields.VELOCITY][0]
        self.o_ang, self.o_w = lay[BodyFields.ANGLE][0], lay[BodyFields.ANGULAR_VELOCITY][0]
        self.alay = get_arbiter_layout(_ARB_FIELDS)

        self.pressure = _Pressure(
            [(stent_r, slice(0, ns))] + ([] if rigid else [(aorta_r, slice(ns, ns + na))]),
            rows,
            n_rows,
        )
        self.mass = np.concatenate([stent_r.mass] + ([] if rigid else [aorta_r.mass]))
        self.moment = np.concatenate(
            [adapter.body_moments(stent_r)] + ([] if rigid else [adapter.body_moments(aorta_r)])
        )
        self._energy = _Energy(stent_r, None if rigid else aorta_r)
        self.aorta_fixed = aorta_r.init_xy.copy()

        self.p, self.v, self.ang, self.w = self._read()
        e0 = self.energy()
        self.guard = Guard(
            "pymunk",
            e0,
            self.energy,
            dt,
            f"the pymunk stability bound {choice.dt_stable:.3g} s",
        )
        self.n_max = n_steps_max(model.t_max, dt)
        self.settle_hold = knobs.settle_hold_factor * model.settle_hold
        self.settle = CalmSettle(model.settle_speed, self.settle_hold, dt, self.ramp_steps)
        self.frames = Frames(model.record_every, dt)
        self.frames.first(*self._split(self.p))
        self.window = ContactWindow(na, dt)
        self.max_step = 0.0
        self.steps = 0
        self.status = "time_limit"
        self.done = self.n_max <= 0
        self.error: SimulationUnstable | None = None
        self.stent_id_set = ids[:ns]
        self.t_space = 0.0
        parts = ((stent, slice(0, ns)), (wall, slice(ns, ns + na)))
        self._law_rings = [(rb, sl) for rb, sl in parts if rb is not None and rb.law is not None]
        self.wall_time_s = time.perf_counter() - t_start

    def _configure_space(self) -> None:
        """Change the space before its batch rows are mapped (a hook: nothing here)."""

    def _loads(self, p: np.ndarray, dt: float) -> None:
        """The edge laws and pressures of the next step, each in one vectorised pass."""
        for rb, sl in self._law_rings:
            rb.set_law(p[sl], self.v[sl], dt)
        if self.pressure:
            self.pressure.apply(self.space, p)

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
        return self._energy(self.p, self.v, self.ang, self.w, self.mass, self.moment)

    def _split(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return p[: self.ns], (self.aorta_fixed if self.rigid else p[self.ns :])

    def _one(self) -> None:
        step = self.steps + 1
        dt, ns, stent = self.dt, self.ns, self.stent
        p = self.p
        if step <= self.ramp_steps + 1 and self.ramp_steps:
            stent.set_ramp(self.model.stent, (step - 1) / self.ramp_steps, self.ramp_start)
        self._segs.update(p)
        self._loads(p, dt)
        t_s0 = time.perf_counter()
        self.space.step(dt)
        self.t_space += time.perf_counter() - t_s0
        self.steps = step
        self.p, self.v, self.ang, self.w = p, v, _, _ = self._read()
        t = step * dt
        self.guard.finite(step, p, v)
        speeds = np.hypot(v[:, 0], v[:, 1])
        vmax = float(speeds.max())
        # Settling ignores each ring's rigid rotation: a frictionless stent in a round or
        # rigid wall may turn for ever at constant shape.
        v_settle = float(_derotated_speeds(p, v, ns, self.rigid).max())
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
            _check_sides(*self._split(p), t)
        calm, settled = self.settle.update(step, t, v_settle)
        if calm:
            self.window.add(
                PymunkEngine._wall_impulses(
                    self.space,
                    self.alay,
                    self._split(p)[1],
                    self.ids,
                    self.id_order,
                    self.stent_id_set,
                    ns,
                    self.rigid,
                )
            )
        else:
            self.window.reset()
        self.frames.after(step, *self._split(p))
        if settled:
            self.status = "settled"
            self.done = True
        elif step >= self.n_max:
            self.done = True

    def state(self) -> RunState:
        """A copy of the current poses and read-outs (see :class:`.base.RunState`)."""
        stent_xy, aorta_xy = (x.copy() for x in self._split(self.p))
        return RunState(
            steps=self.steps,
            t_s=self.steps * self.dt,
            dt_s=self.dt,
            stent_xy=stent_xy,
            aorta_xy=aorta_xy,
            energy_mNmm=self.guard.e_last,
            settled=self.status == "settled",
            done=self.done,
            contact_force_mN=self.window.mean_force(),
        )

    def finish(self) -> RawRun:
        """The record of the run (see :class:`.base.Run`)."""
        if self.error is not None:
            raise self.error
        step = self.steps
        self.frames.last(step, *self._split(self.p))
        stent_xy, aorta_xy = (x.copy() for x in self._split(self.p))
        _check_sides(stent_xy, aorta_xy, step * self.dt)
        res = residual(self.model, stent_xy, aorta_xy, self.contact_gap)
        space, choice, knobs = self.space, self.choice, self.knobs
        return RawRun(
            status=self.status,
            steps=step,
            sim_time_s=step * self.dt,
            dt_s=self.dt,
            stent_xy=stent_xy,
            aorta_xy=aorta_xy,
            contact_force_mN=self.window.mean_force(),
            frames=self.frames.frames,
            flags=tuple(choice.flags),
            contact_thickness_mm=self.contact_gap,
            diagnostics=PymunkDiagnostics(
                energy_initial_mNmm=self.guard.e0,
                energy_final_mNmm=self.energy(),
                energy_max_mNmm=self.guard.e_max,
                wall_time_loop_s=self.wall_time_s,
                dt_source=choice.source,
                dt_bound_s=choice.dt_stable,
                solver=self.model.solver,
                residual_rel=res.rel,
                residual_max_mN=res.max_mN,
                kinetic_resets=0,
                dt_stable_s=choice.dt_stable,
                dt_damping_s=choice.dt_damping,
                dt_contact_s=choice.dt_contact,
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
                ramp_s=knobs.ramp_s,
                settle_hold_s=self.settle_hold,
            ),
        )


class _Segments:
    """The contact segments of the rings, re-set lazily in one vectorised pass.

    Physical time (``tip_gap``): segment ``i`` runs along body ``i``'s axis from one tip gap
    past node ``i`` to one short of node ``i+1``, ``[g, L - g]`` (module docstring). The
    relaxation: the whole edge and a little more, ``[0, L + tol]``, so that it always covers
    ``[0, L]`` (which part may take a contact is decided by :class:`_ContactFeatures`). A
    segment is re-set (one raw cffi call) only when its far end moved by more than ``tol``
    since it was last set (``tol`` per ring; 0: whenever it moved).
    """

    def __init__(self, rings: list[_RingBodies], tols: list[float], tip_gap: bool):
        nxt, tol, start, shapes, off = [], [], [], [], 0
        for r, t in zip(rings, tols, strict=True):
            n = len(r.bodies)
            nxt.append(off + r._next)
            tol.append(np.full(n, t))
            start.append(np.full(n, r.gap if tip_gap else 0.0))
            shapes += r._cshapes
            off += n
        self.next, self.tol, self.start = (np.concatenate(a) for a in (nxt, tol, start))
        self.shift = -self.start  # far end: L - g (tip gap) or L (+ overshoot)
        self.over = np.zeros(off) if tip_gap else self.tol
        self.shapes = shapes
        self.set_len = np.full(off, -np.inf)
        self.fn = lib.cpSegmentShapeSetEndpoints

    def update(self, p: np.ndarray) -> None:
        """Re-set the segments whose far end moved past the tolerance (positions ``p``)."""
        d = p[self.next] - p
        e = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) + self.shift
        idx = np.flatnonzero(np.abs(e - self.set_len) > self.tol)
        if not len(idx):
            return
        self.set_len[idx] = e[idx]
        cs, f, end = self.shapes, self.fn, e[idx] + self.over[idx]
        for i, a, b in zip(idx.tolist(), self.start[idx].tolist(), end.tolist(), strict=True):
            f(cs[i], (a, 0.0), (b, 0.0))


class _ContactFeatures:
    """Node-to-segment contacts for the relaxation: each contact on the feature it belongs to.

    The equilibrium check (:func:`.equilibrium.residual`) balances frictionless node-to-edge
    reactions ([Wriggers2006] ch. 5): a node touching the *face* of an edge pushes along the
    edge's normal, shared ``(1 - R, R)`` by the edge's end nodes; a node in the *vertex region*
    of a convex corner (the Voronoi region of the vertex, [Ericson2005] 5.1) pushes the
    corner node along any normal of the corner's cone. pymunk's shapes cover the same
    surface, but a contact taken by the wrong shape moves its load to the wrong node: the far
    cap of body ``k``'s segment lies on node ``k+1``, yet a force there acts on body ``k``,
    whose groove passes only the part across the edge to node ``k+1`` (the part along the edge
    stays on node ``k``); a circle touching a circle near, not at, a corner pushes along a
    slanted line. Either leaves a residual of the order of ``r / L`` of the contact force
    that the relaxation cannot remove (``docs/robustness.md``, "pymunk relaxation").

    This ``pre_solve`` of the stent-wall pair keeps exactly the residual's contacts:

    * a node's circle against the other ring's segment ``k`` when the circle's centre projects
      inside the edge (``0 < x < L_k``, the face): pymunk's normal is then the edge normal
      and the groove shares the push ``(1 - R, R)``;
    * a stent node's circle against the start cap of wall segment ``k`` (``x <= 0``) while
      beyond the end of edge ``k - 1``: the vertex region of wall node ``k``, whose own body
      takes the push (a wall node at a stent corner is that corner's contact on the wall, as
      in the residual, so the reverse pair is not processed);
    * no other pair this step: a far cap is rejected here; circle-circle and segment-segment
      pairs are never built (the shapes' filter categories, :data:`_MASK`). The shapes stay
      in the space; every node stays ``r_s + r_w`` off the other ring's edges, so no edge
      can cross another without a node crossing it first.

    A rigid wall gets a static circle on each node so that its corners are nodes too.
    Measured in ``docs/robustness.md`` ("pymunk relaxation").
    """

    def __init__(
        self, space: pymunk.Space, rings: list[_RingBodies], wall_xy: np.ndarray | None = None
    ):
        # Keyed by the C shapes (pre_solve reads them with raw cffi calls, no wrappers):
        #: segment -> its body, the next and the previous body (C bodies), on the stent
        self._rs: dict = {}
        #: static wall segment -> (start, unit direction, length, previous edge's of those)
        self._rf: dict = {}
        #: node circle -> its C body (None: a static circle), its offset, on the stent
        self._rc: dict = {}
        shapes: list[pymunk.Shape] = []
        for r in rings:
            b, n = [x._body for x in r.bodies], len(r.bodies)
            for k, sh in enumerate(r.segments):
                self._rs[sh._shape] = (
                    b[k],
                    b[(k + 1) % n],
                    b[k - 1],
                    sh.collision_type == STENT_TYPE,
                )
            shapes += [sh for body in r.bodies for sh in body.shapes]
        if wall_xy is not None:
            shapes += self._static_features(space, wall_xy)
        for shape in shapes:
            body, stent = shape.body, shape.collision_type == STENT_TYPE
            assert body is not None  # every shape here is on a ring body or the static body
            if isinstance(shape, pymunk.Circle):
                cb = None if body is space.static_body else body._body
                self._rc[shape._shape] = (cb, tuple(shape.offset), stent)
            cat = _CATEGORY[isinstance(shape, pymunk.Circle), stent]
            shape.filter = pymunk.ShapeFilter(shape.filter.group, cat, _MASK[cat])
        self._pa, self._pb = ffi.new("cpShape *[1]"), ffi.new("cpShape *[1]")
        space.on_collision(STENT_TYPE, WALL_TYPE, pre_solve=self.pre_solve)

    def _static_features(self, space: pymunk.Space, xy: np.ndarray) -> list[pymunk.Shape]:
        """A rigid wall: its static segments' geometry, and a static circle on every node.

        The circles (radius of the segments) let a wall corner touch a stent face as a node,
        which the rule above needs; on the static body they add no degree of freedom.
        Returns the segments and the circles.
        """
        n = len(xy)
        d = np.roll(xy, -1, axis=0) - xy
        L = np.hypot(d[:, 0], d[:, 1])
        u = d / L[:, None]
        segs = [sh for sh in space.static_body.shapes if isinstance(sh, pymunk.Segment)]
        radius = segs[0].radius if segs else 0.0
        for sh in segs:
            k = int(np.argmin(np.hypot(*(xy - np.array(sh.a)).T)))
            j = (k - 1) % n
            self._rf[sh._shape] = (*xy[k], *u[k], L[k], *xy[j], *u[j], L[j])
        circles = []
        for x, y in xy.tolist():
            c = pymunk.Circle(space.static_body, radius, (x, y))
            c.filter, c.collision_type = segs[0].filter, WALL_TYPE
            c.friction, c.elasticity = 0.0, segs[0].elasticity
            circles.append(c)
        space.add(*circles)
        return [*segs, *circles]

    def pre_solve(self, arb: pymunk.Arbiter, _space: pymunk.Space, _data) -> None:
        """Process the pair only if it is a node-to-face or node-in-vertex-region contact.

        Raw cffi reads of the two shapes and the bodies' poses (the Python part of a step's
        contacts: pymunk has no batch form of a per-pair decision).
        """
        pa, pb, circ, cab = self._pa, self._pb, self._rc, arb._arbiter
        lib.cpArbiterGetShapes(cab, pa, pb)
        a, b = pa[0], pb[0]
        c, s = (a, b) if a in circ else (b, a)  # the filter categories: one circle, one segment
        cb, off, c_stent = circ[c]
        qx, qy = off if cb is None else _xy(cb)
        geo = self._rs.get(s)
        if geo is None:  # a static wall segment (a shape of neither kind: pymunk's default)
            fixed = self._rf.get(s)
            lib.cpArbiterSetProcessCollision(
                cab, True if fixed is None else _fixed_rule(qx, qy, fixed)
            )
            return
        body, nxt, prv, s_stent = geo
        ox, oy = _xy(body)
        ang = lib.cpBodyGetAngle(body)
        x = (qx - ox) * math.cos(ang) + (qy - oy) * math.sin(ang)
        if x > 0.0:
            nx, ny = _xy(nxt)
            ok = x < math.sqrt((nx - ox) ** 2 + (ny - oy) ** 2)
        elif s_stent and not c_stent:
            # a wall node at a stent corner: that corner's contact on the wall (the stent's
            # side); a stent node at another stent node's corner (self-contact) is a
            # node-to-node contact of two true nodes, kept in its vertex region below
            ok = False
        else:
            px, py = _xy(prv)
            pang = lib.cpBodyGetAngle(prv)
            xp = (qx - px) * math.cos(pang) + (qy - py) * math.sin(pang)
            ok = xp >= math.sqrt((ox - px) ** 2 + (oy - py) ** 2)
        lib.cpArbiterSetProcessCollision(cab, ok)


def _xy(body) -> tuple[float, float]:
    v = lib.cpBodyGetPosition(body)
    return v.x, v.y


def _fixed_rule(qx: float, qy: float, fixed: tuple[float, ...]) -> bool:
    """The rule on a static wall segment: face ``0 < x < L``, or beyond the previous edge."""
    ax, ay, ux, uy, L, px, py, vx, vy, Lp = fixed
    x = (qx - ax) * ux + (qy - ay) * uy
    if x > 0.0:
        return x < L
    return (qx - px) * vx + (qy - py) * vy >= Lp


#: Filter categories of the relaxation's shapes, by (is a node circle, is on the stent).
_CATEGORY = {(True, True): 1, (False, True): 2, (True, False): 4, (False, False): 8}
#: A node circle meets only segments, a segment only node circles (the pairs
#: :meth:`_ContactFeatures.pre_solve` can keep), so pymunk never builds the other pairs.
_MASK = {1: 2 | 8, 2: 1 | 4, 4: 2, 8: 1}


def _lengthen_tissue_arms(space: pymunk.Space, rb: _RingBodies, ring: Ring, factor: float) -> None:
    """Move the static anchors of a ring's tissue springs ``factor`` ring circumferences away.

    The two orthogonal springs of :meth:`_RingBodies._tissue` give ``-k_t d`` to
    ``O(|d| / arm)``; at the default arm that error is a residual floor of about 1e-5 on hard
    tissue (``docs/robustness.md``). A longer arm leaves the force exact to ``|d| / arm``
    (1e-7 for a millimetre at 1e4 circumferences) and the stiffness unchanged.
    """
    arm = factor * ring.rest_circumference
    row = {b: i for i, b in enumerate(rb.bodies)}
    for con in rb.constraints:
        if not isinstance(con, pymunk.DampedSpring) or con.b is not space.static_body:
            continue
        x0, y0 = (float(v) for v in ring.anchor_xy[row[con.a]])
        ax, ay = con.anchor_b
        con.anchor_b = (x0 + arm, y0) if abs(ax - x0) > abs(ay - y0) else (x0, y0 + arm)
        con.rest_length = arm


def relaxation_model(model: Model) -> Model:
    """The model the quasi-static pymunk solve steps: fictitious masses, no dampers.

    Every node gets the mass of :func:`.relax.relaxation_masses` (its own Gershgorin bound:
    pymunk's contacts are velocity constraints, not springs, so they need no coupling term)
    for the pseudo step :data:`.relax.DT`; edge, bending and tissue dampers are removed
    (they do no work at rest and kinetic damping replaces them; a damper-only tissue spring
    disappears); contacts are inelastic. Stiffnesses, laws and loads are unchanged, so the
    static equilibrium is the model's.
    """
    rings = []
    for r in (model.stent, model.aorta):
        zeros = np.zeros(r.n)
        rings.append(
            replace(
                r,
                mass=relax.relaxation_masses(r, relax.DT),
                b_edge=zeros,
                b_ang=zeros,
                b_tissue=zeros,
            )
        )
    return replace(model, stent=rings[0], aorta=rings[1], response="nonrigid")


class PymunkRelaxRun(PymunkRun):
    """The pymunk engine's quasi-static solve: dynamic relaxation through ``Space.step``.

    The space of :class:`PymunkRun` built on :func:`relaxation_model` (same stiffnesses,
    fictitious masses, no dampers), stepped with the pseudo step :data:`.relax.DT`:

    * **kinetic damping** ([Barnes1999]): after every step the bodies' kinetic energy is
      read (one ``pymunk.batch`` call); when it falls, all velocities are set to zero (one
      batch write);
    * a **velocity cap**: a step that would move a node more than :data:`.relax.CAP_GAP` of
      the contact thickness ``r_s + r_w`` is scaled down (all velocities by one factor;
      pymunk has no continuous collision detection);
    * contacts by pymunk's own solver (inelastic), each on its own feature
      (:class:`_ContactFeatures`: node-to-face or node-in-vertex-region, whole-edge segments,
      :class:`_Segments`), so that pymunk's equilibrium is the one the residual checks;
      :data:`.relax.ITERATIONS` solver iterations (sequential impulses converge with the
      iteration count, [Catto2005]; 10 left a pseudo-equilibrium on stiff supported walls)
      and tissue-spring anchors :data:`.relax.TISSUE_ARM_FACTOR` circumferences away
      (:func:`_lengthen_tissue_arms`);
    * **convergence on the residual** (:func:`.equilibrium.residual` with the contact
      thickness) below the preset's :data:`.relax.QS_TOL`, checked every
      :data:`.relax.FULL_CHECK_EVERY` steps and on every step after a kinetic reset whose
      net-force proxy ``max m |v| / dt`` (one step from rest, the velocity is the net
      force's impulse, contact reactions included) is already below the tolerance; an
      unconverged run ends at :func:`.relax.qs_max_steps` steps with status ``time_limit``.
    """

    def __init__(self, model: Model, flags: tuple[str, ...] = ()):
        self.source_model = model
        relaxed = relaxation_model(model)
        choice = adapter.DtChoice(
            relax.DT,
            adapter.dt_stable(relaxed),
            math.inf,
            math.inf,
            "quasi-static (pseudo step)",
            list(flags),
        )
        knobs = adapter.Preset(dt_fraction=1.0, segment_tolerance=relax.SEGMENT_TOLERANCE)
        super().__init__(relaxed, choice, knobs)
        self.tol = relax.QS_TOL[model.quality]
        self.n_max = relax.qs_max_steps(model.quality, model.stent.n + model.aorta.n)
        self.done = False
        self.damper = relax.KineticDamper()
        self.cap = relax.CAP_GAP * self.contact_gap
        self.last_residual = math.inf
        lay = get_body_layout(BodyFields.VELOCITY | BodyFields.ANGULAR_VELOCITY)
        self._vlay = lay
        self._vbuf = Buffer()
        get_space_bodies(self.space, BodyFields.VELOCITY | BodyFields.ANGULAR_VELOCITY, self._vbuf)
        self._vrec = np.frombuffer(self._vbuf.float_buf()).reshape(self.n_rows, -1).copy()
        self._ov = lay[BodyFields.VELOCITY][0]
        self._ow = lay[BodyFields.ANGULAR_VELOCITY][0]
        self._m2 = np.repeat(self.mass, 2)
        self._psys = ParticleSystem([model.stent, model.aorta])
        tol = relax.SEGMENT_TOLERANCE
        self._segs = _Segments(self._rings, [tol * r.radius for r in self._rings], False)
        self._after_reset = False
        self._scale = residual(model, *self._split(self.p), self.contact_gap, self._psys).scale_mN

    def _configure_space(self) -> None:
        """The relaxation's space settings (class docstring), before the batch rows."""
        space, model = self.space, self.model
        space.iterations = relax.ITERATIONS
        for con in space.constraints:
            # Joint error correction per pseudo step (pymunk's default corrects 99.8 % of
            # a joint's error per unit time, i.e. per step here, which destabilised rings
            # of 500 nodes: energy growth, benchmarks/scaling.py).
            con.error_bias = relax.JOINT_ERROR_BIAS
        self._rings = [self.stent] + ([self.wall] if self.wall else [])
        for rb, ring in zip(self._rings, (model.stent, model.aorta), strict=False):
            _lengthen_tissue_arms(space, rb, ring, relax.TISSUE_ARM_FACTOR)
        wall_xy = model.aorta.init_xy if self.rigid else None
        self._features = _ContactFeatures(space, self._rings, wall_xy)
        if self._self_contact_begin is not None:  # the same feature rule on stent self-contact
            space.on_collision(
                STENT_TYPE,
                STENT_TYPE,
                begin=self._self_contact_begin,
                pre_solve=self._features.pre_solve,
            )

    def _set_velocities(self, v: np.ndarray, w: np.ndarray) -> None:
        rec = self._vrec
        rec[self.rows, self._ov : self._ov + 2] = v
        rec[self.rows, self._ow] = w
        self._vbuf.set_float_buf(rec.tobytes())
        set_space_bodies(self.space, BodyFields.VELOCITY | BodyFields.ANGULAR_VELOCITY, self._vbuf)

    def _one(self) -> None:
        """One relaxation step: the lean loop (issue 13 item 3; ``docs/engines.md``).

        Per step only what the method needs: the lazy segment update (both rings in one
        vectorised pass), ``Space.step``, one batch read and the kinetic energy; the NaN,
        energy, side and residual checks every :data:`.relax.CHECK_EVERY` steps.
        """
        step = self.steps + 1
        dt = self.dt
        self._segs.update(self.p)
        self._loads(self.p, dt)
        t_s0 = time.perf_counter()
        self.space.step(dt)
        self.t_space += time.perf_counter() - t_s0
        self.steps = step
        p, v, ang, w = self._read()
        vf = v.ravel()
        v2 = vf * vf
        ke = 0.5 * float(v2 @ self._m2 + (w * w) @ self.moment)
        check = step % relax.FULL_CHECK_EVERY == 0
        if self._after_reset:  # one step from rest: m v / dt is the net force (a proxy)
            self._after_reset = False
            proxy = float(np.sqrt(np.max(v2.reshape(-1, 2).sum(axis=1) * self._m2[::2] ** 2)))
            check |= proxy / dt <= self.tol * self._scale
        if self.damper.peak(ke):
            self._after_reset = True
            v, w = np.zeros_like(v), np.zeros_like(w)
            self._set_velocities(v, w)
        elif 2.0 * float(v2.max()) * dt * dt > self.cap * self.cap:  # |v|^2 <= 2 max(v_i^2)
            s = float(np.sqrt(np.max(np.sum(v * v, axis=1)))) * dt
            self.max_step = max(self.max_step, s)
            if s > self.cap:
                v, w = v * (self.cap / s), w * (self.cap / s)
                self._set_velocities(v, w)
        self.p, self.v, self.ang, self.w = p, v, ang, w
        if self.frames.every:
            self.frames.after(step, *self._split(p))
        if step % relax.CHECK_EVERY == 0:
            self.guard.finite(step, p, v)
            if step % (relax.CHECK_EVERY * 5) == 0:
                self.guard.energy_check(step)
                _check_sides(*self._split(p), step * dt)
        if check:
            self.guard.finite(step, p, v)
            res = residual(self.source_model, *self._split(p), self.contact_gap, self._psys)
            self.last_residual = res.rel
            self._scale = res.scale_mN
            if res.rel <= self.tol:
                self.status = "settled"
                self.done = True
                return
        if step >= self.n_max:
            self.done = True

    def finish(self) -> RawRun:
        """The record of the relaxation (see :class:`.base.Run`); contact from the reactions."""
        raw = super().finish()
        res = residual(self.source_model, raw.stent_xy, raw.aorta_xy, self.contact_gap)
        assert isinstance(raw.diagnostics, PymunkDiagnostics)  # made by the pymunk run
        diag = replace(raw.diagnostics, solver="quasi_static", kinetic_resets=self.damper.resets)
        return replace(raw, contact_force_mN=res.wall_force_mN, diagnostics=diag)


class PymunkEngine:
    """pymunk engine: construction A bodies, springs and pymunk contacts (module docstring).

    Parameters
    ----------
    knobs : adapter.Preset, optional
        Replaces the quality preset's knobs (time-step fraction, solver iterations,
        sheath-release ramp, drag, settle window, segment tolerance); for benchmarks.
        The quality, a user time step and the stability check come from the Model.
    """

    name = "pymunk"

    def __init__(self, *, knobs: adapter.Preset | None = None):
        self.knobs = knobs

    def preset(self, model: Model) -> adapter.Preset:
        """The knobs this engine uses for ``model``: ``knobs`` or the quality's preset."""
        return self.knobs if self.knobs is not None else adapter.preset(model.quality)

    def choose_dt(self, model: Model) -> adapter.DtChoice:
        """The time step this engine will use for ``model`` (see :func:`.adapter.choose_dt`)."""
        return adapter.choose_dt(
            model,
            quality=model.quality,
            dt_user=model.dt_user,
            stability_check=model.stability_check,
            knobs=self.knobs,
        )

    def start(self, model: Model) -> PymunkRun:
        """Choose the step (refusing a user step above the pymunk bound), build the space.

        ``model.solver == 'quasi_static'``: the dynamic relaxation of
        :class:`PymunkRelaxRun` (pseudo step, fictitious masses; ``dt_s`` is not used).
        """
        if model.solver == "quasi_static":
            flags = ("dt_s is not used by the quasi-static solve",) if model.dt_user else ()
            return PymunkRelaxRun(model, flags)
        return PymunkRun(model, self.choose_dt(model), self.preset(model))

    def run(self, model: Model, *, progress: Progress | None = None) -> RawRun:
        """Run the model until it settles or reaches ``model.t_max`` (see :class:`PymunkRun`).

        Raises
        ------
        InputError
            If a user-given dt is above the pymunk stability bound (``'refuse'``).
        SimulationUnstable
            On NaN or inf, on energy growth above 1.5x the initial energy (the model has
            no energy source), on a node that moves more than ``r_stent + r_wall`` in one
            step (pymunk's contacts could not follow: tunnelling), or when a node ends up
            on the wrong side of the other ring.
        """
        return drive(self.start(model), model.t_max, progress)

    @staticmethod
    def _wall_impulses(space, alay, wall_xy, ids, id_order, stent_ids, ns, rigid) -> np.ndarray:
        """Normal impulse the stent gave each wall node in the last step, mN s.

        Rows of ``get_space_arbiters`` are in native order (docs/pymunk_behaviour.md §3.5),
        so the wall side of each row is found from the body ids. Cached rows of separated
        pairs have zero impulse and add nothing. The impulse of an arbiter is split over its
        (one or two) contact points equally, and each point's share over the wall edge's end
        nodes by its position along the edge, ``(1 - R, R)``, as the reference engine does.
        The wall edge is the wall body's own edge; on a rigid (static) wall the nearest
        edge.
        """
        buf = Buffer()
        get_space_arbiters(space, _ARB_FIELDS, buf)
        out = np.zeros(len(wall_xy))
        fi = np.frombuffer(buf.float_buf())
        if not len(fi):
            return out
        ii = np.frombuffer(buf.int_buf(), dtype=np.uintp).astype(np.uint64)
        fs, is_ = alay.float_stride, alay.int_stride
        fr = fi.reshape(-1, fs)
        ir = ii.reshape(-1, is_)
        a_id = ir[:, alay[ArbiterFields.BODY_A_ID][0]]
        b_id = ir[:, alay[ArbiterFields.BODY_B_ID][0]]
        count = ir[:, alay[ArbiterFields.CONTACT_COUNT][0]].astype(int)
        o = alay[ArbiterFields.TOTAL_IMPULSE][0]
        jn = np.hypot(fr[:, o], fr[:, o + 1])
        a_is_stent = np.isin(a_id, stent_ids)
        wall_id = np.where(a_is_stent, b_id, a_id)
        keep = (count > 0) & (jn > 0) & ~(a_is_stent & np.isin(b_id, stent_ids))  # no self-contact
        n = len(wall_xy)
        for k in np.flatnonzero(keep):
            pts = []
            for c in range(int(count[k])):
                side = "B" if a_is_stent[k] else "A"
                fld = getattr(ArbiterFields, f"POINT_{side}_{c + 1}")
                off = alay[fld][0]
                pts.append(fr[k, off : off + 2])
            for q in pts:
                if rigid:
                    e = _nearest_edge(wall_xy, q)
                else:
                    pos = np.searchsorted(ids[id_order], wall_id[k])
                    e = int(id_order[pos]) - ns
                a, b = wall_xy[e], wall_xy[(e + 1) % n]
                d = b - a
                R = float(np.clip(np.dot(q - a, d) / np.dot(d, d), 0.0, 1.0))
                share = jn[k] / len(pts)
                out[e] += share * (1 - R)
                out[(e + 1) % n] += share * R
        return out


def _nearest_edge(xy: np.ndarray, q: np.ndarray) -> int:
    a = xy
    d = np.roll(xy, -1, axis=0) - a
    R = np.clip(np.sum((q - a) * d, axis=1) / np.sum(d * d, axis=1), 0.0, 1.0)
    c = a + R[:, None] * d
    return int(np.argmin(np.hypot(*(c - q).T)))


def _check_sides(stent_xy: np.ndarray, aorta_xy: np.ndarray, t: float) -> None:
    """Raise if a stent node is outside the wall or a wall node inside the stent.

    The segments keep the centrelines ``r_stent + r_wall - slop > 0`` apart, so the check
    needs no tolerance: any wrong-side node has tunnelled.
    """
    out = ~points_inside(stent_xy, aorta_xy)
    inn = points_inside(aorta_xy, stent_xy)
    if np.any(out) or np.any(inn):
        which = (
            f"stent node {int(np.argmax(out))} outside the wall"
            if np.any(out)
            else f"wall node {int(np.argmax(inn))} inside the stent"
        )
        raise SimulationUnstable(
            f"pymunk engine: {which} at t = {t:.4g} s: a node tunnelled through the other "
            "ring (pymunk has no continuous collision detection); lower dt_s"
        )


class _Pressure:
    """Internal pressure line loads (``Ring.pressure_line_load``) as body forces.

    Edge ``i`` of a ring carries ``q L_i`` along its outward normal (right of a
    counter-clockwise ring: ``q (d_y, -d_x)`` for the edge vector ``d``), half on each end
    node, as in the reference engine. The forces of all bodies are set with one
    ``pymunk.batch.set_space_bodies(FORCE)`` call per step (pymunk clears body forces after
    every step); the buffer covers every row of the space, the static body's row with 0
    (docs/pymunk_behaviour.md §6: ``set_space_bodies`` walks the same list).
    """

    def __init__(self, parts: list[tuple[Ring, slice]], rows: np.ndarray, n_rows: int):
        #: per loaded ring: q / 2, its slice of the bodies, its batch rows, next and previous node
        self.parts = [
            (0.5 * float(r.pressure_line_load), sl, rows[sl], *_neighbours(r.n))
            for r, sl in parts
            if r.pressure_line_load
        ]
        lay = get_body_layout(BodyFields.FORCE)
        self.off = lay[BodyFields.FORCE][0]
        self.f = np.zeros((n_rows, lay.float_stride))
        self.buf = Buffer()

    def __bool__(self) -> bool:
        return bool(self.parts)

    def apply(self, space: pymunk.Space, p: np.ndarray) -> None:
        """Set the pressure forces for the next step from the positions ``p``."""
        o, f = self.off, self.f
        for hq, sl, rows, nxt, prv in self.parts:
            x = p[sl]
            d = x[nxt] - x
            fe = np.empty_like(d)
            fe[:, 0], fe[:, 1] = hq * d[:, 1], hq * -d[:, 0]
            f[rows, o : o + 2] = fe + fe[prv]
        self.buf.set_float_buf(f.tobytes())
        set_space_bodies(space, BodyFields.FORCE, self.buf)


def _neighbours(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Next and previous node of every node of an ``n``-node ring."""
    return np.arange(1, n + 1) % n, np.arange(-1, n - 1) % n


class _Energy:
    """Kinetic plus elastic energy of the bodies, mN mm (as the reference's, plus rotation).

    The angular term uses the bodies' angles, which is what the rotary springs see. An
    ``edge_law`` counts with :func:`.adapter.edge_energy`, a pressure with its potential
    ``-q (A - A0)`` (the work of a 2D pressure), as in the reference engine.
    """

    def __init__(self, stent: Ring, aorta: Ring | None):
        self.rings = [stent] + ([aorta] if aorta is not None else [])
        self.rest_rot = [adapter.rotary_rest_angles(r) for r in self.rings]
        self.area0 = [signed_area(r.init_xy) for r in self.rings]

    def __call__(self, p, v, ang, w, mass, moment) -> float:
        e = 0.5 * float(np.sum(mass * np.sum(v * v, axis=1)) + np.sum(moment * w * w))
        o = 0
        for r, rest, a0 in zip(self.rings, self.rest_rot, self.area0, strict=True):
            x, a = p[o : o + r.n], ang[o : o + r.n]
            L = np.hypot(*(np.roll(x, -1, axis=0) - x).T)
            e += float(np.sum(adapter.edge_energy(r, L)))
            e += 0.5 * float(np.sum(r.k_ang * (np.roll(a, 1) - a - rest) ** 2))
            e += 0.5 * float(np.sum(r.k_tissue * np.sum((x - r.anchor_xy) ** 2, axis=1)))
            if r.pressure_line_load:
                e -= float(r.pressure_line_load) * (signed_area(x) - a0)
            o += r.n
        return e
