"""Generated triangle meshes with known cross-sections, for tests and examples.

Every tube is open at both ends and swept along a centerline with ``n_around`` vertices
per ring. Ring vertices lie *on* the analytic surface, so a cut polygon is inscribed in the
analytic curve: for a circle of radius R, the perimeter is short by a relative
``1 - sinc(pi / n_around)`` (about ``(pi / n)^2 / 6``: 1.0e-4 at n = 128).
"""

from __future__ import annotations

import numpy as np

from stent_pymunk.anatomy.mesh_io import Centerline, SurfaceMesh
from stent_pymunk.errors import InputError

__all__ = [
    "straight_tube",
    "elliptic_tube",
    "bulged_tube",
    "curved_tube",
    "straight_centerline",
    "arc_centerline",
    "merge_meshes",
]


def _check_pos(**kw: float) -> None:
    for k, v in kw.items():
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{k} = {v}: must be a finite number > 0")


def _sweep(centers, n1, n2, offsets_fn, n_around: int, source: str) -> SurfaceMesh:
    """Rings ``center + a n1 + b n2`` with ``(a, b) = offsets_fn(theta, ring_index)``."""
    if n_around < 3:
        raise InputError(f"n_around = {n_around}: must be >= 3")
    theta = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    rings = []
    for i, c in enumerate(centers):
        a, b = offsets_fn(theta, i)
        rings.append(c + a[:, None] * n1[i] + b[:, None] * n2[i])
    pts = np.concatenate(rings)
    n_rings = len(centers)
    i = np.arange(n_rings - 1)[:, None] * n_around
    j = np.arange(n_around)[None, :]
    v00 = (i + j).ravel()
    v01 = (i + (j + 1) % n_around).ravel()
    v10 = v00 + n_around
    v11 = v01 + n_around
    tri = np.concatenate([np.column_stack([v00, v01, v11]), np.column_stack([v00, v11, v10])])
    return SurfaceMesh(pts, tri, source=source)


def _z_axis(length_mm: float, n_along: int, center):
    if n_along < 1:
        raise InputError(f"n_along = {n_along}: must be >= 1")
    z = np.linspace(0.0, length_mm, n_along + 1)
    c = np.asarray(center, dtype=float)
    centers = c + np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    ones = np.ones((len(z), 1))
    return z, centers, ones * [1.0, 0.0, 0.0], ones * [0.0, 1.0, 0.0]


def straight_tube(
    radius_mm: float = 12.0,
    length_mm: float = 60.0,
    *,
    n_around: int = 128,
    n_along: int = 12,
    center=(0.0, 0.0, 0.0),
) -> SurfaceMesh:
    """Circular tube along +z from ``center`` (z from 0 to ``length_mm``)."""
    _check_pos(radius_mm=radius_mm, length_mm=length_mm)
    _, c, n1, n2 = _z_axis(length_mm, n_along, center)
    return _sweep(
        c,
        n1,
        n2,
        lambda t, i: (radius_mm * np.cos(t), radius_mm * np.sin(t)),
        n_around,
        f"straight_tube(r={radius_mm})",
    )


def elliptic_tube(
    a_mm: float = 14.0,
    b_mm: float = 10.0,
    length_mm: float = 60.0,
    *,
    n_around: int = 256,
    n_along: int = 12,
    center=(0.0, 0.0, 0.0),
) -> SurfaceMesh:
    """Elliptic tube along +z; semi-axis ``a_mm`` along x, ``b_mm`` along y."""
    _check_pos(a_mm=a_mm, b_mm=b_mm, length_mm=length_mm)
    _, c, n1, n2 = _z_axis(length_mm, n_along, center)
    return _sweep(
        c,
        n1,
        n2,
        lambda t, i: (a_mm * np.cos(t), b_mm * np.sin(t)),
        n_around,
        f"elliptic_tube(a={a_mm}, b={b_mm})",
    )


