"""The report's chapter 4 particle model, literally, in numpy (the reference engine).

* Linear spring-damper on every edge, ``F = k (l - l0) + b dv`` along the edge (4.1.1, 4.1).
* Angular spring-damper on every node triple, forces ``F0 = k dtheta / |r0|^2 x r0`` and
  ``F2 = -k dtheta / |r2|^2 x r2`` on the outer nodes and the reaction ``-(F0 + F2)`` on
  the middle node (4.1.2, 4.2-4.3); the damper uses ``b dtheta/dt`` the same way.
* Tissue springs tie aorta nodes to their initial places (5.1.3).
* Euler integration, ``x += v dt + a dt^2 / 2``, ``v += a dt`` (4.6-4.7), after a check of
  the stability bound (4.8) in :func:`choose_dt`.
* Collision detection by signed distance and the ``R`` test (4.9-4.11), stent nodes
  against aorta edges and aorta nodes against stent edges.
* Three collision responses: simple (4.4.1), rigid with restitution (4.4.2, 4.12-4.17) and
  non-rigid with projection (4.4.3).

Where the report is silent or its algorithm needs a completion, this module says so in
the docstring of the function concerned (``docs/engines.md`` collects them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry import points_inside
from . import tissue
from ._run import ContactWindow, Frames, Guard, SettleMonitor, Stepper, n_steps_max
from .base import RawRun, ReferenceDiagnostics, RunState
from .equilibrium import residual
from .model import Model, Ring, check_user_dt
from .particles import ParticleSystem, _cross, _perp, euler_step, gershgorin, short_edges

__all__ = ["ReferenceRun", "start", "find_contacts", "stability_dt", "choose_dt", "DT_FRACTION"]


def find_contacts(
    x: np.ndarray, nodes: np.ndarray, ring: np.ndarray, inside_is_correct: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Penetrating nodes of one ring through another ring's edges (report 4.3).

    For each candidate node ``Q`` and each edge ``M1 M2`` the report's signed distance
    (4.9-4.10) and ``R`` (4.11) are computed. Completion: a node has penetrated when it is on
    the wrong side of the other ring as a whole (even-odd test), which avoids counting far
    edges of a non-convex wall whose lines the node happens to be below; its contact edge
    is the nearest one, with ``R`` clamped to ``[0, 1]``, so that a node pushing through a
    wall *vertex* (where ``R`` of both edges is outside ``(0, 1)``) is caught too.

    ``x`` all node positions, mm; ``nodes`` the rows to test against the other ring's rows
    ``ring`` (counter-clockwise), inside it if ``inside_is_correct``. Returns ``(q, ia, ib,
    R, n, depth)`` per contact: node row, edge end rows, clamped ``R``, unit normal toward
    where the node belongs, penetration depth (mm).
    """
    poly = x[ring]
    q = x[nodes]
    inside = points_inside(q, poly)
    bad = ~inside if inside_is_correct else inside
    if not np.any(bad):
        empty = np.zeros(0, dtype=int)
        return empty, empty, empty, np.zeros(0), np.zeros((0, 2)), np.zeros(0)
    qb, a = q[bad], poly
    d = np.roll(poly, -1, axis=0) - a
    dd = np.sum(d * d, axis=1)
    rel = qb[:, None, :] - a[None, :, :]
    R = np.sum(rel * d[None], axis=2) / dd[None]  # eq. (4.11)
    Rc = np.clip(R, 0.0, 1.0)
    closest = a[None] + Rc[..., None] * d[None]
    dist = np.hypot(*(qb[:, None, :] - closest).transpose(2, 0, 1))
    k = np.argmin(dist, axis=1)
    rows = np.arange(len(qb))
    Rk = Rc[rows, k]
    face = (R[rows, k] > 0) & (R[rows, k] < 1)
    # Edge normal (4.9): left of a counter-clockwise ring points inside.
    n_edge = _perp(d[k]) / np.sqrt(dd[k])[:, None]
    if not inside_is_correct:
        n_edge = -n_edge
    to_surface = closest[rows, k] - qb
    depth = dist[rows, k]
    n_vertex = to_surface / np.maximum(depth, 1e-300)[:, None]
    use_vertex = (~face) & (depth > 1e-12)
    n = np.where(use_vertex[:, None], n_vertex, n_edge)
    return nodes[bad], ring[k], ring[(k + 1) % len(ring)], Rk, n, depth


#: Quality preset -> fraction of the eq. (4.8) bound used as the time step.
DT_FRACTION = {"fast": 0.9, "balanced": 0.5, "accurate": 0.15}
#: Largest time step of a preset, s.
DT_CAP_S = 0.05


