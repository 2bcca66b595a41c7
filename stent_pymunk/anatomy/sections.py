"""Cross-sections of a vessel surface: cut the mesh with a plane, keep the loop around it.

Planes are in :mod:`.frames`, section metrics in :mod:`.metrics`, the landing zone in
:mod:`.landing`. The wall tissue of a section from a label map's segments is here too.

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
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stent_pymunk.anatomy.frames import (
    Plane,
    _check_s,
    _fmt_vec,
    plane_at,
)
from stent_pymunk.anatomy.mesh_io import Centerline, LabelMap, SurfaceMesh
from stent_pymunk.anatomy.metrics import SectionMetrics, section_metrics
from stent_pymunk.errors import InputError
from stent_pymunk.geometry.polygon import (
    centroid,
    nearest_on_ring,
    orient_ccw,
    points_inside,
    signed_area,
    validate_polygon,
)

__all__ = [
    "Section",
    "cut_loops",
    "cut_section",
    "section_at",
    "sections_at",
    "section_from_points",
    "SectionTissue",
    "section_tissue",
]


@dataclass(frozen=True)
class _Cut:
    loops: list[np.ndarray]  # closed loops, world (k, 3), no repeated closing point
    n_open: int
    n_segments: int


def _cut(mesh: SurfaceMesh, plane: Plane) -> _Cut:
    pts, tri = mesh.points, mesh.triangles
    d = (pts - plane.origin) @ plane.normal
    ts = (d >= 0.0)[tri]
    hit = (ts[:, 0] != ts[:, 1]) | (ts[:, 1] != ts[:, 2])  # 1 or 2 vertices on the + side
    if not np.any(hit):
        return _Cut([], 0, 0)
    t, s = tri[hit], ts[hit]
    crossing = s[:, [0, 1, 2]] != s[:, [1, 2, 0]]  # exactly two per triangle
    ea = t[:, [0, 1, 2]][crossing].reshape(-1, 2)
    eb = t[:, [1, 2, 0]][crossing].reshape(-1, 2)
    key = np.minimum(ea, eb).ravel() * np.int64(len(pts)) + np.maximum(ea, eb).ravel()
    ukey, inv = np.unique(key, return_inverse=True)
    ulo, uhi = ukey // len(pts), ukey % len(pts)
    tt = d[ulo] / (d[ulo] - d[uhi])
    nodes = pts[ulo] + tt[:, None] * (pts[uhi] - pts[ulo])
    seg = inv.reshape(-1, 2)
    chains = _walk(seg.tolist(), len(ukey))
    loops = [nodes[c] for c, closed in chains if closed]
    return _Cut(loops, len(chains) - len(loops), len(seg))


def _walk(pairs: list, nn: int) -> list[tuple[list[int], bool]]:
    """The chains of segments ``pairs`` over ``nn`` nodes: ``(node indices, closed)``.

    Each node has at most 2 segments on a manifold surface (Python lists: the walk visits one
    node at a time, and list items are ~5x cheaper than array items); open chains first,
    started from their ends.
    """
    nbr = [[-1, -1] for _ in range(nn)]
    deg = [0] * nn
    for k in (0, 1):
        for pair in pairs:
            x, y = pair[k], pair[1 - k]
            if deg[x] < 2:
                nbr[x][deg[x]] = y
            deg[x] += 1
    visited = [False] * nn
    starts = [i for i in range(nn) if deg[i] == 1] + list(range(nn))
    return [_chain(i, nbr, deg, visited) for i in starts if not visited[i] and deg[i] > 0]


def _chain(start: int, nbr: list, deg: list, visited: list) -> tuple[list[int], bool]:
    """The chain from ``start`` (marked visited) and whether it closes on itself."""
    chain, prev, cur = [start], -1, start
    visited[start] = True
    while True:
        nxt = next((c for c in nbr[cur] if c >= 0 and c != prev and not visited[c]), -1)
        if nxt < 0:
            closed = deg[cur] == 2 and start in nbr[cur] and len(chain) > 2
            return chain, closed and deg[start] == 2
        chain.append(nxt)
        visited[nxt] = True
        prev, cur = cur, nxt


def cut_loops(mesh: SurfaceMesh, plane: Plane) -> tuple[list[np.ndarray], int]:
    """Closed loops ((k, 3) world mm) where the plane cuts the surface, and open chains' count."""
    c = _cut(mesh, plane)
    return c.loops, c.n_open


def _clean(uv: np.ndarray) -> np.ndarray:
    """Drop consecutive duplicates (corners lying exactly on the plane) and orient CCW."""
    keep = np.linalg.norm(uv - np.roll(uv, 1, axis=0), axis=1) > 1e-12
    uv = uv[keep] if np.count_nonzero(keep) >= 3 else uv
    return orient_ccw(uv, keep_first=False)


@dataclass(frozen=True, eq=False)
class Section:
    """A cross-section: plane, polygon ((N, 2) CCW mm, plane frame), metrics, loops in the plane."""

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
        d: dict = {"plane": self.plane.to_dict(), "metrics": self.metrics.to_dict()}
        d["n_loops"] = self.n_loops
        if include_polygon:
            d["polygon_mm"] = self.polygon_mm.tolist()
        return d


def cut_section(mesh: SurfaceMesh, plane: Plane) -> Section:
    """Cut the surface with the plane; the loop around the plane origin (InputError if none)."""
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
        if points_inside(np.zeros((1, 2)), uv)[0]:  # even-odd test of the plane origin
            area = abs(signed_area(uv))
            if best is None or area < best[0]:
                best = (area, uv)
        else:
            nearest = min(nearest, float(nearest_on_ring(np.zeros((1, 2)), uv)[0][0]))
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
    """Sections at named arc lengths (e.g. ``{"proximal": 40.0}``, mm), in their order."""
    for k, v in landmarks.items():
        _check_s(centerline, v, f"landmarks[{k!r}]")
    return {
        k: section_at(mesh, centerline, v, name=k, tangent_window_mm=tangent_window_mm)
        for k, v in landmarks.items()
    }


