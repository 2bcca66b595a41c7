"""The static equilibrium of a Model by Newton's method on its total potential energy.

A sizing run needs only the final pose: a minimum of the model's potential energy (edge
springs or the stent's law, bending, tissue, the pressure's potential ``-q A``; the
dampers do no work at rest) subject to frictionless non-penetration of
the two rings. This module finds it directly ([NocedalWright2006]):

* **Contact** by a penalty with continuation ([NocedalWright2006] 17.1; node-to-segment
  contact, [Wriggers2006] ch. 5-6): a node's distance ``g`` to the line of the other ring's
  nearest edge (positive on the node's side; :meth:`NewtonSolver._constraints`) must stay
  ``>= gap``; the energy gets ``kappa / 2 max(0, gap - g)^2`` per constraint, and
  ``kappa`` is raised by :data:`KAPPA_STEP` whenever the solve has converged with a
  penetration above :data:`PEN_TOL` of an edge. The penalty force is then the contact's
  frictionless reaction.
* **Newton-Levenberg-Marquardt** steps ``(K + K_c + mu diag) dx = f``: ``K`` the exact
  elastic Hessian, from central differences of the forces with a distance-5 colouring of
  each ring (every node's force depends on nodes at most two places away, so 9 colours
  x 2 directions x 2 sides = 36 force evaluations give the whole banded matrix,
  [CurtisPowellReid1974]); ``K_c`` the Gauss-Newton contact stiffness
  ``kappa grad g grad g^T``, tried also with its geometric term (the better step wins);
  solved by a sparse LU (``scipy.sparse.linalg.splu``). ``mu``
  grows tenfold when a step does not lower the energy (an indefinite Hessian: the crimped,
  compressed start) and shrinks after a good one, so the steps go from scaled gradient
  descent to full Newton; a rigid-body mode of an unsupported wall (tissue ``k = 0``) has no
  force on it and is left where it is (the equilibrium is unique up to it).
* **Backtracking line search** on the energy (Armijo) with a cap on the node displacement
  of a step (a fraction of an edge), so no node can cross the other ring unseen.
* **Convergence on the residual force** (:func:`.equilibrium.residual`): the relative
  residual with frictionless reactions, the number every run reports.

:func:`converged_pose` is the tightly converged answer (benchmarks, issue 18's robustness
suite); :class:`NewtonRun` is the reference engine's quasi-static run built on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ._run import Frames, Stepper
from .base import RawRun, ReferenceDiagnostics, RunState
from .equilibrium import Residual, residual
from .model import Model
from .particles import ParticleSystem

__all__ = [
    "TIGHT_TOL",
    "PEN_TOL",
    "MAX_ITER",
    "Equilibrium",
    "NewtonSolver",
    "NewtonRun",
    "converged_pose",
    "solve",
]

#: Residual tolerance of :func:`converged_pose` (the "tightly converged answer").
TIGHT_TOL = 1e-6
#: The independent check of a converged pose: :func:`.equilibrium.residual` (local
#: reactions node by node, which cannot split a vertex-on-vertex contact exactly) below
#: the solve's tolerance or this, whichever is larger.
CHECK_TOL = 1e-4
#: Largest penetration left by the augmented Lagrangian, as a fraction of the mean stent edge.
PEN_TOL = 1e-6
#: Newton iterations after which an unconverged solve stops.
MAX_ITER = 600
#: Largest node displacement of one Newton step, as a fraction of the shortest edge.
STEP_CAP = 0.5
#: Constraints within this fraction of the mean stent edge of their surface enter the
#: Newton matrix even before they touch.
NEAR = 0.0
#: The two contact formulations tried in turn (:meth:`NewtonSolver._constraints`), each
#: from the start pose with half the iteration budget: 1 holds a node near a pocket vertex
#: by both lines and leaves a wall node at a stent vertex to the stent's side; 0 does
#: neither. Neither converges on every case of the test suite alone; in turn they do.
VARIANTS = (1, 0)
#: Iterations without a tenfold fall of the force after which a formulation is given up.
STALL = 150
#: Regularisation increases (x10) tried per Newton step before it gives up ...
LM_TRIES = 12
#: ... and step halvings of the line search at each.
HALVINGS = 30
#: Energy evaluations allowed to one Newton iteration's line searches (all tries).
EVAL_BUDGET = 150
#: Below this relative force the line search accepts any step that lowers the force norm.
FORCE_MERIT = 1e-3
#: A node within this fraction of an edge of a pocket vertex is held by both its lines ...
POCKET = 0.02
#: ... or, with a contact thickness ``gap``, within ``POCKET_GAP gap`` more.
POCKET_GAP = 2.0
#: A Newton step stops where the first new contact is this deep (fraction of the mean stent
#: edge), so that the next step has it in its matrix.
LAND = 1e-4
#: First contact penalty ``kappa`` as a multiple of the stiffest node's Gershgorin bound...
KAPPA_FACTOR = 10.0
#: ... multiplied by this each time the solve has converged with a penetration above
#: :data:`PEN_TOL`...
KAPPA_STEP = 100.0
#: ... up to this multiple.
KAPPA_MAX_FACTOR = 1e9


def _colours(n: int) -> np.ndarray:
    """Colour of every node of a ring of ``n``: nodes of one colour are >= 5 apart."""
    if n < 10:
        return np.arange(n)
    p = 5
    full = n - n % p
    c = np.arange(n) % p
    c[full:] = p + np.arange(n - full)
    return c


def _gap_grad(q: np.ndarray, a: np.ndarray, b: np.ndarray, sign: float):
    """Line gap ``g = sign cross(b - a, q - a) / |b - a|`` and its gradient on ``(q, a, b)``.

    Returns ``g`` ``(m,)`` and the gradient ``(m, 6)`` in the order ``q_x, q_y, a_x, a_y,
    b_x, b_y`` (``dg/dq = n``, ``dg/dd = -sign perp(u) / L - g d / L^2`` with ``u = q - a``,
    ``d = b - a``).
    """
    d = b - a
    u = q - a
    L2 = np.maximum(np.sum(d * d, axis=1), 1e-300)
    L = np.sqrt(L2)
    n = sign * np.stack([-d[:, 1], d[:, 0]], axis=1) / L[:, None]
    g = np.sum(n * u, axis=1)
    pu = np.stack([-u[:, 1], u[:, 0]], axis=1)
    g_d = -sign * pu / L[:, None] - g[:, None] * d / L2[:, None]
    return g, np.concatenate([n, -n - g_d, g_d], axis=1)


def _vertex_grad(q: np.ndarray, a: np.ndarray, b: np.ndarray):
    """Vertex gap ``g = |q - a|`` and its gradient on ``(q, a, b)`` (``b`` has none).

    The contact surface ``gap`` off a convex corner is the circle of radius ``gap`` about
    it (the distance to the nearest point of the ring, [Wriggers2006] ch. 5).
    """
    u = q - a
    g = np.maximum(np.hypot(u[:, 0], u[:, 1]), 1e-300)
    n = u / g[:, None]
    return g, np.concatenate([n, -n, np.zeros_like(n)], axis=1)


def _any_grad(q, a, b, sign: float, vtx: np.ndarray | None):
    """:func:`_gap_grad`, with :func:`_vertex_grad` on the rows ``vtx``."""
    g, gr = _gap_grad(q, a, b, sign)
    if vtx is not None and vtx.any():
        g[vtx], gr[vtx] = _vertex_grad(q[vtx], a[vtx], b[vtx])
    return g, gr


def _gap_hessian(
    q, a, b, sign: float, t: np.ndarray, vtx: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Hessian of ``t^2 / 2`` with ``t = gap - g``, two ``(m, 6, 6)`` parts.

    On ``(q, a, b)``: the Gauss-Newton term ``grad g grad g^T`` and the contact's geometric
    term ``-t H_g`` (the reaction turning with its edge), ``H_g`` by central differences of
    the exact gradient (:func:`_gap_grad`; :func:`_vertex_grad` on the rows ``vtx``).
    """
    _, g0 = _any_grad(q, a, b, sign, vtx)
    h = 1e-7 * np.sqrt(np.maximum(np.sum((b - a) ** 2, axis=1), 1e-300))
    H = np.empty((len(q), 6, 6))
    pts = [q, a, b]
    for k in range(6):
        i, c = divmod(k, 2)
        plus = [p.copy() for p in pts]
        minus = [p.copy() for p in pts]
        plus[i][:, c] += h
        minus[i][:, c] -= h
        gp = _any_grad(plus[0], plus[1], plus[2], sign, vtx)[1]
        gm = _any_grad(minus[0], minus[1], minus[2], sign, vtx)[1]
        H[:, :, k] = (gp - gm) / (2 * h)[:, None]
    H = 0.5 * (H + H.transpose(0, 2, 1))
    return g0[:, :, None] * g0[:, None, :], -t[:, None, None] * H