def stability_dt(ring: Ring, factor: float = 1.0) -> np.ndarray:
    """Largest stable time step per node from the report's eq. (4.8), s.

    Eq. (4.8) gives ``K_max ~ M / (pi^2 dt^2)``. The stiffness seen by node ``i`` is that of
    its worst (zig-zag) mode: ``K = 4 k_edge + 16 k_ang / L^2 + k_tissue`` (the factors are
    the eigenvalue bounds of the ring's stiffness matrix), with ``L`` the shortest edge at
    the node in the initial or rest shape. The damping counterpart ``b_eff dt / m <= 1``
    (explicit damping, ``b_eff = 4 b_edge + 16 b_ang / L^2 + b_tissue``) is applied too.
    Returns ``inf`` where a node has no stiffness and no damping.
    """
    b_e = np.maximum(ring.b_edge, np.roll(ring.b_edge, 1))
    K = gershgorin(ring)
    B = 4 * b_e + 16 * ring.b_ang / short_edges(ring) ** 2 + ring.b_tissue
    with np.errstate(divide="ignore"):
        dt_k = np.where(K > 0, np.sqrt(ring.mass / (math.pi**2 * np.maximum(K, 1e-300))), np.inf)
        dt_b = np.where(B > 0, ring.mass / np.maximum(B, 1e-300), np.inf)
    return factor * np.minimum(dt_k, dt_b)


@dataclass(frozen=True)
class DtChoice:
    """The reference engine's time step, its eq. (4.8) bound and where the step came from."""

    dt: float
    dt_limit: float
    source: str
    flags: tuple[str, ...] = ()


def choose_dt(model: Model, knobs: object = None) -> DtChoice:
    """The reference engine's time step for ``model``: the one documented rule.

    Without a user step: ``min(DT_FRACTION[quality] * dt_limit, DT_CAP_S)``, ``dt_limit``
    the smallest eq. (4.8) bound of the moving rings (:func:`stability_dt`). A user step
    (``model.dt_user``) above the bound is refused (InputError) unless ``stability_check ==
    'force'``, when it is flagged (:func:`.model.check_user_dt`).
    """
    rings = [model.stent] if model.aorta.rigid else [model.stent, model.aorta]
    dt_limit = float(min(stability_dt(r).min() for r in rings))
    flags: list[str] = []
    if model.dt_user is None:
        dt = min(DT_FRACTION[model.quality] * dt_limit, DT_CAP_S)
        source = f"quality {model.quality!r}"
    else:
        dt, source = float(model.dt_user), "user"
        why = f"the stability bound {dt_limit:.3g} s of report eq. (4.8) for these stiffnesses"
        why += ", masses and node counts"
        check_user_dt(dt, dt_limit, why, model.stability_check, flags)
    if not math.isfinite(dt_limit):
        dt_limit = float("inf")
    return DtChoice(dt, dt_limit, source, tuple(flags))


