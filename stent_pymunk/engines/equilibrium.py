"""The equilibrium check of a pose: the residual force of the model's static problem.

At a static equilibrium of the ring model every mobile node's net force is zero: the
elastic forces (edge springs or the stent's law, bending, tissue, pressure; dampers do no
work at rest) balanced by frictionless contact reactions, normal to the contact surface and
pushing only. The residual is what is left after the best such reactions:

* every stent node within ``gap + tol`` of a wall edge (``gap`` = the engine's contact
  thickness: 0 for the reference engine, ``r_s + r_w`` for the pymunk engine) is a contact
  whose reaction ``lambda n`` acts along the edge's normal ``n`` toward the lumen, with
  ``-lambda n`` on the edge's end nodes split ``(1 - R, R)`` by the contact's place on the
  edge (Newton's third law, as in report 4.4.3);
* likewise every wall node near a stent edge, with the normal pointing out of the stent;
* the reactions ``lambda >= 0`` of all contacts together are the non-negative least-squares
  balance of the mobile nodes' forces (:func:`_reactions`).

The per-node residual is divided by the largest edge-spring force of the pose (the scale
of the forces that must balance; the initial pose's if the pose has none), so the number
is dimensionless and independent of the mesh and the units. A dynamic-relaxation solver
(Underwood 1983, [Underwood1983]; Papadrakakis 1981, [Papadrakakis1981]) stops on this
number; the dynamic runs report it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .model import Model
from .particles import ParticleSystem

__all__ = ["RESIDUAL_TOL", "Residual", "residual", "static_forces"]

F64 = NDArray[np.float64]
Idx = NDArray[np.intp]
#: Largest relative residual of a pose reported as an equilibrium ("settled").
RESIDUAL_TOL = 0.02


@dataclass(frozen=True)
class Residual:
    """Residual force of a pose.

    - ``rel``: ``max_i |r_i| / F_ref`` over the mobile nodes (dimensionless).
    - ``max_mN``: ``max_i |r_i|``, mN.
    - ``scale_mN``: ``F_ref``, the largest edge-spring force, mN.
    - ``n_contacts``: Contacts given a reaction.
    - ``wall_force_mN``: Normal contact force on every aorta node from those reactions, mN.
    - ``stent_force_mN``: The same on every stent node (its crowns), mN.
    """

    rel: float
    max_mN: float
    scale_mN: float
    n_contacts: int
    wall_force_mN: np.ndarray
    stent_force_mN: np.ndarray


def static_forces(system: ParticleSystem, x: np.ndarray) -> np.ndarray:
    """Elastic (rest) forces on every node at positions ``x``, ``(n, 2)`` mN."""
    return system.forces(x, np.zeros_like(x))


def _edge_forces(system: ParticleSystem, x: np.ndarray) -> np.ndarray:
    d = x[system.e_b] - x[system.e_a]
    length = np.hypot(d[:, 0], d[:, 1])
    mag: F64 = system.k_e * (length - system.L0)
    for sl, law in system.laws:
        mag[sl] = -np.asarray(law(length[sl]), dtype=float)
    return np.abs(mag)


def _pairs(
    x: F64, nodes: Idx, ring: Idx, inside_ok: bool, gap: float, tol: float, faces_only: bool = False
) -> tuple[np.ndarray, ...]:
    """Contact candidates of ``nodes`` on ``ring``'s edges: every pair closer than ``gap + tol``.

    ``faces_only``: only pairs whose nearest point is inside the edge (``0 < R < 1``); a
    wall node nearest to a stent *vertex* is the stent node's contact on the wall edges at
    that node, already counted from the stent's side (counting it twice would make the
    split of a vertex-on-vertex reaction arbitrary). Returns ``(node, ia, ib, R, n)``: node
    row, edge end rows, clamped position ``R`` of the nearest point on the edge and the
    edge's unit normal toward the node's side.
    """
    q = x[nodes]
    a = x[ring]
    d = np.roll(a, -1, axis=0) - a
    dd = np.maximum(np.sum(d * d, axis=1), 1e-300)
    rel = q[:, None, :] - a[None, :, :]
    R = np.clip(np.sum(rel * d[None], axis=2) / dd[None], 0.0, 1.0)
    closest = a[None] + R[..., None] * d[None]
    dist = np.hypot(*(q[:, None, :] - closest).transpose(2, 0, 1))
    close = dist <= gap + tol
    if faces_only:
        close &= (R > 0.0) & (R < 1.0)
    qi, kk = np.nonzero(close)
    n = np.stack([-d[kk, 1], d[kk, 0]], axis=1) / np.sqrt(dd[kk])[:, None]  # left: inside
    if not inside_ok:
        n = -n
    return nodes[qi], ring[kk], ring[(kk + 1) % len(ring)], R[qi, kk], n


def _reactions(f: F64, mobile: np.ndarray, node: Idx, ia: Idx, ib: Idx, R: F64, n: F64) -> F64:
    """Frictionless reactions ``lambda >= 0`` that best balance ``f`` (least squares).

    Contact ``c`` pushes its node by ``lambda_c n_c`` and its edge's end nodes by
    ``-(1 - R_c, R_c) lambda_c n_c`` (Newton's third law, report 4.4.3). The reactions of
    all contacts are found together, ``min |f_mobile + J^T lambda|`` over ``lambda >= 0``
    (rows of the nodes that can move), so contacts that share nodes (a flat face resting
    on a flat face, a corner) split their load as the balance needs: :func:`nnls`
    (Lawson-Hanson active set, [LawsonHanson1974]) for up to :data:`DENSE_MAX` contacts,
    ``scipy.optimize.lsq_linear`` (bounded trust region on a sparse matrix) above.
    """
    m = len(node)
    if not m:
        return np.zeros(0)
    rows_of = np.full(len(f), -1)
    involved = np.unique(np.concatenate([node, ia, ib]))
    involved = involved[mobile[involved]]
    if not len(involved):
        return np.zeros(m)
    rows_of[involved] = np.arange(len(involved))
    r_list, c_list, v_list = [], [], []
    cols = np.arange(m)
    for who, w in ((node, np.ones(m)), (ia, -(1 - R)), (ib, -R)):
        k = rows_of[who]
        ok = k >= 0
        for dim in range(2):
            r_list.append(2 * k[ok] + dim)
            c_list.append(cols[ok])
            v_list.append(w[ok] * n[ok, dim])
    rr, cc, vv = np.concatenate(r_list), np.concatenate(c_list), np.concatenate(v_list)
    b = -f[involved].ravel()
    shape = (2 * len(involved), m)
    if m <= DENSE_MAX:
        A = np.zeros(shape)
        np.add.at(A, (rr, cc), vv)
        return nnls(A, b, maxiter=50 * m)
    from scipy.optimize import lsq_linear  # only for the large contact sets
    from scipy.sparse import coo_matrix

    A = coo_matrix((vv, (rr, cc)), shape=shape)
    x: F64 = lsq_linear(A.tocsr(), b, bounds=(0.0, np.inf), tol=1e-12, lsmr_tol="auto").x
    return np.maximum(x, 0.0)


def nnls(A: np.ndarray, b: np.ndarray, maxiter: int) -> np.ndarray:
    """``argmin |A x - b|`` over ``x >= 0``: Lawson-Hanson's active set ([LawsonHanson1974] ch. 23).

    As ``scipy.optimize.nnls``, in numpy. A variable whose own solve comes out ``<= 0``
    (rounding on a dependent column) is not tried again before ``x`` changes.
    """
    n = A.shape[1]
    x, passive, tried = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    tol = 10.0 * np.finfo(float).eps * float(np.abs(A).sum(axis=0).max(initial=0.0)) * max(A.shape)
    w = A.T @ b
    for _ in range(maxiter):
        free = ~(passive | tried)
        if not free.any() or float(np.max(w, where=free, initial=-np.inf)) <= tol:
            return x
        j = int(np.argmax(np.where(free, w, -np.inf)))
        passive[j] = True
        z = _passive_solve(A, b, passive)
        if z[j] <= 0.0:
            passive[j], tried[j] = False, True
            continue
        while (neg := passive & (z <= 0.0)).any():
            alpha = float(np.min(x[neg] / (x[neg] - z[neg])))
            x += alpha * (z - x)
            passive &= x > tol
            x[~passive] = 0.0
            z = _passive_solve(A, b, passive)
        x, tried[:] = z, False
        w = A.T @ (b - A @ x)
    raise RuntimeError("nnls: maximum number of iterations reached")


def _passive_solve(A: np.ndarray, b: np.ndarray, passive: np.ndarray) -> np.ndarray:
    z = np.zeros(A.shape[1])
    z[passive] = np.linalg.lstsq(A[:, passive], b, rcond=None)[0]
    return z


#: Largest number of contacts solved by the dense NNLS (:func:`_reactions`).
DENSE_MAX = 600


def residual(
    model: Model, stent_xy: F64, aorta_xy: F64, gap: float, system: ParticleSystem | None = None
) -> Residual:
    """The residual force of the pose ``(stent_xy, aorta_xy)``, mm (module docstring).

    ``gap`` is the engine's contact thickness, mm (0 for the reference engine); ``system`` the
    model's :class:`.reference.ParticleSystem`, if the caller has one.
    """
    if system is None:
        system = ParticleSystem([model.stent, model.aorta])
    ns = model.stent.n
    x = np.vstack([stent_xy, aorta_xy])
    f = static_forces(system, x)
    stent_rows = np.arange(ns)
    aorta_rows = np.arange(ns, len(x))
    L = float(np.mean(system.L0[:ns]))
    tol = max(0.05 * gap, 1e-3 * L)
    wall_force = np.zeros((len(aorta_rows), 2))  # force vectors, summed per wall node
    mobile = system.inv_mass > 0
    c1 = _pairs(x, stent_rows, aorta_rows, True, gap, tol)
    c2 = _pairs(x, aorta_rows, stent_rows, False, gap, tol, faces_only=True)
    k2 = len(c1[0]) + len(c2[0])
    if model.self_contact:  # stent on stent (.selfcontact), after the wall contacts
        from .selfcontact import pairs, thickness_mm

        h = thickness_mm(model)
        c2 = tuple(
            np.concatenate([u, v]) for u, v in zip(c2, pairs(x[:ns], h + tol)[:5], strict=True)
        )
    node, ia, ib, R, n = (np.concatenate([u, v]) for u, v in zip(c1, c2, strict=True))
    lam = _reactions(f, mobile, node, ia, ib, R, n)
    push = lam[:, None] * n
    np.add.at(f, node, push)
    np.add.at(f, ia, -(1 - R)[:, None] * push)
    np.add.at(f, ib, -R[:, None] * push)
    w0 = ns
    k1 = len(c1[0])  # stent nodes on wall edges: the edge's end nodes carry the push
    np.add.at(wall_force, ia[:k1] - w0, (1 - R[:k1])[:, None] * push[:k1])
    np.add.at(wall_force, ib[:k1] - w0, R[:k1][:, None] * push[:k1])
    np.add.at(wall_force, node[k1:k2] - w0, push[k1:k2])  # wall nodes on stent edges
    crowns = np.zeros((ns, 2))  # the same pushes on the stent's side
    np.add.at(crowns, node[:k1], push[:k1])
    np.add.at(crowns, ia[k1:k2], (1 - R[k1:k2])[:, None] * push[k1:k2])
    np.add.at(crowns, ib[k1:k2], R[k1:k2][:, None] * push[k1:k2])
    n_c = int(np.count_nonzero(lam > 0))
    r = np.hypot(f[mobile, 0], f[mobile, 1])
    r_max = float(r.max()) if len(r) else 0.0
    scale = float(_edge_forces(system, x).max())
    if scale <= 1e-12:
        scale = float(_edge_forces(system, system.x0).max())
    rel = r_max / scale if scale > 0 else 0.0
    return Residual(
        rel=rel,
        max_mN=r_max,
        scale_mN=scale,
        n_contacts=n_c,
        wall_force_mN=np.hypot(wall_force[:, 0], wall_force[:, 1]),
        stent_force_mN=np.hypot(crowns[:, 0], crowns[:, 1]),
    )