@dataclass(frozen=True)
class Equilibrium:
    """A static equilibrium pose of a Model (:func:`converged_pose`).

    Attributes
    ----------
    stent_xy, aorta_xy : (n, 2) arrays
        The pose, mm.
    converged : bool
        Whether the residual fell below the tolerance within the iteration budget.
    iterations : int
        Newton iterations taken.
    residual : Residual
        Its residual force (:func:`.equilibrium.residual`, with the solve's ``gap``).
    energy_mNmm : float
        Its potential energy, mN mm.
    penetration_mm : float
        Largest penetration past the contact surface (``gap``), mm.
    gap_mm : float
        The contact thickness the pose was solved with, mm.
    """

    stent_xy: np.ndarray
    aorta_xy: np.ndarray
    converged: bool
    iterations: int
    residual: Residual
    energy_mNmm: float
    penetration_mm: float
    gap_mm: float


def _block_rows(q, ia, ib, blocks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of per-constraint ``(m, 6, 6)`` blocks on ``(q, a, b)``."""
    rows_n = np.repeat(2 * np.stack([q, ia, ib], axis=1), 2, axis=1)
    rows_n[:, 1::2] += 1
    r = np.broadcast_to(rows_n[:, :, None], blocks.shape).ravel()
    c = np.broadcast_to(rows_n[:, None, :], blocks.shape).ravel()
    return r, c


class NewtonSolver:
    """Newton-LM with an augmented-Lagrangian contact (module docstring); :meth:`iterate`.

    Parameters
    ----------
    model : Model
        The model; its ``init_xy`` (or ``start``) is the first iterate.
    tol : float
        Residual tolerance (relative, :func:`.equilibrium.residual`).
    gap : float
        Contact thickness, mm (0: the model's surfaces; ``r_s + r_w``: pymunk's).
    start : tuple of arrays, optional
        ``(stent_xy, aorta_xy)`` to start from instead of the model's initial pose.
    """

    def __init__(
        self,
        model: Model,
        tol: float = TIGHT_TOL,
        gap: float = 0.0,
        start: tuple[np.ndarray, np.ndarray] | None = None,
        variant: int = 1,
    ):
        self.model, self.tol, self.gap = model, float(tol), float(gap)
        self.variant = int(variant)
        self.sys = sys = ParticleSystem([model.stent, model.aorta])
        self.ns = ns = model.stent.n
        self.n = n = len(sys.x0)
        self.x = sys.x0.copy() if start is None else np.vstack([start[0], start[1]]).astype(float)
        mobile = sys.inv_mass > 0
        self.mobile = mobile
        self.dof_of = np.full(n, -1)
        self.dof_of[mobile] = np.arange(int(mobile.sum()))
        self.n_dof = 2 * int(mobile.sum())
        self._zeros = np.zeros_like(self.x)
        # Neighbour table for the coloured finite differences: offsets -2..2 in each ring.
        nb = np.zeros((n, 5), dtype=int)
        col = np.zeros(n, dtype=int)
        for sl in sys.slices:
            idx = np.arange(sl.start, sl.stop)
            m = len(idx)
            col[sl] = _colours(m)
            for k, o in enumerate(range(-2, 3)):
                nb[sl, k] = idx[(np.arange(m) + o) % m]
        self.nb, self.col = nb, col
        self.n_col = int(col.max()) + 1
        L_now = np.hypot(*(self.x[sys.e_b] - self.x[sys.e_a]).T)
        self.L_min = float(min(sys.L0.min(), L_now.min()))
        self.L_stent = float(np.mean(sys.L0[:ns]))
        self.h = 1e-6 * self.L_min
        from . import relax

        g_max = max(float(np.max(relax.gershgorin(r))) for r in (model.stent, model.aorta))
        self.kappa = KAPPA_FACTOR * max(g_max, 1e-12)
        self.kappa_max = KAPPA_MAX_FACTOR * max(g_max, 1e-12)
        self.mu = 1e-6
        self.iterations = 0
        self._evals = 0
        self._best_rel, self._best_at = math.inf, 0
        self.converged = False
        self.last_rel = math.inf
        self.pen = 0.0
        self.stent_rows = np.arange(ns)
        #: Self-contact thickness of the stent (:mod:`.selfcontact`), None when off.
        self.self_h: float | None = None
        if model.self_contact:
            from .selfcontact import thickness_mm

            self.self_h = thickness_mm(model)
        self.aorta_rows = np.arange(ns, n)
        self._scale0 = self._edge_scale(sys.x0)

    # -- energy and its derivatives --------------------------------------------------------
    def _edge_scale(self, x: np.ndarray) -> float:
        s = self.sys
        d = x[s.e_b] - x[s.e_a]
        L = np.hypot(d[:, 0], d[:, 1])
        mag = s.k_e * (L - s.L0)
        for sl, law in s.laws:
            mag[sl] = -np.asarray(law(L[sl]), dtype=float)
        return float(np.abs(mag).max())

    def _constraints(self, x: np.ndarray, nodes: np.ndarray, ring: np.ndarray, inside_ok: bool):
        """Contact constraints of ``nodes`` against ``ring``: line gaps and their stencils.

        Each node's nearest edge of the other ring (clamped projection) gives the constraint
        of its line, ``g = n . (q - a)`` with ``n`` its unit normal toward the node's side;
        at an end vertex where the node's allowed region is locally the intersection of the
        two edges' half-planes (a pocket the node may sit in), the neighbour edge's line is
        a constraint too; where it is their union (a corner poking at the node) and the
        projection clamps at it, the line with the larger ``g`` replaces the nearest one.
        With a contact thickness ``gap > 0`` a node in a poking corner's vertex region has
        the vertex distance ``g = |q - v|`` instead (``n`` radial, ``ia`` the vertex,
        ``wb = 0``): the surface ``gap`` off the ring is rounded there ([Wriggers2006] ch. 5),
        as in :func:`.equilibrium.residual` and pymunk's caps; at ``gap = 0`` the lines are
        the surface. Returns ``(q, ia, ib, wa, wb, n, g, vtx)`` per constraint with
        ``dg = n . (dq - wa da - wb db)`` exactly (unclamped ``wb``, ``wa = 1 - wb``) and
        ``vtx`` marking the vertex constraints.
        """
        q = x[nodes]
        a = x[ring]
        m = len(ring)
        d = np.roll(a, -1, axis=0) - a
        dd = np.maximum(np.sum(d * d, axis=1), 1e-300)
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.sqrt(dd)[:, None]
        if not inside_ok:
            nrm = -nrm
        rel = q[:, None, :] - a[None, :, :]
        R = np.clip(np.sum(rel * d[None], axis=2) / dd[None], 0.0, 1.0)
        cl = a[None] + R[..., None] * d[None]
        dist2 = np.sum((q[:, None, :] - cl) ** 2, axis=2)
        rows = np.arange(len(q))
        k = np.argmin(dist2, axis=1)
        Rk = R[rows, k]
        # Vertex types: at vertex v (edges v-1 and v) the allowed region is locally the
        # intersection of the two half-planes ("corner": a pocket the node may sit in) or
        # their union (a corner poking at the node).
        turn_left = (
            np.roll(d, 1, axis=0)[:, 0] * d[:, 1] - np.roll(d, 1, axis=0)[:, 1] * d[:, 0]
        ) > 0
        sin_turn = np.abs(
            np.roll(d, 1, axis=0)[:, 0] * d[:, 1] - np.roll(d, 1, axis=0)[:, 1] * d[:, 0]
        )
        sin_turn /= np.sqrt(dd * np.roll(dd, 1))
        corner = (turn_left == inside_ok) & (sin_turn > 1e-6)

        def line(e: np.ndarray):
            rr = np.sum((q - a[e]) * d[e], axis=1) / dd[e]
            g = np.sum((q - a[e]) * nrm[e], axis=1)
            return g, rr

        vert = np.where(Rk <= 0.0, k, (k + 1) % m)  # the vertex, where the projection clamps
        clamped = (Rk <= 0.0) | (Rk >= 1.0)
        poke = clamped & ~corner[vert]
        gk, rk = line(k)
        other = np.where(vert == k, (k - 1) % m, (k + 1) % m)
        go, ro = line(other)
        take_o = poke & (go > gk)  # at a poking corner: the line with the larger gap
        k1 = np.where(take_o, other, k)
        g1, r1 = np.where(take_o, go, gk), np.where(take_o, ro, rk)
        prev_e, next_e = (k - 1) % m, (k + 1) % m
        gp, rp = line(prev_e)
        gn, rn = line(next_e)
        # Pocket at the edge's start (end): its neighbour's line too, for a node within
        # POCKET of an edge of the vertex (where a node sits in a corner)
        # POCKET of an edge of the vertex (where a node sits in a corner). With a contact
        # thickness the node rests ``gap / cos(turn / 2)`` off the vertex, off both lines
        # (the intersection of the two half-planes moved by ``gap``), so the radius grows by
        # POCKET_GAP ``gap``; the extra line is exact there (it binds only past the bisector).
        reach = (POCKET * np.sqrt(dd[k]) if self.variant else 0.0) + POCKET_GAP * self.gap
        near_a = np.hypot(*(q - a[k]).T) <= reach
        near_b = np.hypot(*(q - a[next_e]).T) <= reach
        if not self.variant and self.gap <= 0.0:
            near_a = near_b = np.zeros(len(q), dtype=bool)
        use_p = corner[k] & ~take_o & (near_a | (Rk <= 0.0))
        use_n = corner[next_e] & ~take_o & (near_b | (Rk >= 1.0))
        # With a contact thickness, a node in a poking corner's vertex region keeps ``gap``
        # off the vertex itself (the circle about it), as pymunk's cap and the residual's
        # vertex contact do: its gap is ``|q - v|`` (the "edge" of the row is the vertex).
        vtx = np.zeros(len(q), dtype=bool)
        if self.gap > 0.0:
            vtx = poke & (g1 > 0.0)
            k1 = np.where(vtx, vert, k1)
            g1 = np.where(vtx, np.hypot(*(q - a[vert]).T), g1)
            r1 = np.where(vtx, 0.0, r1)
        parts = [
            (rows, k1, g1, r1, vtx),
            (rows[use_p], prev_e[use_p], gp[use_p], rp[use_p], np.zeros(int(use_p.sum()), bool)),
            (rows[use_n], next_e[use_n], gn[use_n], rn[use_n], np.zeros(int(use_n.sum()), bool)),
        ]
        if not inside_ok and self.variant:
            # A wall node at a stent vertex is the stent node's contact on the wall edges
            # there (counted from the stent's side, as in .equilibrium._pairs): only faces.
            keep = (Rk > POCKET) & (Rk < 1.0 - POCKET)
            parts = [(p[0][keep[p[0]]], *(v[keep[p[0]]] for v in p[1:])) for p in parts]
        qi = np.concatenate([p[0] for p in parts])
        e = np.concatenate([p[1] for p in parts])
        g = np.concatenate([p[2] for p in parts])
        wb = np.concatenate([p[3] for p in parts])
        isv = np.concatenate([p[4] for p in parts])
        nq = nrm[e]
        if isv.any():
            u = q[qi[isv]] - a[e[isv]]
            nq[isv] = u / np.maximum(g[isv], 1e-300)[:, None]
        return nodes[qi], ring[e], ring[(e + 1) % m], 1.0 - wb, wb, nq, g, isv

    def _contact(self, x: np.ndarray, near: float = 0.0, hessian: bool = True):
        """Contact energy, forces, stiffness triplets, penetration and the free constraints.

        Constraints closer than ``near`` mm to their surface (penetrating or not) enter the
        Gauss-Newton stiffness, so a Newton step sees a contact it is about to close; the
        others are returned as ``(q, ia, ib, wa, wb, n, g - gap)`` for the step-length rule
        (:meth:`iterate`).
        """
        f = np.zeros_like(x)
        e = 0.0
        trip: list[tuple[np.ndarray, ...]] = []
        pen = 0.0
        free = []
        for nodes, ring, ok in (
            (self.stent_rows, self.aorta_rows, True),
            (self.aorta_rows, self.stent_rows, False),
        ):
            if not self.mobile[nodes].any() and not self.mobile[ring].any():
                continue
            c = self._constraints(x, nodes, ring, ok)
            t = self.gap - c[6]
            hess = t > -near
            free.append(tuple(v[~hess] for v in c[:6]) + (-t[~hess],))
            act = t > 0
            if act.any():
                ta = t[act]
                pen = max(pen, float(ta.max()))
                e += self._penalty(f, ta, *(v[act] for v in c[:6]))
            if not hessian or not hess.any():
                continue
            q, ia, ib = (v[hess] for v in c[:3])
            gn, geo = _gap_hessian(x[q], x[ia], x[ib], 1.0 if ok else -1.0, t[hess], c[7][hess])
            trip.append(
                (*_block_rows(q, ia, ib, gn), self.kappa * gn.ravel(), self.kappa * geo.ravel())
            )
        if self.self_h is not None:
            e_s, pen_s = self._self_contact(x, f, trip, free, near, hessian)
            e += e_s
            pen = max(pen, pen_s)
        return e, f, trip, pen, free

    def _self_contact(self, x, f, trip, free, near: float, hessian: bool) -> tuple[float, float]:
        """Stent self-contact penalty (:mod:`.selfcontact`): adds to ``f``, ``trip``, ``free``.

        ``kappa / 2 max(0, h - |q - c|)^2`` per non-adjacent node-segment pair, the gap's
        gradient ``(n, -(1 - R) n, -R n)`` on ``(q, a, b)``; its Gauss-Newton stiffness
        only (the geometric term is left out). Pairs within one mean stent edge enter the
        step-length rule (a node moves at most :data:`STEP_CAP` of an edge per step).
        """
        from .selfcontact import pairs

        h = float(self.self_h)  # type: ignore[arg-type]
        q, ia, ib, R, nq, dist = pairs(x[: self.ns], h + max(near, self.L_stent))
        t = h - dist
        hess = t > -near
        free.append((q[~hess], ia[~hess], ib[~hess], 1 - R[~hess], R[~hess], nq[~hess], -t[~hess]))
        act = t > 0
        if not act.any():
            return 0.0, 0.0
        ta, q, ia, ib, R, nq = (v[act] for v in (t, q, ia, ib, R, nq))
        energy = self._penalty(f, ta, q, ia, ib, 1 - R, R, nq)
        if hessian:
            w = np.stack([np.ones_like(R), -(1 - R), -R], axis=1)  # (m, 3)
            g = (w[:, :, None] * nq[:, None, :]).reshape(-1, 6)  # on (q, a, b) x (x, y)
            gn = g[:, :, None] * g[:, None, :]
            v = self.kappa * gn.ravel()
            trip.append((*_block_rows(q, ia, ib, gn), v, np.zeros_like(v)))
        return energy, float(ta.max())

    def _penalty(self, f, t, q, ia, ib, wa, wb, nq) -> float:
        """Add the penalty forces of the active constraints to ``f``; return their energy.

        ``kappa / 2 t^2`` per constraint of depth ``t > 0``: the push ``kappa t n`` on the
        node ``q`` and ``-(wa, wb)`` of it on the edge's end nodes ``(ia, ib)``.
        """
        push = (self.kappa * t)[:, None] * nq
        np.add.at(f, q, push)
        np.add.at(f, ia, -wa[:, None] * push)
        np.add.at(f, ib, -wb[:, None] * push)
        return 0.5 * self.kappa * float(np.sum(t * t))

    @staticmethod
    def _blocking(step: np.ndarray, free, depth: float) -> float:
        """Step fraction at which the first free constraint is ``depth`` deep (linearised)."""
        alpha = math.inf
        for q, ia, ib, wa, wb, nq, g in free:
            if not len(q):
                continue
            dg = np.sum(nq * (step[q] - wa[:, None] * step[ia] - wb[:, None] * step[ib]), axis=1)
            closing = dg < 0
            if closing.any():
                alpha = min(alpha, float(np.min((g[closing] + depth) / -dg[closing])))
        return alpha

    def energy(self, x: np.ndarray) -> float:
        """Potential energy plus the augmented-Lagrangian contact term, mN mm."""
        return self.sys.energy(x, self._zeros) + self._contact(x, hessian=False)[0]

    def _hessian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Elastic stiffness ``-dF/dx`` as triplets over node-dof indices (module docstring)."""
        sys, h = self.sys, self.h
        rows, cols, vals = [], [], []
        j_node = np.arange(self.n)
        for c in range(self.n_col):
            pert = self.col == c
            for d in range(2):
                xp = x.copy()
                xm = x.copy()
                xp[pert, d] += h
                xm[pert, d] -= h
                df = (sys.forces(xp, self._zeros) - sys.forces(xm, self._zeros)) / (2 * h)
                for o in range(5):
                    src = self.nb[:, o]
                    m = self.col[src] == c
                    jj, ss = j_node[m], src[m]
                    for di in range(2):
                        rows.append(2 * jj + di)
                        cols.append(2 * ss + d)
                        vals.append(-df[jj, di])
        return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)

    def _matrix(self, x: np.ndarray, trip, geometric: bool, elastic=None) -> sp.csc_matrix:
        r, c, v = self._hessian(x) if elastic is None else elastic
        rs = [r] + [t[0] for t in trip]
        cs = [c] + [t[1] for t in trip]
        vs = [v] + [t[2] + t[3] if geometric else t[2] for t in trip]
        r, c, v = np.concatenate(rs), np.concatenate(cs), np.concatenate(vs)
        node_dof = np.full(2 * self.n, -1)
        mob = np.flatnonzero(self.mobile)
        node_dof[2 * mob] = 2 * self.dof_of[mob]
        node_dof[2 * mob + 1] = 2 * self.dof_of[mob] + 1
        r, c = node_dof[r], node_dof[c]
        keep = (r >= 0) & (c >= 0)
        A = sp.coo_matrix((v[keep], (r[keep], c[keep])), shape=(self.n_dof, self.n_dof)).tocsr()
        return (0.5 * (A + A.T)).tocsc()

    # -- the iteration --------------------------------------------------------------------
    def forces(self, x: np.ndarray, near: float = 0.0, hessian: bool = True):
        """Net force (elastic + contact) on every node, with the contact terms."""
        e_c, f_c, trip, pen, free = self._contact(x, near, hessian)
        return self.sys.forces(x, self._zeros) + f_c, e_c, pen, trip, free

    def rel(self, f: np.ndarray, x: np.ndarray) -> float:
        """Largest mobile net force relative to the largest edge force (own measure)."""
        r = np.hypot(f[self.mobile, 0], f[self.mobile, 1])
        scale = self._edge_scale(x)
        if scale <= 1e-12:
            scale = self._scale0
        return float(r.max()) / scale if len(r) and scale > 0 else 0.0

    def iterate(self) -> bool:
        """One Newton-LM iteration (or a multiplier update); True once converged."""
        if self.converged:
            return True
        self.iterations += 1
        if self.last_rel < 0.1 * self._best_rel:
            self._best_rel, self._best_at = self.last_rel, self.iterations
        x = self.x
        f, e_c, pen, trip, free = self.forces(x, NEAR * self.L_stent)
        self.pen = pen
        rel = self.rel(f, x)
        if rel <= 0.1 * self.tol:
            if pen > PEN_TOL * self.L_stent and self.kappa < self.kappa_max:
                self.kappa *= KAPPA_STEP  # penalty continuation (module docstring)
                return False
            ns = self.ns
            res = residual(self.model, x[:ns], x[ns:], self.gap, system=self.sys)
            self.last_rel = res.rel
            if res.rel <= max(self.tol, CHECK_TOL):
                self.converged = True
                return True
        e0 = self.sys.energy(x, self._zeros) + e_c
        b = f[self.mobile].ravel()
        elastic = self._hessian(x)
        self._evals = 0
        best: tuple[float, np.ndarray] | None = None
        for geometric in (False, True):  # Gauss-Newton contact, then with its geometric term
            A = self._matrix(x, trip, geometric, elastic)
            cand = self._search(x, A, b, e0, rel, free)
            if cand is not None and (best is None or cand[0] < best[0]):
                best = cand
        self.last_rel = rel
        if best is not None:
            self.x = best[1]
            self.mu = max(self.mu / 10.0, 1e-12)
        else:
            self.mu *= 10.0
        return False

    def _search(self, x, A, b, e0: float, rel: float, free) -> tuple[float, np.ndarray] | None:
        """LM step on ``A`` and a backtracking line search: ``(energy, pose)`` or None."""
        diag = np.abs(A.diagonal()) + 1e-12 * float(np.abs(A.diagonal()).max() + 1e-300)
        mu = self.mu
        for _ in range(LM_TRIES):
            M = (A + sp.diags(mu * diag)).tocsc()
            try:
                dx = splu(M).solve(b)
            except RuntimeError:  # singular: more regularisation
                mu *= 10.0
                continue
            slope = -float(b @ dx)
            if not np.all(np.isfinite(dx)) or slope >= 0:
                mu *= 10.0
                continue
            step = np.zeros_like(x)
            step[self.mobile] = dx.reshape(-1, 2)
            big = float(np.sqrt(np.max(np.sum(step * step, axis=1))))
            alpha = min(1.0, STEP_CAP * self.L_stent / big) if big > 0 else 1.0
            alpha = min(alpha, self._blocking(step, free, LAND * self.L_stent))
            for _ls in range(HALVINGS):
                self._evals += 1
                if self._evals > EVAL_BUDGET:
                    return None
                xn = x + alpha * step
                en = self.energy(xn)
                if en <= e0 + 1e-4 * alpha * slope:
                    return en, xn
                # Near the solution the energy's change is at its noise (round-off, a
                # tabulated law's energy): the force norm decides.
                near = rel <= FORCE_MERIT or abs(en - e0) <= 1e-11 * (abs(e0) + 1e-300)
                if near and self.rel(self.forces(xn, hessian=False)[0], xn) < rel:
                    return en, xn
                alpha *= 0.5
            mu *= 10.0
        return None

    @property
    def stalled(self) -> bool:
        """No tenfold fall of the force in the last :data:`STALL` iterations."""
        return self.iterations - self._best_at > STALL

    def result(self) -> Equilibrium:
        """The current pose as an :class:`Equilibrium`."""
        ns, x = self.ns, self.x
        res = residual(self.model, x[:ns], x[ns:], self.gap, system=self.sys)
        _, _, pen, _, _ = self.forces(x)
        return Equilibrium(
            stent_xy=x[:ns].copy(),
            aorta_xy=x[ns:].copy(),
            converged=self.converged,
            iterations=self.iterations,
            residual=res,
            energy_mNmm=self.sys.energy(x, self._zeros),
            penetration_mm=pen,
            gap_mm=self.gap,
        )