class ReferenceRun(Stepper):
    """One run of the reference engine, advanced step by step (the :class:`.base.Run` protocol).

    Any chunking of :meth:`step` gives the same final poses, bit for bit; ``choice`` is the
    time step of :func:`choose_dt`.
    """

    engine = "reference"

    def __init__(self, model: Model, choice: DtChoice):
        self.model = model
        self.choice = choice
        self.dt = dt = choice.dt
        self._sys = sys = ParticleSystem([model.stent, model.aorta])
        self.x = x = sys.x0.copy()
        self.v = np.zeros_like(x)
        self.ns = ns = model.stent.n
        self._stent_rows = np.arange(ns)
        self._aorta_rows = np.arange(ns, ns + model.aorta.n)
        self._inv_m = sys.inv_mass[:, None]
        self._band = 0.5 * min(
            float(np.min(np.hypot(*(x[sys.e_b] - x[sys.e_a]).T))), float(sys.L0.min())
        )
        e0 = sys.energy(x, self.v)
        self.guard = Guard(
            "reference",
            e0,
            lambda: sys.energy(self.x, self.v),
            dt,
            f"the eq. (4.8) bound {choice.dt_limit:.3g} s",
        )
        self.n_max = n_steps_max(model.t_max, dt)
        self.monitor = SettleMonitor(model.settle_speed, model.settle_hold, dt)
        self.monitor.update(0, x)
        self.frames = Frames(model.record_every, dt)
        self.frames.after(0, x[:ns], x[ns:])
        self.window = ContactWindow(len(x), dt)
        self._contacts_prev: list[tuple[np.ndarray, ...]] | None = None
        self._is_fixed = np.zeros(len(x), dtype=bool)
        self._is_fixed[sys.fixed_rows] = True
        if self.n_max <= 0:
            self.done = True

    def _one(self) -> None:
        model, sys, dt = self.model, self._sys, self.dt
        x, v = self.x, self.v
        step = self.steps + 1
        f = sys.forces(x, v)
        jn = np.zeros(len(x))
        if model.response == "nonrigid" and self._contacts_prev is not None:
            f = _transfer_forces(f, self._contacts_prev, jn, dt)
        a = f * self._inv_m
        x_new, v_new = euler_step(x, v, a, dt)
        self._contacts(x_new, v_new, jn)
        tissue.pin(x_new, v_new, sys.fixed_rows, sys.x0)
        disp = float(np.max(np.abs(x_new - x)))
        self.x, self.v, self.steps = x_new, v_new, step
        self.guard.finite(step, x_new, v_new)
        self.guard.displacement(
            step, disp, self._band, "half an edge; collision detection cannot follow (4.3)"
        )
        if self.guard.energy_due(step):
            self.guard.energy_check(step)
        self.window.add(jn)
        settled = self.monitor.update(step, x_new)
        self.frames.after(step, x_new[: self.ns], x_new[self.ns :])
        if settled:
            self.status = "settled"
            self.done = True
            return
        if self.monitor.window_start:
            self.window.reset()
        if step >= self.n_max:
            self.done = True

    def _contacts(self, x: np.ndarray, v: np.ndarray, jn: np.ndarray) -> None:
        """Detect both rings' penetrations at ``x`` and respond in place (4.3-4.4)."""
        contacts: list[tuple[np.ndarray, ...]] = []
        for nodes, ring, inside_ok in (
            (self._stent_rows, self._aorta_rows, True),
            (self._aorta_rows, self._stent_rows, False),
        ):
            c: Contact = find_contacts(x, nodes, ring, inside_ok)
            if len(self._sys.fixed_rows) and len(c[0]):  # a fixed node moves the bar instead
                c, c_fixed = tissue.split_fixed(c, self._is_fixed)
                tissue.push_bars(x, v, c_fixed)
            if len(c[0]):
                m, s = self.model, self._sys
                _respond(m.response, m.restitution, x, v, s.mass, s.inv_mass, c, jn, m.bar_inertia)
                contacts.append(c)
        self._contacts_prev = contacts if contacts else None

    def state(self) -> RunState:
        """A copy of the current poses and read-outs (see :class:`.base.RunState`)."""
        x, ns = self.x, self.ns
        return self._state((x[:ns], x[ns:]), self.guard.e_last, self.window.mean_force()[ns:])

    def finish(self) -> RawRun:
        """The record of the run (see :class:`.base.Run`)."""
        if self.error is not None:
            raise self.error
        x, ns, g, c = self.x, self.ns, self.guard, self.choice
        self.frames.last(self.steps, x[:ns], x[ns:])
        res = residual(self.model, x[:ns], x[ns:], 0.0, system=self._sys)
        e = (g.e0, self._sys.energy(x, self.v), g.e_max)
        kw = {"settle_speed_last_window_mm_per_s": self.monitor.last_speed}
        diag = self._diag(ReferenceDiagnostics, e, c.source, c.dt_limit, res, **kw)
        return self._raw((x[:ns], x[ns:]), self.window.mean_force()[ns:], c.flags, diag, res)


def start(model: Model, knobs: object = None) -> ReferenceRun:
    """The physical-time run: the step (a user step above eq. 4.8 refused), the run.

    Raises InputError for a refused user step, or ``self_contact`` (the reference engine has it
    in its quasi-static solve only).
    """
    if model.self_contact:
        raise InputError(
            "simulation.self_contact = true: the reference engine has it in its "
            "quasi-static solve only; use solver = 'quasi_static' or the pymunk engine"
        )
    return ReferenceRun(model, choose_dt(model))


Contact = tuple[np.ndarray, ...]