def bulged_tube(
    radius_mm: float = 12.0,
    bulge_mm: float = 8.0,
    length_mm: float = 120.0,
    *,
    bulge_center_mm: float | None = None,
    bulge_width_mm: float = 15.0,
    n_around: int = 128,
    n_along: int = 120,
    center=(0.0, 0.0, 0.0),
) -> tuple[SurfaceMesh, Centerline]:
    """Circular tube with a Gaussian bulge (an aneurysm-like sac) and its centerline.

    The radius is ``r(z) = radius_mm + bulge_mm * exp(-((z - zc) / bulge_width_mm)^2)``;
    ``zc`` defaults to mid-length. The centerline carries ``radius_mm = r(z)``.
    """
    _check_pos(radius_mm=radius_mm, length_mm=length_mm, bulge_width_mm=bulge_width_mm)
    zc = length_mm / 2 if bulge_center_mm is None else bulge_center_mm
    z, c, n1, n2 = _z_axis(length_mm, n_along, center)
    r = radius_mm + bulge_mm * np.exp(-(((z - zc) / bulge_width_mm) ** 2))
    mesh = _sweep(
        c,
        n1,
        n2,
        lambda t, i: (r[i] * np.cos(t), r[i] * np.sin(t)),
        n_around,
        f"bulged_tube(r={radius_mm}, bulge={bulge_mm})",
    )
    return mesh, Centerline(c, r, source="bulged_tube centerline")


def curved_tube(
    tube_radius_mm: float = 10.0,
    bend_radius_mm: float = 50.0,
    angle_deg: float = 180.0,
    *,
    n_around: int = 128,
    n_along: int = 180,
) -> tuple[SurfaceMesh, Centerline]:
    """A torus segment (an arch): tube of circular section bent on a circle in the xy plane.

    The centerline starts at ``(bend_radius_mm, 0, 0)`` and turns counter-clockwise about +z.
    A plane normal to the centerline cuts a circle of radius ``tube_radius_mm``.
    """
    _check_pos(tube_radius_mm=tube_radius_mm, bend_radius_mm=bend_radius_mm, angle_deg=angle_deg)
    if tube_radius_mm >= bend_radius_mm:
        raise InputError(
            f"tube_radius_mm = {tube_radius_mm}: must be < bend_radius_mm = {bend_radius_mm}"
        )
    cl = arc_centerline(bend_radius_mm, angle_deg, n_along)
    phi = np.radians(np.linspace(0.0, angle_deg, n_along + 1))
    n1 = np.column_stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)])
    n2 = np.tile([0.0, 0.0, 1.0], (len(phi), 1))
    mesh = _sweep(
        cl.points,
        n1,
        n2,
        lambda t, i: (tube_radius_mm * np.cos(t), tube_radius_mm * np.sin(t)),
        n_around,
        f"curved_tube(r={tube_radius_mm}, R={bend_radius_mm})",
    )
    return mesh, cl


def straight_centerline(length_mm: float = 60.0, n: int = 61, center=(0.0, 0.0, 0.0)):
    """Centerline of :func:`straight_tube` (+z from ``center``), as a :class:`Centerline`."""
    _check_pos(length_mm=length_mm)
    z = np.linspace(0.0, length_mm, n)
    c = np.asarray(center, dtype=float) + np.column_stack([0 * z, 0 * z, z])
    return Centerline(c, source="straight_centerline")


def arc_centerline(bend_radius_mm: float, angle_deg: float, n_along: int = 180) -> Centerline:
    """Circular-arc centerline in the xy plane, from ``(R, 0, 0)`` counter-clockwise."""
    phi = np.radians(np.linspace(0.0, angle_deg, n_along + 1))
    pts = np.column_stack(
        [bend_radius_mm * np.cos(phi), bend_radius_mm * np.sin(phi), np.zeros_like(phi)]
    )
    return Centerline(pts, source="arc_centerline")


def merge_meshes(*meshes: SurfaceMesh) -> SurfaceMesh:
    """One mesh holding all triangles of ``meshes`` (e.g. two tubes side by side)."""
    pts, tris, off = [], [], 0
    for m in meshes:
        pts.append(m.points)
        tris.append(m.triangles + off)
        off += len(m.points)
    return SurfaceMesh(np.concatenate(pts), np.concatenate(tris), source="merged")
