"""Cross-sections of a vessel surface: planes normal to the centerline, cuts and metrics.

Frames
------
World frame
    The mesh's own coordinates, mm.
Plane frame
    A plane has an ``origin`` (3,), a unit ``normal`` (3,) and two in-plane unit vectors
    ``e1``, ``e2`` with ``e1 x e2 = normal`` (right-handed). A world point ``p`` has plane
    coordinates ``(u, v) = ((p - origin) . e1, (p - origin) . e2)`` in mm; the origin (the
    centerline point) is ``(0, 0)``.

    For a plane normal to a centerline, ``normal`` is the centerline tangent at arc length
    ``s`` and ``e1`` is the centerline's ``ParallelTransportNormals`` (vmtk) interpolated at
    ``s`` and projected onto the plane. Without such normals, ``e1`` comes from a
    rotation-minimising (parallel-transport) frame computed along the polyline by the double
    reflection method (Wang et al., ACM TOG 27(1), 2008), started from the world axis least
    aligned with the first tangent. A bare plane (origin + normal) uses the world axis least
    aligned with its normal (x, then y, then z on ties), projected onto the plane.

Cut
---
Each triangle that has corners on both sides of the plane contributes one segment whose ends
lie on two of its edges. Segment ends are identified by their mesh edge, so segments are
chained into loops exactly (no distance tolerance). A corner exactly on the plane counts as
being on the positive side. The loop kept is the closed loop that encloses the plane origin in
the plane; if several do (nested loops), the one of smallest area.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stent_pymunk.anatomy.mesh_io import Centerline, SurfaceMesh, read_section_points
from stent_pymunk.errors import InputError

__all__ = [
    "Plane",
    "SectionMetrics",
    "Section",
    "LandingZone",
    "make_plane",
    "plane_at",
    "centerline_tangents",
    "cut_loops",
    "cut_section",
    "section_at",
    "sections_at",
    "section_metrics",
    "section_from_points",
    "convex_hull",
    "caliper_diameters",
    "distance_along_centerline",
    "landing_zone",
]

_EPS = 1e-12


# --------------------------------------------------------------------------------------------
# planes
# --------------------------------------------------------------------------------------------


def _fmt_vec(v) -> str:
    return "(" + ", ".join(f"{float(x):.6g}" for x in np.ravel(v)) + ")"


def _unit(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).ravel()
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError(f"{name} = {_fmt_vec(a)}: must be a finite 3-vector")
    n = float(np.linalg.norm(a))
    if n < _EPS:
        raise InputError(f"{name} = {_fmt_vec(a)}: degenerate (zero length); must be non-zero")
    return a / n


def _least_aligned_axis(n: np.ndarray) -> np.ndarray:
    """World axis with the smallest |axis . n| (x, then y, then z on ties)."""
    return np.eye(3)[int(np.argmin(np.abs(n)))]


def _project_to_plane(v: np.ndarray, n: np.ndarray) -> np.ndarray | None:
    w = v - np.dot(v, n) * n
    ln = float(np.linalg.norm(w))
    return None if ln < 1e-9 else w / ln


@dataclass(frozen=True, eq=False)
class Plane:
    """An oriented plane with an in-plane orthonormal frame.

    Attributes
    ----------
    origin : numpy.ndarray
        (3,) mm, world frame; plane coordinate (0, 0).
    normal : numpy.ndarray
        (3,) unit normal (the centerline tangent for centerline planes).
    e1, e2 : numpy.ndarray
        (3,) unit in-plane axes, ``e1 x e2 = normal``.
    s_mm : float or None
        Arc length of the origin along the centerline, mm, if the plane came from one.
    name : str or None
        Landmark name, if any.
    """

    origin: np.ndarray
    normal: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    s_mm: float | None = None
    name: str | None = None

    def to_plane(self, points: np.ndarray) -> np.ndarray:
        """World points (n, 3) -> plane coordinates (n, 2), mm."""
        d = np.asarray(points, dtype=float) - self.origin
        return np.column_stack([d @ self.e1, d @ self.e2])

    def to_world(self, uv: np.ndarray) -> np.ndarray:
        """Plane coordinates (n, 2), mm -> world points (n, 3), mm."""
        uv = np.asarray(uv, dtype=float)
        return self.origin + uv[:, :1] * self.e1 + uv[:, 1:2] * self.e2

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {
            "name": self.name,
            "s_mm": self.s_mm,
            "origin_mm": self.origin.tolist(),
            "normal": self.normal.tolist(),
            "e1": self.e1.tolist(),
            "e2": self.e2.tolist(),
        }


def make_plane(origin, normal, e1_hint=None, *, s_mm=None, name=None) -> Plane:
    """Build a :class:`Plane` from an origin and a normal.

    Parameters
    ----------
    origin : array_like
        (3,) mm, world frame.
    normal : array_like
        (3,) non-zero; normalised here.
    e1_hint : array_like, optional
        (3,) direction projected onto the plane to give ``e1``; if absent or parallel to
        the normal, the world axis least aligned with the normal is used.
    s_mm : float, optional
        Arc length of the origin along a centerline.
    name : str, optional
        Landmark name.

    Returns
    -------
    Plane

    Raises
    ------
    InputError
        If the normal is zero or not finite, or the origin is not a finite 3-vector.
    """
    o = np.array(origin, dtype=float).ravel()  # a copy: it is frozen below
    if o.shape != (3,) or not np.all(np.isfinite(o)):
        raise InputError(f"origin = {_fmt_vec(o)}: must be a finite 3-vector")
    n = _unit(normal, "normal")
    e1 = None
    if e1_hint is not None:
        e1 = _project_to_plane(np.asarray(e1_hint, dtype=float).ravel(), n)
    if e1 is None:
        e1 = _project_to_plane(_least_aligned_axis(n), n)
    e2 = np.cross(n, e1)
    for a in (o, n, e1, e2):
        a.setflags(write=False)
    return Plane(o, n, e1, e2, None if s_mm is None else float(s_mm), name)


def centerline_tangents(centerline: Centerline) -> np.ndarray:
    """Unit tangents at the centerline points, (n, 3).

    Central differences of the neighbouring points (one-sided at the ends).
    """
    p = centerline.points
    t = np.empty_like(p)
    t[1:-1] = p[2:] - p[:-2]
    t[0] = p[1] - p[0]
    t[-1] = p[-1] - p[-2]
    ln = np.linalg.norm(t, axis=1, keepdims=True)
    # a zero central difference (a polyline folding back) falls back to the forward segment
    bad = ln[:, 0] < _EPS
    if np.any(bad):
        fwd = np.vstack([p[1:] - p[:-1], p[-1:] - p[-2:-1]])
        t[bad] = fwd[bad]
        ln = np.linalg.norm(t, axis=1, keepdims=True)
    return t / ln


_FRAME_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _transport_frame(centerline: Centerline, tangents: np.ndarray) -> np.ndarray:
    """Rotation-minimising reference normals along the polyline (double reflection).

    Cached per centerline object (records are frozen), since the recurrence is a Python loop.
    """
    cached = _FRAME_CACHE.get(centerline)
    if cached is not None:
        return cached
    p = centerline.points
    r = np.empty_like(p)
    r0 = _project_to_plane(_least_aligned_axis(tangents[0]), tangents[0])
    r[0] = r0
    for i in range(len(p) - 1):
        v1 = p[i + 1] - p[i]
        c1 = v1 @ v1
        rl = r[i] - (2.0 / c1) * (v1 @ r[i]) * v1
        tl = tangents[i] - (2.0 / c1) * (v1 @ tangents[i]) * v1
        v2 = tangents[i + 1] - tl
        c2 = v2 @ v2
        r[i + 1] = rl if c2 < _EPS else rl - (2.0 / c2) * (v2 @ rl) * v2
    r.setflags(write=False)
    _FRAME_CACHE[centerline] = r
    return r


def _check_s(centerline: Centerline, s_mm: float, name: str = "s_mm") -> float:
    s = float(s_mm)
    length = centerline.length_mm
    if not math.isfinite(s) or s < 0.0 or s > length:
        raise InputError(
            f"{name} = {s:.6g}: must be in [0, {length:.6g}] mm (the centerline length)"
        )
    return s


def plane_at(
    centerline: Centerline,
    s_mm: float,
    *,
    name: str | None = None,
    tangent_window_mm: float = 1.0,
) -> Plane:
    """Plane normal to the centerline at arc length ``s_mm`` from its first point.

    Parameters
    ----------
    centerline : Centerline
        The vessel centerline.
    s_mm : float
        Arc length, mm, in ``[0, centerline.length_mm]``.
    name : str, optional
        Landmark name stored on the plane.
    tangent_window_mm : float
        > 0 (default 1 mm): the tangent is the chord between the centerline points
        interpolated at ``s - w/2`` and ``s + w/2`` (clamped to the ends). This smooths the
        sub-millimetre jitter of image-based centerlines (the vmtk centerline of the Saitta
        case has 0.02-0.1 mm point spacing; a one-sided difference at its first point tilts
        the plane so far that the area is five times too large, see ``docs/anatomy.md``).
        0: the tangent is interpolated linearly between the tangents of the two neighbouring
        points (central differences).

    Returns
    -------
    Plane
        Origin on the centerline, normal = tangent, ``e1`` from the reference normals.

    Raises
    ------
    InputError
        If ``s_mm`` is outside the centerline.
    """
    s = _check_s(centerline, s_mm)
    arc = centerline.arc_length_mm
    p = centerline.points
    i = int(np.clip(np.searchsorted(arc, s, side="right") - 1, 0, len(arc) - 2))
    w = (s - arc[i]) / (arc[i + 1] - arc[i])
    origin = (1.0 - w) * p[i] + w * p[i + 1]
    tans = centerline_tangents(centerline)
    if tangent_window_mm > 0.0:
        lo, hi = max(0.0, s - tangent_window_mm / 2), min(arc[-1], s + tangent_window_mm / 2)
        pa = np.array([np.interp(lo, arc, p[:, k]) for k in range(3)])
        pb = np.array([np.interp(hi, arc, p[:, k]) for k in range(3)])
        tangent = pb - pa
    else:
        tangent = (1.0 - w) * tans[i] + w * tans[i + 1]
    normal = _unit(tangent, "centerline tangent")
    refs = (
        centerline.normals if centerline.normals is not None else _transport_frame(centerline, tans)
    )
    hint = (1.0 - w) * refs[i] + w * refs[i + 1]
    return make_plane(origin, normal, hint, s_mm=s, name=name)


# --------------------------------------------------------------------------------------------
# cutting
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Cut:
    loops: list[np.ndarray]  # closed loops, world (k, 3), no repeated closing point
    n_open: int
    n_segments: int


def _cut(mesh: SurfaceMesh, plane: Plane) -> _Cut:
    pts, tri = mesh.points, mesh.triangles
    d = (pts - plane.origin) @ plane.normal
    side = d >= 0.0
    ts = side[tri]
    cnt = ts.sum(axis=1)
    hit = (cnt == 1) | (cnt == 2)
    if not np.any(hit):
        return _Cut([], 0, 0)
    t = tri[hit]
    s = ts[hit]
    a = t[:, [0, 1, 2]]
    b = t[:, [1, 2, 0]]
    crossing = s[:, [0, 1, 2]] != s[:, [1, 2, 0]]  # exactly two per triangle
    ea = a[crossing].reshape(-1, 2)
    eb = b[crossing].reshape(-1, 2)
    lo = np.minimum(ea, eb).ravel()
    hi = np.maximum(ea, eb).ravel()
    key = lo * np.int64(len(pts)) + hi
    ukey, inv = np.unique(key, return_inverse=True)
    ulo, uhi = ukey // len(pts), ukey % len(pts)
    dl, dh = d[ulo], d[uhi]
    tt = dl / (dl - dh)
    nodes = pts[ulo] + tt[:, None] * (pts[uhi] - pts[ulo])
    seg = inv.reshape(-1, 2)
    nn = len(ukey)
    # adjacency: each node has at most 2 segments on a manifold surface
    nbr = np.full((nn, 2), -1, dtype=np.int64)
    deg = np.zeros(nn, dtype=np.int64)
    for k in (0, 1):
        for x, y in zip(seg[:, k], seg[:, 1 - k], strict=True):
            if deg[x] < 2:
                nbr[x, deg[x]] = y
            deg[x] += 1
    visited = np.zeros(nn, dtype=bool)
    loops: list[np.ndarray] = []
    n_open = 0
    # open chains first, starting from their ends
    order = list(np.flatnonzero(deg == 1)) + list(range(nn))
    for start in order:
        if visited[start] or deg[start] == 0:
            continue
        chain = [start]
        visited[start] = True
        prev, cur = -1, start
        closed = False
        while True:
            nxt = -1
            for c in nbr[cur]:
                if c >= 0 and c != prev and not visited[c]:
                    nxt = c
                    break
            if nxt < 0:
                closed = deg[cur] == 2 and start in nbr[cur] and len(chain) > 2
                break
            chain.append(nxt)
            visited[nxt] = True
            prev, cur = cur, nxt
        if closed and deg[start] == 2:
            loops.append(nodes[chain])
        else:
            n_open += 1
    return _Cut(loops, n_open, len(seg))


def cut_loops(mesh: SurfaceMesh, plane: Plane) -> tuple[list[np.ndarray], int]:
    """All closed loops where the plane cuts the surface.

    Parameters
    ----------
    mesh : SurfaceMesh
        Triangle surface.
    plane : Plane
        Cutting plane.

    Returns
    -------
    loops : list of numpy.ndarray
        Closed loops, each (k, 3) world points, mm, without a repeated closing point.
    n_open : int
        Number of open chains (the plane crosses an open boundary of the surface).
    """
    c = _cut(mesh, plane)
    return c.loops, c.n_open


def _signed_area(uv: np.ndarray) -> float:
    x, y = uv[:, 0], uv[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _contains_origin(uv: np.ndarray) -> bool:
    """Even-odd test of (0, 0) against the closed polygon ``uv``."""
    x, y = uv[:, 0], uv[:, 1]
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    cond = (y > 0) != (y2 > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x + (0.0 - y) * (x2 - x) / (y2 - y)
    return bool(np.count_nonzero(cond & (xc > 0)) % 2)


def _dist_origin(uv: np.ndarray) -> float:
    a, b = uv, np.roll(uv, -1, axis=0)
    ab = b - a
    den = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(
        np.divide(-np.einsum("ij,ij->i", a, ab), den, out=np.zeros(len(a)), where=den > 0), 0, 1
    )
    q = a + t[:, None] * ab
    return float(np.min(np.linalg.norm(q, axis=1)))


def _clean(uv: np.ndarray) -> np.ndarray:
    """Drop consecutive duplicates (corners lying exactly on the plane) and orient CCW."""
    keep = np.linalg.norm(uv - np.roll(uv, 1, axis=0), axis=1) > 1e-12
    uv = uv[keep] if np.count_nonzero(keep) >= 3 else uv
    return uv if _signed_area(uv) > 0 else uv[::-1].copy()


# --------------------------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SectionMetrics:
    """Size of one cross-section polygon (all mm / mm^2, plane frame).

    Attributes
    ----------
    perimeter_mm : float
        Length of the closed polygon (the circumference of report section 5.5.2).
    area_mm2 : float
        Enclosed area.
    diameter_area_eq_mm : float
        Diameter of the circle of equal area, ``sqrt(4 A / pi)`` (circular equivalent).
    diameter_perimeter_eq_mm : float
        Diameter of the circle of equal perimeter, ``P / pi``.
    caliper_min_mm : float
        Minimum caliper (Feret) diameter: smallest width of the convex hull.
    caliper_max_mm : float
        Maximum caliper (Feret) diameter: largest vertex distance on the convex hull.
    centroid_mm : tuple of float
        Area centroid (u, v) in plane coordinates; the centerline point is (0, 0).
    n_vertices : int
        Polygon vertex count.
    """

    perimeter_mm: float
    area_mm2: float
    diameter_area_eq_mm: float
    diameter_perimeter_eq_mm: float
    caliper_min_mm: float
    caliper_max_mm: float
    centroid_mm: tuple[float, float]
    n_vertices: int

    @property
    def radius_area_eq_mm(self) -> float:
        """Radius of the circle of equal area."""
        return 0.5 * self.diameter_area_eq_mm

    @property
    def caliper_ratio(self) -> float:
        """``caliper_min_mm / caliper_max_mm`` (1 for a circle; ellipse axis ratio)."""
        return self.caliper_min_mm / self.caliper_max_mm

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {
            "perimeter_mm": self.perimeter_mm,
            "area_mm2": self.area_mm2,
            "diameter_area_eq_mm": self.diameter_area_eq_mm,
            "diameter_perimeter_eq_mm": self.diameter_perimeter_eq_mm,
            "caliper_min_mm": self.caliper_min_mm,
            "caliper_max_mm": self.caliper_max_mm,
            "caliper_ratio": self.caliper_ratio,
            "centroid_mm": list(self.centroid_mm),
            "n_vertices": self.n_vertices,
        }


def _check_polygon(polygon, name: str = "polygon") -> np.ndarray:
    p = np.asarray(polygon, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise InputError(f"{name}.shape = {p.shape}: must be (N, 2) with N >= 3")
    if not np.all(np.isfinite(p)):
        raise InputError(f"{name}: contains NaN or inf; must be finite")
    return p


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2D points, counter-clockwise, (h, 2) (Andrew's monotone chain)."""
    p = np.unique(np.asarray(points, dtype=float), axis=0)  # sorted by x, then y
    if len(p) < 3:
        return p

    def half(seq):
        out: list[np.ndarray] = []
        for q in seq:
            while len(out) >= 2:
                o, a = out[-2], out[-1]
                if (a[0] - o[0]) * (q[1] - o[1]) - (a[1] - o[1]) * (q[0] - o[0]) <= 0:
                    out.pop()
                else:
                    break
            out.append(q)
        return out

    lower = half(p)
    upper = half(p[::-1])
    return np.array(lower[:-1] + upper[:-1])