def _respond(
    kind: str,
    e: float,
    x: np.ndarray,
    v: np.ndarray,
    mass: np.ndarray,
    inv_mass: np.ndarray,
    contact: Contact,
    jn_acc: np.ndarray,
    bar_inertia: str,
) -> None:
    """Apply one collision response to all contacts of one ring pair, in place.

    ``simple`` (4.4.1): the node's velocity and that of the nearest bar node change sign.
    ``rigid`` (4.4.2): the impulse ``j`` of eq. (4.17) on the node and on the bar, a rigid
    body of mass ``M_cm = m1 + m2`` and inertia ``I_cm`` (see the comment at its line),
    so that the normal relative velocity at the contact point obeys eq. (4.16). The report
    assumes the bar does not rotate before the impact; we use its actual angular velocity
    (the report's case is ``omega = 0``). ``nonrigid`` (4.4.3): the same impulse with
    ``e = 0`` (the node stays on the bar) and, in the next force evaluation, the node's
    push is handed to the bar (:func:`_transfer_forces`).

    In every response the penetrating node is projected back onto the bar (the report's
    "the particle will bounce and will get another position", 5.3); velocities are only
    changed for approaching contacts (eq. 4.12 < 0). Contacts are applied together
    (Jacobi), with the velocities before any of them.
    """
    q, ia, ib, R, n, depth = contact
    xa, xb = x[ia], x[ib]
    Q = xa + R[:, None] * (xb - xa)
    x[q] = Q + 1e-9 * n
    if kind == "simple":
        v0 = v[q]
        near = np.where(R < 0.5, ia, ib)
        approaching = np.sum((v0 - v[near]) * n, axis=1) < 0
        v[q[approaching]] = -v0[approaching]
        v[near[approaching]] = -v[near[approaching]]
        return
    eps = 0.0 if kind == "nonrigid" else e
    ma, mb = mass[ia], mass[ib]
    rigid_bar = (inv_mass[ia] == 0) & (inv_mass[ib] == 0)
    M = ma + mb
    cm = (ma[:, None] * xa + mb[:, None] * xb) / M[:, None]
    va, vb = v[ia], v[ib]
    v_cm = (ma[:, None] * va + mb[:, None] * vb) / M[:, None]
    dx = xb - xa
    L2 = np.sum(dx * dx, axis=1)
    omega = _cross(dx, vb - va) / L2
    # Table 5.1 gives the bar inertia 1/12 m L^2 (a uniform rod). The bar's mass sits in
    # its two end particles, whose inertia about the centre of mass is m1 m2 / M L^2
    # (M L^2 / 4 for equal masses); using 1/12 there makes the velocity changes of eq.
    # (4.13) inconsistent with the particles' real inertia and injects energy at every
    # off-centre impact (measured: energy growth of 50 % in the round scene). The rod
    # value is kept for ``bar_inertia = 'rod'``.
    I_cm = (ma * mb / M) * L2 if bar_inertia == "point_masses" else M * L2 / 12.0
    r = Q - cm
    v_bar = v_cm + omega[:, None] * _perp(r)
    v_rel_n = np.sum((v[q] - v_bar) * n, axis=1)  # eq. (4.12)
    rxn = _cross(r, n)
    inv_M = np.where(rigid_bar, 0.0, 1.0 / M)
    inv_I = np.where(rigid_bar, 0.0, 1.0 / I_cm)
    denom = inv_mass[q] + inv_M + rxn**2 * inv_I  # eq. (4.17), n . n = 1
    j = np.where(v_rel_n < 0, -(1.0 + eps) * v_rel_n / denom, 0.0)
    np.add.at(v, q, (j * inv_mass[q])[:, None] * n)
    dv_cm = -(j * inv_M)[:, None] * n  # eq. (4.14)
    d_omega = -rxn * j * inv_I  # eq. (4.15)
    np.add.at(v, ia, dv_cm + d_omega[:, None] * _perp(xa - cm))  # eq. (4.13)
    np.add.at(v, ib, dv_cm + d_omega[:, None] * _perp(xb - cm))
    # Normal impulse felt by each node, for the contact-force read-out (mN s).
    np.add.at(jn_acc, ia, j * (1 - R))
    np.add.at(jn_acc, ib, j * R)
    np.add.at(jn_acc, q, j)


def _transfer_forces(
    f: np.ndarray, contacts: list[Contact], jn_acc: np.ndarray, dt: float
) -> np.ndarray:
    """Non-rigid response (4.4.3): the force a resting node pushes into a bar acts on the bar.

    The transferred normal force, times ``dt``, is added to ``jn_acc`` (the contact read-out
    counts it as the impulse it is).
    """
    for q, ia, ib, R, n, _depth in contacts:
        push = np.sum(f[q] * n, axis=1)
        into = np.minimum(push, 0.0)[:, None] * n
        f[q] -= into
        np.add.at(f, ia, (1 - R)[:, None] * into)
        np.add.at(f, ib, R[:, None] * into)
        mag = -np.minimum(push, 0.0) * dt
        np.add.at(jn_acc, ia, mag * (1 - R))
        np.add.at(jn_acc, ib, mag * R)
        np.add.at(jn_acc, q, mag)
    return f