def converged_pose(
    model: Model,
    *,
    tol: float = TIGHT_TOL,
    gap: float = 0.0,
    max_iter: int = MAX_ITER,
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> Equilibrium:
    """The tightly converged static equilibrium of ``model`` (module docstring).

    Parameters
    ----------
    model : Model
        From :func:`~stent_pymunk.engines.model.build_model` (any solver setting).
    tol : float
        Relative residual force to reach (:func:`.equilibrium.residual`).
    gap : float
        Contact thickness, mm: 0 for the model's (reference) surfaces; the pymunk
        engine's ``r_s + r_w`` to compare with its raw pose.
    max_iter : int
        Newton iteration budget; ``converged`` is False if it ran out.
    start : (stent_xy, aorta_xy), optional
        First iterate (default: the model's initial, crimped pose).

    Returns
    -------
    Equilibrium
        Pose, residual, energy, penetration and whether it converged.
    """
    s, done = solve(model, tol=tol, gap=gap, max_iter=max_iter, start=start)
    return replace(s.result(), iterations=done)


def solve(
    model: Model,
    *,
    tol: float = TIGHT_TOL,
    gap: float = 0.0,
    max_iter: int = MAX_ITER,
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[NewtonSolver, int]:
    """The solve of :func:`converged_pose`: its last solver (pose, ``kappa``) and iterations.

    The contact formulations :data:`VARIANTS` in turn, each from ``start``; parameters as
    :func:`converged_pose`'s.
    """
    done = 0
    for variant in VARIANTS:
        s = NewtonSolver(model, tol=tol, gap=gap, start=start, variant=variant)
        budget = max_iter // len(VARIANTS) if variant != VARIANTS[-1] else max_iter - done
        while s.iterations < budget and not s.iterate():
            if s.stalled and variant != VARIANTS[-1]:
                break
        done += s.iterations
        if s.converged:
            break
    return s, done


class NewtonRun(Stepper):
    """The reference engine's quasi-static run: one :class:`NewtonSolver` iteration a step.

    Settled when the residual falls below ``tol`` (the preset's, :data:`QS_TOL`); an
    unconverged solve ends at ``max_iter`` with status ``time_limit`` and its residual.
    """

    engine = "reference"

    def __init__(self, model: Model, tol: float, max_iter: int, flags: tuple[str, ...] = ()):
        self.model = model
        self.tol = tol
        self.solver = NewtonSolver(model, tol=tol, gap=0.0, variant=VARIANTS[0])
        self._done_before = 0
        self.n_max = int(max_iter)
        self.flags = flags
        self.steps = 0
        self.done = False
        self.status = "time_limit"
        self.error = None
        self.wall_time_s = 0.0
        self.ns = model.stent.n
        self.frames = Frames(1.0 if model.record_every else None, 1.0)
        x = self.solver.x
        self.frames.first(x[: self.ns], x[self.ns :])
        self.e0 = self.solver.sys.energy(x, self.solver._zeros)
        self.e_max = self.e0

    def _one(self) -> None:
        s = self.solver
        if s.variant != VARIANTS[-1] and (s.iterations >= self.n_max // len(VARIANTS) or s.stalled):
            self._done_before += s.iterations  # the other contact formulation, afresh
            s = self.solver = NewtonSolver(self.model, tol=self.tol, gap=0.0, variant=VARIANTS[-1])
        conv = s.iterate()
        self.steps = self._done_before + s.iterations
        x = s.x
        self.frames.after(self.steps, x[: self.ns], x[self.ns :])
        if conv:
            self.status = "settled"
            self.done = True
        elif self.steps >= self.n_max:
            self.done = True

    def state(self) -> RunState:
        """A copy of the current poses (see :class:`.base.RunState`); time = iterations."""
        x, ns = self.solver.x, self.ns
        return RunState(
            steps=self.steps,
            t_s=float(self.steps),
            dt_s=1.0,
            stent_xy=x[:ns].copy(),
            aorta_xy=x[ns:].copy(),
            energy_mNmm=self.solver.sys.energy(x, self.solver._zeros),
            settled=self.status == "settled",
            done=self.done,
            contact_force_mN=np.zeros(self.model.aorta.n),
        )

    def finish(self) -> RawRun:
        """The record of the solve; the contact force is the residual's reactions."""
        s, ns = self.solver, self.ns
        x = s.x
        self.frames.last(self.steps, x[:ns], x[ns:])
        res = residual(self.model, x[:ns], x[ns:], 0.0, system=s.sys)
        e = s.sys.energy(x, s._zeros)
        return RawRun(
            status=self.status,
            steps=self.steps,
            sim_time_s=float(self.steps),
            dt_s=1.0,
            stent_xy=x[:ns].copy(),
            aorta_xy=x[ns:].copy(),
            contact_force_mN=res.wall_force_mN,
            frames=self.frames.frames,
            flags=self.flags,
            diagnostics=ReferenceDiagnostics(
                energy_initial_mNmm=self.e0,
                energy_final_mNmm=e,
                energy_max_mNmm=max(self.e0, e),
                wall_time_loop_s=self.wall_time_s,
                dt_source="quasi-static (Newton iterations)",
                dt_bound_s=math.inf,
                solver=self.model.solver,
                residual_rel=res.rel,
                residual_max_mN=res.max_mN,
                kinetic_resets=0,
                settle_speed_last_window_mm_per_s=0.0,
            ),
        )