def caliper_diameters(polygon: np.ndarray) -> tuple[float, float]:
    """Minimum and maximum caliper (Feret) diameters of a polygon, mm.

    The minimum width of a convex polygon is attained with one caliper flush with a hull
    edge, and the maximum with both calipers on hull vertices (the rotating-calipers
    theorems, Toussaint 1983). Both are evaluated exactly here over all hull edges /
    vertex pairs, vectorised (O(h^2), h = hull size, a few hundred for a CT section).

    Parameters
    ----------
    polygon : numpy.ndarray
        (N, 2) vertices.

    Returns
    -------
    (float, float)
        ``(caliper_min_mm, caliper_max_mm)``.
    """
    h = convex_hull(_check_polygon(polygon))
    if len(h) < 3:
        d = float(np.linalg.norm(h[-1] - h[0])) if len(h) == 2 else 0.0
        return 0.0, d
    nxt = np.roll(h, -1, axis=0)
    e = nxt - h
    n = np.column_stack([-e[:, 1], e[:, 0]]) / np.linalg.norm(e, axis=1, keepdims=True)
    wmin = math.inf
    dmax = 0.0
    step = max(1, 4_000_000 // len(h))
    for k in range(0, len(h), step):
        rel = h[None, :, :] - h[k : k + step, None, :]  # (chunk, h, 2)
        widths = np.abs(np.einsum("chj,cj->ch", rel, n[k : k + step])).max(axis=1)
        wmin = min(wmin, float(widths.min()))
        dmax = max(dmax, float(np.sqrt(np.einsum("chj,chj->ch", rel, rel).max())))
    return wmin, dmax


def section_metrics(polygon: np.ndarray) -> SectionMetrics:
    """Perimeter, area, equivalent diameters, calipers and centroid of a closed polygon.

    Parameters
    ----------
    polygon : numpy.ndarray
        (N, 2) vertices in order (either orientation), mm; the closing edge is implied.

    Returns
    -------
    SectionMetrics
    """
    p = _check_polygon(polygon)
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    a2 = float(cross.sum())
    if abs(a2) < _EPS:
        raise InputError("polygon: has zero area; vertices must not be collinear")
    area = 0.5 * abs(a2)
    cx = float(((p[:, 0] + q[:, 0]) * cross).sum() / (3.0 * a2))
    cy = float(((p[:, 1] + q[:, 1]) * cross).sum() / (3.0 * a2))
    perim = float(np.linalg.norm(q - p, axis=1).sum())
    cmin, cmax = caliper_diameters(p)
    return SectionMetrics(
        perimeter_mm=perim,
        area_mm2=area,
        diameter_area_eq_mm=2.0 * math.sqrt(area / math.pi),
        diameter_perimeter_eq_mm=perim / math.pi,
        caliper_min_mm=cmin,
        caliper_max_mm=cmax,
        centroid_mm=(cx, cy),
        n_vertices=len(p),
    )


# --------------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Section:
    """One cross-section: the plane, the polygon in plane coordinates and its metrics.

    Attributes
    ----------
    plane : Plane
        The cutting plane and its frame.
    polygon_mm : numpy.ndarray
        (N, 2) counter-clockwise vertices, mm, plane frame, no repeated closing vertex.
    metrics : SectionMetrics
        Size of ``polygon_mm``.
    n_loops : int
        Closed loops found in the plane (the kept one included).
    """

    plane: Plane
    polygon_mm: np.ndarray
    metrics: SectionMetrics
    n_loops: int = 1

    @property
    def name(self) -> str | None:
        """Landmark name of the plane."""
        return self.plane.name

    @property
    def s_mm(self) -> float | None:
        """Arc length of the plane origin along the centerline, mm."""
        return self.plane.s_mm

    @property
    def points_world_mm(self) -> np.ndarray:
        """(N, 3) polygon vertices in the world frame, mm."""
        return self.plane.to_world(self.polygon_mm)

    def to_dict(self, *, include_polygon: bool = False) -> dict:
        """JSON-ready dict (the polygon only if asked)."""
        d = {
            "plane": self.plane.to_dict(),
            "metrics": self.metrics.to_dict(),
            "n_loops": self.n_loops,
        }
        if include_polygon:
            d["polygon_mm"] = self.polygon_mm.tolist()
        return d


def cut_section(mesh: SurfaceMesh, plane: Plane) -> Section:
    """Cut the surface with the plane and keep the loop around the plane origin.

    Parameters
    ----------
    mesh : SurfaceMesh
        Lumen (or wall) triangle surface, mm.
    plane : Plane
        Cutting plane; its origin should be the centerline point.

    Returns
    -------
    Section

    Raises
    ------
    InputError
        If the plane misses the mesh, or no closed loop encloses the plane origin.
    """
    c = _cut(mesh, plane)
    where = "" if plane.s_mm is None else f" at s_mm = {plane.s_mm:.6g}"
    if plane.name:
        where += f" ({plane.name})"
    if c.n_segments == 0:
        raise InputError(
            f"plane{where} origin = {_fmt_vec(plane.origin)}, normal = {_fmt_vec(plane.normal)}: "
            "misses the mesh (no triangle crosses it)"
        )
    best = None
    nearest = math.inf
    for loop in c.loops:
        uv = plane.to_plane(loop)
        if _contains_origin(uv):
            area = abs(_signed_area(uv))
            if best is None or area < best[0]:
                best = (area, uv)
        else:
            nearest = min(nearest, _dist_origin(uv))
    if best is None:
        extra = f"; {c.n_open} open chain(s) (the plane meets an open end)" if c.n_open else ""
        near = f", nearest {nearest:.3g} mm away" if math.isfinite(nearest) else ""
        raise InputError(
            f"plane{where}: no closed loop encloses the centerline point "
            f"{_fmt_vec(plane.origin)} ({len(c.loops)} closed loop(s){near}{extra})"
        )
    uv = _clean(best[1])
    uv.setflags(write=False)
    return Section(plane, uv, section_metrics(uv), len(c.loops))


def section_at(
    mesh: SurfaceMesh,
    centerline: Centerline,
    s_mm: float,
    *,
    name: str | None = None,
    tangent_window_mm: float = 1.0,
) -> Section:
    """Section normal to the centerline at arc length ``s_mm`` (see :func:`plane_at`)."""
    plane = plane_at(centerline, s_mm, name=name, tangent_window_mm=tangent_window_mm)
    return cut_section(mesh, plane)


def sections_at(
    mesh: SurfaceMesh,
    centerline: Centerline,
    landmarks: Mapping[str, float],
    *,
    tangent_window_mm: float = 1.0,
) -> dict[str, Section]:
    """Sections at named landmarks.

    Parameters
    ----------
    mesh : SurfaceMesh
        Triangle surface.
    centerline : Centerline
        The centerline the arc lengths refer to.
    landmarks : Mapping[str, float]
        Name -> arc length, mm (e.g. ``{"proximal": 40.0, "distal": 160.0}``).
    tangent_window_mm : float
        See :func:`plane_at`.

    Returns
    -------
    dict[str, Section]
        In the order of ``landmarks``.
    """
    for k, v in landmarks.items():
        _check_s(centerline, v, f"landmarks[{k!r}]")
    return {
        k: section_at(mesh, centerline, v, name=k, tangent_window_mm=tangent_window_mm)
        for k, v in landmarks.items()
    }


def section_from_points(source) -> np.ndarray:
    """A cross-section polygon given directly: a CSV path (``x_mm,y_mm``) or an (N, 2) array.

    Returns
    -------
    numpy.ndarray
        (N, 2) counter-clockwise, mm, without a repeated closing vertex.
    """
    if isinstance(source, (str, Path)):
        return read_section_points(source)
    p = _check_polygon(source)
    if len(p) > 3 and np.array_equal(p[0], p[-1]):
        p = p[:-1]
    if abs(_signed_area(p)) < _EPS:
        raise InputError("polygon: has zero area; vertices must not be collinear")
    return p if _signed_area(p) > 0 else p[::-1].copy()


def distance_along_centerline(a, b, landmarks: Mapping[str, float] | None = None) -> float:
    """Distance between two planes along the centerline (arc-length difference), mm.

    Parameters
    ----------
    a, b : Plane, Section, float or str
        Planes/sections carrying ``s_mm``, arc lengths in mm, or landmark names.
    landmarks : Mapping[str, float], optional
        Needed when ``a`` or ``b`` is a name.

    Returns
    -------
    float
        ``|s_b - s_a|``.
    """

    def s_of(x, label: str) -> float:
        if isinstance(x, Section):
            x = x.plane
        if isinstance(x, Plane):
            if x.s_mm is None:
                raise InputError(f"{label}: plane has no s_mm (not built from a centerline)")
            return x.s_mm
        if isinstance(x, str):
            if landmarks is None or x not in landmarks:
                known = ", ".join(landmarks or {}) or "none"
                raise InputError(f"{label} = {x!r}: unknown landmark; known: {known}")
            return float(landmarks[x])
        return float(x)

    return abs(s_of(b, "b") - s_of(a, "a"))


@dataclass(frozen=True, eq=False)
class LandingZone:
    """Top and bottom stent planes (report section 5.5.2) and the distance between them.

    Attributes
    ----------
    proximal, distal : Section
        Sections at the top and bottom of the stent.
    length_mm : float
        Arc-length distance between the two planes along the centerline.
    """

    proximal: Section
    distal: Section
    length_mm: float

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {
            "proximal": self.proximal.to_dict(),
            "distal": self.distal.to_dict(),
            "length_mm": self.length_mm,
        }


def landing_zone(
    mesh: SurfaceMesh,
    centerline: Centerline,
    proximal_s_mm: float,
    distal_s_mm: float,
    *,
    tangent_window_mm: float = 1.0,
) -> LandingZone:
    """Sections at the top and bottom of the stent and their arc-length distance.

    Parameters
    ----------
    mesh : SurfaceMesh
        Triangle surface.
    centerline : Centerline
        Centerline the arc lengths refer to.
    proximal_s_mm, distal_s_mm : float
        Arc lengths of the top and bottom planes, mm.
    tangent_window_mm : float
        See :func:`plane_at`.

    Returns
    -------
    LandingZone
    """
    marks = {"proximal": proximal_s_mm, "distal": distal_s_mm}
    secs = sections_at(mesh, centerline, marks, tangent_window_mm=tangent_window_mm)
    return LandingZone(
        secs["proximal"],
        secs["distal"],
        distance_along_centerline(secs["proximal"], secs["distal"]),
    )