def section_from_points(source) -> np.ndarray:
    """A section polygon from a CSV path or an (N, 2) array: validated, counter-clockwise."""
    name = "polygon"
    if isinstance(source, (str, Path)):  # the one section reader (geometry.points_io)
        from stent_pymunk.geometry.points_io import read_points_tissue

        source, name = read_points_tissue(source)[0], f"section {Path(source).name}"
    return orient_ccw(validate_polygon(source, name, orient=False), keep_first=False)


def tissue_extent_deg(polygon_mm, labels, kind: str) -> float:
    """Circumferential extent of ``kind``: the angle its vertices span about the centroid."""
    p = np.asarray(polygon_mm, dtype=float)
    d = p - centroid(p)
    turn = np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0])), append=0.0)
    turn[-1] = 2 * np.pi - turn[:-1].sum()  # the closing edge
    trib = np.degrees(0.5 * (turn + np.roll(turn, 1)))
    return float(np.clip(trib[np.array(labels) == kind].sum(), 0.0, 360.0))


@dataclass(frozen=True, eq=False)
class SectionTissue:
    """The wall tissue behind each vertex of a section's lumen polygon (``docs/tissue.md``).

    ``labels`` (``wall``, ``calcium``, ``thrombus``) and ``thickness_mm`` (the thrombus
    layer along the outward normal ``normals``; 0 elsewhere), per vertex of ``polygon_mm``.
    """

    polygon_mm: np.ndarray
    labels: tuple[str, ...]
    thickness_mm: np.ndarray
    normals: np.ndarray

    def scene_wall(self, thrombus_modulus_kpa: float | None) -> tuple[np.ndarray, dict]:
        """The wall polygon and the ``AortaSpec`` tissue fields of a scene of this section.

        The polygon is the wall behind the thrombus (the lumen moved out by the layer's
        thickness: the engines put the layer back on it). Without a modulus (no sourced
        value) the thrombus is left out and the lumen polygon kept.
        """
        drop = thrombus_modulus_kpa is None
        labels = ["wall" if t == "thrombus" and drop else t for t in self.labels]
        if "thrombus" not in labels:
            return self.polygon_mm, {"tissue": labels} if "calcium" in labels else {}
        outer = self.polygon_mm + self.thickness_mm[:, None] * self.normals
        fields = {"thrombus_thickness_mm": self.thickness_mm.tolist()}
        return outer, {"tissue": labels, **fields, "thrombus_modulus_kpa": thrombus_modulus_kpa}


def section_tissue(
    section: Section,
    thrombus: LabelMap | None = None,
    calcium: LabelMap | None = None,
    *,
    reach_vox: float = 1.5,
    depth_mm: float = 30.0,
) -> SectionTissue:
    """The tissue behind each vertex of ``section``'s lumen, sampled from segment masks.

    Along each vertex's outward normal (in the plane; samples every quarter voxel, nearest
    voxel) the first calcium or thrombus voxel within ``reach_vox`` voxels of the lumen
    boundary labels the vertex; a thrombus vertex's thickness runs to the first sample past
    the layer (at most ``depth_mm``).
    """
    uv = section.polygon_mm
    edge = np.roll(uv, -1, axis=0) - uv
    out = np.column_stack([edge[:, 1], -edge[:, 0]]) / np.linalg.norm(edge, axis=1)[:, None]
    normals = out + np.roll(out, 1, axis=0)  # CCW: (dy, -dx) points out; vertex = both edges
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    masks = [m for m in (calcium, thrombus) if m is not None]
    labels = np.array(["wall"] * len(uv), dtype=object)
    thick = np.zeros(len(uv))
    if not masks:
        return SectionTissue(uv, tuple(labels), thick, normals)
    vox = float(masks[0].spacing_mm.min())
    t = np.arange(0.0, depth_mm, 0.25 * vox)
    near = t <= reach_vox * float(masks[0].spacing_mm.max())
    rays = uv[:, None, :] + t[None, :, None] * normals[:, None, :]
    pts = section.plane.to_world(rays.reshape(-1, 2))
    hits = [_sample(m, pts).reshape(len(uv), len(t)) for m in masks]
    first = [np.where((h & near).any(axis=1), np.argmax(h & near, axis=1), len(t)) for h in hits]
    if calcium is not None:
        labels[first[0] < (first[1] if thrombus is not None else len(t))] = "calcium"
    if thrombus is not None:
        h, f = hits[-1], first[-1]
        on = (f < len(t)) & (labels == "wall")
        past = ~h & (np.arange(len(t))[None, :] > f[:, None])
        end = np.where(past.any(axis=1), np.argmax(past, axis=1), len(t) - 1)
        labels[on], thick[on] = "thrombus", t[end[on]]
    return SectionTissue(uv, tuple(str(x) for x in labels), thick, normals)


def _sample(mask: LabelMap, world: np.ndarray) -> np.ndarray:
    """Nearest-voxel value (nonzero: True) of ``mask`` at world points; False outside."""
    ijk = np.rint((world - mask.affine[:3, 3]) @ np.linalg.inv(mask.affine[:3, :3]).T).astype(int)
    inside = np.all((ijk >= 0) & (ijk < np.array(mask.data.shape)), axis=1)
    out = np.zeros(len(world), bool)
    i = ijk[inside]
    out[inside] = mask.data[i[:, 0], i[:, 1], i[:, 2]] != 0
    return out
