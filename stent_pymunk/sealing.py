"""Seal analysis of a final stent/aorta pose: gaps, apposition and infolding.

Section 5.4 of the report asks whether a stent "seals" the aorta once expanded (figures 5.3 and
5.4: a 100 mm stent in a 96 mm aorta with an inward blob leaves a gap, a bigger stent does not).
Chapter 6 (last paragraphs) proposes "a value for 'goodness' of fit", a risk factor per stent that
combines the static and the dynamic solution. This module answers both on a 2D cross-section:

* :func:`analyse_seal` turns a final wall polygon and a final stent ring into a :class:`SealResult`
  (gaps beyond a discretisation-aware tolerance, apposition, infolding);
* :func:`seal_tolerance_mm` exposes the tolerance rule (chord sagitta + contact tolerance).

The score built on it lives in :mod:`stent_pymunk.risk`. One family of functions (over 700 lines):
the seal analysis of a final pose, its gap, force and tissue-contact rules, and the fabric
outline the pictures draw from the same allowance.

All coordinates are (n, 2) numpy arrays in millimetres, world frame, closed polygons given without
repeating the first point. The definitions and the numbers are in ``docs/sealing.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple, cast

import numpy as np
import shapely
from numpy.typing import NDArray

from stent_pymunk.errors import InputError
from stent_pymunk.geometry.polygon import as_ring as _as_ring
from stent_pymunk.geometry.polygon import nearest_on_ring as _nearest_on_ring
from stent_pymunk.geometry.polygon import turning_angles as _turning

__all__ = [
    "DEFAULT_CONTACT_TOL_MM",
    "INFOLD_DEPTH_FRACTION",
    "SEAL_ON_THROMBUS_FRACTION",
    "Gap",
    "SealResult",
    "analyse_seal",
    "fabric_outline_mm",
    "seal_tolerance_mm",
    "chord_sagitta_mm",
    "tissue_contact",
]

# Contact tolerance: a wall point closer than this to the stent's fabric counts as apposed.
# 0.5 mm is half the <= 1 mm radial-error target of the project and below
# the radius scatter of CT neck measurements (paired SD 1.18 mm in diameter, i.e. ~0.6 mm in
# radius; section 2.4): a narrower channel cannot be told from a seal on the scan anyway.
DEFAULT_CONTACT_TOL_MM = 0.5

# A stent is "infolded" when some part of its ring lies deeper than this fraction of its
# equivalent radius (perimeter / 2 pi) inside its own convex hull. 0.25 * 15.3 mm = 3.8 mm: deeper
# than the "focal bulge > 3 mm" of the Dillavou hostile-neck criterion ([Dillavou],
# section 2.2), so a ring that merely follows a 3 mm bulge of the wall is not called infolded.
INFOLD_DEPTH_FRACTION = 0.25

# Wall densification step (mm) for distances and apposition; capped at perimeter / 400 so that
# small vessels are sampled as finely as large ones.
_WALL_STEP_MM = 0.25

# The polygonal geometries the analysis works on (see :func:`_polygonal`).
_Polygonal = shapely.Polygon | shapely.MultiPolygon


def _polygonal(geom: shapely.Geometry) -> _Polygonal:
    """Keep the polygonal part of a geometry (make_valid may add lines or points).

    The parts of an overlay result or of make_valid do not overlap, so they are collected into a
    MultiPolygon directly (a union of ~100 chord slivers would cost milliseconds).
    """
    if isinstance(geom, shapely.Polygon | shapely.MultiPolygon):
        return geom
    polys = [
        p
        for g in shapely.get_parts(geom)
        for p in shapely.get_parts(g)
        if isinstance(p, shapely.Polygon) and not p.is_empty
    ]
    if not polys:
        return shapely.Polygon()
    return polys[0] if len(polys) == 1 else shapely.MultiPolygon(polys)


def _valid_polygon(ring: np.ndarray) -> tuple[_Polygonal, bool]:
    """Polygon of a ring, repaired if the ring crosses itself; returns (polygon, is_simple)."""
    simple = bool(shapely.LinearRing(ring).is_simple)
    poly = shapely.Polygon(ring)
    if simple and poly.is_valid:
        return poly, True
    return _polygonal(shapely.make_valid(poly)), simple


def _iter_polygons(geom: shapely.Geometry) -> list[shapely.Polygon]:
    return [g for g in shapely.get_parts(geom) if isinstance(g, shapely.Polygon) and not g.is_empty]


def chord_sagitta_mm(radius_mm: float, n_nodes: int) -> float:
    r"""Sagitta of one chord of a regular ``n_nodes``-gon inscribed in a circle.

    .. math:: s = R \left(1 - \cos\frac{\pi}{N_s}\right)

    This is how far the straight edge between two stent nodes that touch a round wall lies inside
    the wall at mid-chord. The graft fabric spans that chord, so it is not a leak.
    ``radius_mm`` >= 0, ``n_nodes`` >= 3.

    Examples
    --------
    >>> round(chord_sagitta_mm(15.3, 10), 3)
    0.749
    """
    if not (math.isfinite(radius_mm) and radius_mm >= 0):
        raise InputError(f"radius_mm = {radius_mm!r}: must be finite and >= 0")
    if int(n_nodes) != n_nodes or n_nodes < 3:
        raise InputError(f"n_stent_nodes = {n_nodes!r}: must be an integer >= 3")
    return float(radius_mm * (1.0 - math.cos(math.pi / int(n_nodes))))


def _equivalent_radius_mm(lumen: _Polygonal) -> float:
    """Radius of the circle with the lumen's area, mm."""
    return math.sqrt(max(lumen.area, 0.0) / math.pi)


def _contact_tol(contact_tol_mm: float | None) -> float:
    if contact_tol_mm is None:
        return DEFAULT_CONTACT_TOL_MM
    c = float(contact_tol_mm)
    if not (math.isfinite(c) and c > 0):
        raise InputError(f"contact_tol_mm = {contact_tol_mm!r}: must be finite and > 0")
    return c


def seal_tolerance_mm(
    wall_xy: np.ndarray, n_stent_nodes: int, *, contact_tol_mm: float | None = None
) -> float:
    """Widest wall-to-stent-polygon distance that is not a leak, for a round lumen.

    The rule is ``s + c``: the chord sagitta ``s = R_eq (1 - cos(pi / N_s))`` of a stent of
    ``N_s`` nodes touching a circle of the lumen's area-equivalent radius ``R_eq``, plus the
    contact tolerance ``c``. :func:`analyse_seal` applies the same rule point by point (the
    allowance is ``c`` at a node and ``s + c`` at mid-chord, see ``docs/sealing.md``); this
    function returns its mid-chord value. ``wall_xy``: the closed wall polygon, mm, without a
    repeated last point; ``n_stent_nodes`` >= 3; ``contact_tol_mm`` default
    :data:`DEFAULT_CONTACT_TOL_MM`.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    >>> wall = 15.3 * np.c_[np.cos(t), np.sin(t)]
    >>> round(seal_tolerance_mm(wall, 10), 2)
    1.25
    """
    wall = _as_ring(wall_xy, "wall_xy")
    lumen, _ = _valid_polygon(wall)
    return chord_sagitta_mm(_equivalent_radius_mm(lumen), n_stent_nodes) + _contact_tol(
        contact_tol_mm
    )


def _f(x: float | None) -> float | None:
    """Plain float for JSON, None for undefined (never NaN or inf)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _plain(v: Any, *, include_polygons: bool = False) -> Any:
    """A record field as JSON: floats by :func:`_f`, tuples as lists, gaps by their dict."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (str, int, np.integer)):
        return v if isinstance(v, str) else int(v)
    if isinstance(v, tuple):
        return [_plain(x, include_polygons=include_polygons) for x in v]
    if isinstance(v, Gap):
        return v.to_dict(include_polygons=include_polygons)
    return _f(v)


@dataclass(frozen=True)
class Gap:
    """One leak: a connected region between wall and stent wider than the tolerance.

    Attributes
    ----------
    area_mm2 : float
        Area of the gap region (up to the stent polygon), mm^2.
    max_gap_mm : float
        Largest distance from a wall point of the gap to the stent polygon, mm.
    max_excess_mm : float
        Largest distance beyond the fabric allowance (see ``docs/sealing.md``), mm.
    centroid_mm : tuple of float
        Centroid of the gap region, mm.
    angle_deg : float or None
        Direction of the centroid seen from the lumen centroid, degrees counter-clockwise from +x,
        in [0, 360); None when the gap encircles the stent (the direction is undefined).
    widest_point_mm : tuple of float
        Wall point where ``max_gap_mm`` is reached, mm.
    widest_angle_deg : float
        Direction of ``widest_point_mm`` seen from the lumen centroid, degrees.
    angular_extent_deg : float
        Angle subtended at the lumen centroid by the gap's wall points, degrees (360 = all round).
    encircles_stent : bool
        True when the gap goes all the way round the stent.
    polygons : tuple
        For drawing: one ``(exterior, *holes)`` tuple of (n, 2) arrays per polygon part. Not part
        of :meth:`to_dict` unless asked for.
    """

    area_mm2: float
    max_gap_mm: float
    max_excess_mm: float
    centroid_mm: tuple[float, float]
    angle_deg: float | None
    widest_point_mm: tuple[float, float]
    widest_angle_deg: float
    angular_extent_deg: float
    encircles_stent: bool
    polygons: tuple[tuple[np.ndarray, ...], ...] = field(default=(), repr=False, compare=False)

    def to_dict(self, *, include_polygons: bool = False) -> dict[str, Any]:
        """JSON-safe dict; polygons as nested lists of [x, y] when ``include_polygons``."""
        d = {f.name: _plain(getattr(self, f.name)) for f in fields(self) if f.name != "polygons"}
        if include_polygons:
            d["polygons_mm"] = [[ring.tolist() for ring in poly] for poly in self.polygons]
        return d


@dataclass(frozen=True)
class SealResult:
    """Seal verdict and measurements of one final pose (see ``docs/sealing.md``).

    Attributes
    ----------
    sealed : bool
        True when no gap is wider than the tolerance and the stent ring does not cross itself.
    rule : str
        Which rule gave the verdict: ``"stent_self_intersects"``, ``"no_contact_force"``,
        ``"gap_exceeds_tolerance"`` or ``"no_gap_beyond_tolerance"``.
    n_gaps, gap_area_mm2, max_gap_mm, max_excess_mm
        Number of leaks, their total area (mm^2), the widest wall-to-stent distance over them and
        the widest distance beyond the fabric allowance (mm); zeros when sealed.
    gaps : tuple of Gap
        The leaks, largest area first.
    apposition : float
        Fraction of the wall perimeter within the contact tolerance of the stent's fabric, [0, 1].
    tolerance_margin_mm : float
        The contact tolerance less the largest excess of any wall point, mm: the room before a
        gap (> 0), or minus how far the widest leak exceeds the tolerance (< 0).
    infolded : bool
        The ring crosses itself, or part of it lies deeper than ``INFOLD_DEPTH_FRACTION`` of its
        equivalent radius inside its convex hull (the report's crescent).
    stent_self_intersects, wall_self_intersects : bool
        Whether the rings cross themselves (crossing rings are repaired with ``make_valid``).
    concavity_depth_mm : float
        Deepest point of the stent ring inside its convex hull, mm.
    reflex_turn_deg : float
        Total turning of the ring against its orientation (0 for a convex ring), degrees.
    stent_area_fraction : float
        Stent polygon area / lumen area.
    lumen_area_mm2, stent_area_mm2, uncovered_area_mm2 : float
        Lumen area, stent polygon area, lumen area not covered by the stent polygon (includes the
        chord slivers that are not leaks), mm^2.
    max_wall_distance_mm : float
        Largest distance of any wall point outside the stent to the stent polygon, mm (includes
        chord sagittas).
    contact_tol_mm, chord_sagitta_mm, seal_tol_mm, wall_radius_eq_mm, stent_radius_eq_mm : float
        Tolerance derivation: ``seal_tol_mm = chord_sagitta_mm + contact_tol_mm`` with
        ``chord_sagitta_mm = wall_radius_eq_mm * (1 - cos(pi / n_stent_nodes))``.
    n_stent_nodes, n_wall_nodes : int
        Sizes of the inputs.
    lumen_centroid_mm : tuple of float
        Centre used for gap angles, mm.
    contact_force_mN : float or None
        Total force of the stent on the wall, mN per slice (None: judged on geometry alone).
    crown_apposition : float or None
        Apposition by force: the fraction of the stent ring's edges whose two end nodes (the
        crowns) the wall presses on, [0, 1] (None: no crown forces given).
    """

    sealed: bool
    rule: str
    n_gaps: int
    gap_area_mm2: float
    max_gap_mm: float
    max_excess_mm: float
    gaps: tuple[Gap, ...]
    apposition: float
    tolerance_margin_mm: float
    infolded: bool
    stent_self_intersects: bool
    wall_self_intersects: bool
    concavity_depth_mm: float
    reflex_turn_deg: float
    stent_area_fraction: float
    lumen_area_mm2: float
    stent_area_mm2: float
    uncovered_area_mm2: float
    max_wall_distance_mm: float
    contact_tol_mm: float
    chord_sagitta_mm: float
    seal_tol_mm: float
    wall_radius_eq_mm: float
    stent_radius_eq_mm: float
    n_stent_nodes: int
    n_wall_nodes: int
    lumen_centroid_mm: tuple[float, float]
    contact_force_mN: float | None = None
    crown_apposition: float | None = None

    def to_dict(self, *, include_polygons: bool = False) -> dict[str, Any]:
        """JSON-safe dict (None for NaN/inf); ``include_polygons`` adds ``polygons_mm``."""
        return {
            f.name: _plain(getattr(self, f.name), include_polygons=include_polygons)
            for f in fields(self)
        }


def _fabric_allowance(t: np.ndarray, chord: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Bulge of a circular arc of ``radius`` spanning ``chord`` at parameter ``t``, mm.

    Zero at the nodes (t = 0, 1), the chord sagitta at mid-chord.
    """
    r = np.maximum(radius, 0.5 * chord)
    half = 0.5 * chord
    x = (t - 0.5) * chord
    return np.sqrt(np.maximum(r * r - x * x, 0.0)) - np.sqrt(np.maximum(r * r - half * half, 0.0))


def _edge_arc_radius(ring: np.ndarray, r_eq: float) -> np.ndarray:
    """Radius of the fabric arc over each edge ``i -> i+1`` of a ring, mm.

    The local radius of curvature of the ring (mean curvature of the circumcircles through the
    two end nodes and their neighbours; convex nodes only, concave or straight ones count as
    curvature 0), clipped to ``[0.5 r_eq, r_eq]``. On a circle this is the circle's radius; on a
    0.6-ratio ellipse it follows the tighter ends, where a single ``r_eq`` would understate the
    chord sagitta. The lower clip stops a crumpled ring from claiming a large allowance.
    """
    prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
    a = np.linalg.norm(ring - prev, axis=1)
    b = np.linalg.norm(nxt - ring, axis=1)
    c = np.linalg.norm(nxt - prev, axis=1)
    e_in, e_out = ring - prev, nxt - ring
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    orientation = 1.0 if np.sum(cross) >= 0 else -1.0
    with np.errstate(invalid="ignore", divide="ignore"):
        curvature = np.where(a * b * c > 0, 2.0 * orientation * cross / (a * b * c), 0.0)
    curvature = np.maximum(curvature, 0.0)
    k_edge = 0.5 * (curvature + np.roll(curvature, -1))
    with np.errstate(divide="ignore"):
        radius = np.where(k_edge > 0, 1.0 / np.maximum(k_edge, 1e-300), np.inf)
    return np.clip(radius, 0.5 * r_eq, r_eq)


def _angle_deg(v: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(v[..., 1], v[..., 0])) % 360.0


def _angular_extent_deg(angles_deg: np.ndarray) -> float:
    """Smallest arc (degrees) that covers all given directions."""
    if len(angles_deg) == 0:
        return 0.0
    a = np.sort(angles_deg % 360.0)
    steps = np.diff(np.r_[a, a[0] + 360.0])
    return float(360.0 - steps.max())


def _rings_of(geom: shapely.Geometry) -> tuple[tuple[np.ndarray, ...], ...]:
    out = []
    for p in _iter_polygons(geom):
        rings = [np.asarray(p.exterior.coords)[:-1]]
        rings += [np.asarray(h.coords)[:-1] for h in p.interiors]
        out.append(tuple(rings))
    return tuple(out)


def analyse_seal(
    wall_xy: np.ndarray,
    stent_xy: np.ndarray,
    *,
    contact_tol_mm: float | None = None,
    infold_depth_fraction: float = INFOLD_DEPTH_FRACTION,
    contact_force_mN: np.ndarray | None = None,
    crown_force_mN: np.ndarray | None = None,
) -> SealResult:
    """Find the leaks between a final aorta wall and a final stent ring.

    The uncovered lumen (lumen minus stent polygon) is split into regions by removing a band of
    width ``c`` (the contact tolerance) round the stent, so that regions touching only through a
    near-contact are separate. A region is a **leak** when one of its wall points lies farther
    from the stent than the fabric allowance plus ``c``: the allowance is the bulge of a circular
    arc over the nearest stent edge, zero at a node and the chord sagitta at mid-chord (the graft
    fabric spans the chord). The arc radius is the ring's local radius of curvature clipped to
    ``[R_eq / 2, R_eq]``, so on a circle the mid-chord allowance is ``R_eq (1 - cos(pi / N_s))``
    and a ring of nodes on a round wall reads sealed for any ``N_s`` and any rotation.

    ``wall_xy`` (the lumen boundary) and ``stent_xy``: closed polygons, mm, without a repeated
    last point; ``contact_tol_mm`` > 0 (default :data:`DEFAULT_CONTACT_TOL_MM`, 0.5 mm);
    ``infold_depth_fraction``: the concavity depth, of the stent's equivalent radius, above
    which the ring is infolded; ``contact_force_mN``: a simulation's force on each wall node
    (``RawRun.contact_force_mN``): a ring that presses on none is not sealed and apposed
    nowhere, however close it lies (``docs/sealing.md``, contact by force);
    ``crown_force_mN``: the force on each stent node (``RawRun.stent_force_mN``), for the
    ``crown_apposition``. Gives a
    :class:`SealResult`; raises :class:`InputError` on bad shapes, non-finite coordinates,
    fewer than 3 nodes, a degenerate wall or a bad tolerance.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 10, endpoint=False) + 0.1
    >>> s = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    >>> res = analyse_seal(15.3 * np.c_[np.cos(s), np.sin(s)], 15.3 * np.c_[np.cos(t), np.sin(t)])
    >>> res.sealed, res.rule, res.n_gaps
    (True, 'no_gap_beyond_tolerance', 0)
    """
    wall = _as_ring(wall_xy, "wall_xy")
    stent = _as_ring(stent_xy, "stent_xy")
    c = _contact_tol(contact_tol_mm)
    if not (math.isfinite(infold_depth_fraction) and infold_depth_fraction > 0):
        raise InputError(
            f"infold_depth_fraction = {infold_depth_fraction!r}: must be finite and > 0"
        )

    lumen, wall_simple = _valid_polygon(wall)
    if lumen.is_empty or lumen.area <= 0:
        raise InputError("wall_xy encloses no area: the wall polygon is degenerate")
    stent_poly, stent_simple = _valid_polygon(stent)
    r_wall = _equivalent_radius_mm(lumen)
    sagitta = chord_sagitta_mm(r_wall, len(stent))
    centre = np.asarray(lumen.centroid.coords[0])
    w = _wall_samples(wall, stent, stent_poly, r_wall)
    uncovered = _polygonal(lumen.difference(stent_poly)) if stent_poly.area else lumen
    gaps = _gaps(w, lumen, stent_poly, uncovered, c, centre) if np.any(w.excess > c) else []
    depth, reflex, r_stent = _infolding(stent)
    force = None if contact_force_mN is None else float(np.sum(contact_force_mN))
    rule = "gap_exceeds_tolerance" if gaps else "no_gap_beyond_tolerance"
    rule = "no_contact_force" if force is not None and force <= 0.0 else rule
    rule = rule if stent_simple else "stent_self_intersects"
    outside = w.dist[~w.inside] if w.inside is not None else w.dist
    apposed = w.weight[w.excess <= c].sum() if rule != "no_contact_force" else 0.0
    return SealResult(
        sealed=rule == "no_gap_beyond_tolerance",
        rule=rule,
        n_gaps=len(gaps),
        gap_area_mm2=float(sum(g.area_mm2 for g in gaps)),
        max_gap_mm=float(max((g.max_gap_mm for g in gaps), default=0.0)),
        max_excess_mm=float(max((g.max_excess_mm for g in gaps), default=0.0)),
        gaps=tuple(gaps),
        apposition=float(apposed / w.weight.sum()),
        tolerance_margin_mm=c - float(w.excess.max()),
        infolded=(not stent_simple) or depth > infold_depth_fraction * r_stent,
        stent_self_intersects=not stent_simple,
        wall_self_intersects=not wall_simple,
        concavity_depth_mm=depth,
        reflex_turn_deg=reflex,
        stent_area_fraction=float(stent_poly.area / lumen.area),
        lumen_area_mm2=float(lumen.area),
        stent_area_mm2=float(stent_poly.area),
        uncovered_area_mm2=float(uncovered.area),
        max_wall_distance_mm=float(outside.max()) if len(outside) else 0.0,
        contact_tol_mm=c,
        chord_sagitta_mm=sagitta,
        seal_tol_mm=sagitta + c,
        wall_radius_eq_mm=r_wall,
        stent_radius_eq_mm=r_stent,
        n_stent_nodes=len(stent),
        n_wall_nodes=len(wall),
        lumen_centroid_mm=(float(centre[0]), float(centre[1])),
        contact_force_mN=force,
        crown_apposition=_crown_apposition(crown_force_mN, len(stent)),
    )


def _crown_apposition(force: np.ndarray | None, n: int) -> float | None:
    """Fraction of the ring's edges whose two end nodes (crowns) the wall presses on."""
    if force is None:
        return None
    f = np.asarray(force, dtype=float)
    if f.shape != (n,):
        raise InputError(f"crown_force_mN: shape {f.shape}: must be ({n},), one per stent node")
    pressed = f > 0.0
    return float(np.mean(pressed & np.roll(pressed, -1)))


class _WallSamples(NamedTuple):
    """The densified wall of :func:`analyse_seal` and each point's distance to the stent."""

    pts: np.ndarray  # (n, 2) mm
    weight: np.ndarray  # wall length each point stands for, mm
    dist: np.ndarray  # distance to the stent polygon, mm (0 inside it)
    excess: np.ndarray  # distance beyond the fabric allowance, mm
    inside: np.ndarray | None  # inside the stent polygon (None: the stent has no area)


def _wall_samples(
    wall: np.ndarray, stent: np.ndarray, stent_poly: _Polygonal, r_wall: float
) -> _WallSamples:
    """Distances of the (densified) wall to the stent polygon and the fabric allowance."""
    wall_ring = shapely.LinearRing(wall)
    step = min(_WALL_STEP_MM, wall_ring.length / 400.0)
    wpts = np.asarray(shapely.segmentize(wall_ring, step).coords)[:-1]
    seg = np.linalg.norm(np.roll(wpts, -1, axis=0) - wpts, axis=1)
    dist, edge, t, chord = _nearest_on_ring(wpts, stent)
    inside = shapely.contains_xy(stent_poly, wpts[:, 0], wpts[:, 1]) if stent_poly.area else None
    if inside is not None:
        dist = np.where(inside, 0.0, dist)
    excess = dist - _fabric_allowance(t, chord, _edge_arc_radius(stent, r_wall)[edge])
    return _WallSamples(wpts, 0.5 * (seg + np.roll(seg, 1)), dist, excess, inside)


def _gaps(w: _WallSamples, lumen, stent_poly, uncovered, c: float, centre) -> list[Gap]:
    """The leak regions, largest first.

    A region is a part of the lumen beyond the band ``c`` round the stent that holds a wall
    point beyond the tolerance.
    """
    core = _polygonal(lumen.difference(stent_poly.buffer(c, quad_segs=8)))
    # an (n, 2) array gives an (n,) array of Points; the stubs also allow a single Point
    pts = cast("NDArray[np.object_]", shapely.points(w.pts))
    leak_pts = pts[w.excess > c]
    gaps = []
    for comp in _iter_polygons(core):
        # wall points lie on the region boundary; dwithin absorbs the overlay's round-off
        if np.any(shapely.dwithin(comp, leak_pts, 1e-6)):
            region = _polygonal(comp.buffer(c, quad_segs=8).intersection(uncovered))
            idx = np.flatnonzero(shapely.dwithin(comp, pts, 1e-6))
            gaps.append(_gap(w, comp if region.is_empty else region, idx, stent_poly, centre))
    return sorted(gaps, key=lambda g: -g.area_mm2)


def _gap(w: _WallSamples, region, idx: np.ndarray, stent_poly, centre) -> Gap:
    """One leak region with its wall points ``idx``."""
    k = idx[np.argmax(w.dist[idx])]
    wide = w.pts[k]
    extent = _angular_extent_deg(_angle_deg(w.pts[idx] - centre))
    # A gap encircles the stent when the stent sits in one of its holes.
    encircles = (
        any(
            shapely.Polygon(h).contains(stent_poly.representative_point())
            for p in _iter_polygons(region)
            for h in p.interiors
        )
        or extent >= 359.0
    )
    cen = np.asarray(region.centroid.coords[0])
    return Gap(
        area_mm2=float(region.area),
        max_gap_mm=float(w.dist[k]),
        max_excess_mm=float(w.excess[idx].max()),
        centroid_mm=(float(cen[0]), float(cen[1])),
        angle_deg=None if encircles else float(_angle_deg(cen - centre)),
        widest_point_mm=(float(wide[0]), float(wide[1])),
        widest_angle_deg=float(_angle_deg(wide - centre)),
        angular_extent_deg=360.0 if encircles else extent,
        encircles_stent=bool(encircles),
        polygons=_rings_of(region),
    )


def _infolding(stent: np.ndarray) -> tuple[float, float, float]:
    """The infolding measures of a ring: depth inside its hull, reflex turn, radius.

    Depth of the ring inside its convex hull (mm), its reflex turning (degrees) and its
    equivalent radius (perimeter / 2 pi, mm).
    """
    stent_ring = shapely.LinearRing(stent)
    r_stent = stent_ring.length / (2.0 * math.pi)
    hull = shapely.convex_hull(shapely.MultiPoint(stent))
    depth = 0.0
    if isinstance(hull, shapely.Polygon) and hull.area > 0:
        spts = shapely.points(np.asarray(shapely.segmentize(stent_ring, 0.5).coords))
        depth = float(np.max(shapely.distance(hull.exterior, spts)))
    turn = _turning(stent)
    orientation = 1.0 if turn.sum() >= 0 else -1.0
    reflex = float(np.degrees(np.abs(turn[np.sign(turn) == -orientation]).sum()))
    return depth, reflex, r_stent


def fabric_outline_mm(
    wall_xy: np.ndarray, stent_xy: np.ndarray, *, per_edge: int = 16
) -> np.ndarray:
    """The graft fabric outline that :func:`analyse_seal` allows for, mm.

    Over each stent edge, the circular arc of the analysis (same radius rule, same bulge
    :func:`_fabric_allowance`), bulging away from the ring: a wall point within the contact
    tolerance of this outline is apposed, one beyond it is a leak (``docs/sealing.md``). For
    pictures: it shows why a chord sliver between two nodes is not a gap.

    Parameters
    ----------
    wall_xy : (n_wall, 2) array, mm
        Final aorta wall (its equivalent radius bounds the arc radius).
    stent_xy : (n_stent, 2) array, mm
        Final stent ring.
    per_edge : int
        Points per edge (the next node starts the next edge).

    Returns
    -------
    numpy.ndarray
        (n_stent * per_edge, 2) closed polygon without a repeated last point; its first point
        of each edge is the node.

    Raises
    ------
    InputError
        Bad shapes, as :func:`analyse_seal`.
    """
    wall = _as_ring(wall_xy, "wall_xy")
    stent = _as_ring(stent_xy, "stent_xy")
    if isinstance(per_edge, bool) or not isinstance(per_edge, int) or per_edge < 1:
        raise InputError(f"per_edge = {per_edge!r}: must be an integer >= 1")
    lumen, _ = _valid_polygon(wall)
    radius = _edge_arc_radius(stent, _equivalent_radius_mm(lumen))
    d = np.roll(stent, -1, axis=0) - stent
    chord = np.linalg.norm(d, axis=1)
    x, y = stent[:, 0], stent[:, 1]
    ccw = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) >= 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = np.where(chord[:, None] > 0, np.c_[d[:, 1], -d[:, 0]] / chord[:, None], 0.0)
    if not ccw:
        normal = -normal
    t = np.arange(per_edge) / per_edge
    bulge = _fabric_allowance(t[None, :], chord[:, None], radius[:, None])
    pts = stent[:, None, :] + t[None, :, None] * d[:, None, :] + bulge[..., None] * normal[:, None]
    return pts.reshape(-1, 2)


#: Contact on thrombus above this fraction of the wall's circumference is flagged "seal on
#: thrombus". A judgement threshold of this project, half the ">= 50 % of the circumference"
#: thrombus of the Dillavou hostile-neck criteria ([Dillavou]): not from a study of seals.
SEAL_ON_THROMBUS_FRACTION = 0.25


def tissue_contact(
    wall_xy: np.ndarray,
    stent_xy: np.ndarray,
    tissue,
    *,
    behind_xy: np.ndarray | None = None,
    initial_xy: np.ndarray | None = None,
    contact_tol_mm: float | None = None,
) -> dict[str, Any]:
    """Where the stent meets thrombus and calcium, and the seal-on-thrombus flag.

    A wall node is in contact by the rule of :func:`analyse_seal` (its distance to the stent
    polygon, less the fabric allowance over the nearest stent edge, within the contact
    tolerance); it stands for half of each neighbouring wall edge. On thrombus the wall
    ring is the layer's luminal surface, and ``behind_xy`` (the wall behind each node) with
    ``initial_xy`` (the surface at the start) give the layer's compression
    ``|initial - behind| - |node - behind|``.

    Parameters
    ----------
    wall_xy, stent_xy : (n, 2) arrays, mm
        Final wall (luminal surface) and stent contact surface.
    tissue : sequence of str
        Label per wall node (``wall``, ``calcium``, ``thrombus``).
    behind_xy, initial_xy : (n_wall, 2) arrays, optional
        The wall behind each node (:attr:`.engines.model.Ring.behind_xy`) and the wall
        ring at the start; both needed for the compression.
    contact_tol_mm : float, optional
        Contact tolerance, default :data:`DEFAULT_CONTACT_TOL_MM`.

    Returns
    -------
    dict
        JSON-safe: contact lengths (mm) and fractions of the circumference per tissue, the
        thrombus layer's largest compression (mm and fraction of its thickness),
        ``seal_on_thrombus`` and ``flags``.
    """
    wall = _as_ring(wall_xy, "wall_xy")
    stent = _as_ring(stent_xy, "stent_xy")
    labels = np.asarray(list(tissue), dtype=object)
    if len(labels) != len(wall):
        raise InputError(f"tissue: {len(labels)} labels for {len(wall)} wall nodes")
    c = _contact_tol(contact_tol_mm)
    lumen, _ = _valid_polygon(wall)
    dist, edge, t, chord = _nearest_on_ring(wall, stent)
    stent_poly, _ = _valid_polygon(stent)
    if stent_poly.area:
        dist = np.where(shapely.contains_xy(stent_poly, wall[:, 0], wall[:, 1]), 0.0, dist)
    radius = _edge_arc_radius(stent, _equivalent_radius_mm(lumen))[edge]
    apposed = dist - _fabric_allowance(t, chord, radius) <= c
    L = np.linalg.norm(np.roll(wall, -1, axis=0) - wall, axis=1)
    trib = 0.5 * (L + np.roll(L, 1))
    total = float(trib.sum())
    out: dict[str, Any] = {"contact_tol_mm": c, "circumference_mm": total}
    for kind in ("thrombus", "calcium"):
        on = labels == kind
        length = float(trib[on & apposed].sum())
        out[kind] = {
            "nodes": int(on.sum()),
            "wall_length_mm": float(trib[on].sum()),
            "contact_length_mm": length,
            "contact_fraction": length / total,
        }
    flags: list[str] = []
    thr = out["thrombus"]
    if behind_xy is not None and initial_xy is not None and thr["nodes"]:
        on = labels == "thrombus"
        behind = np.asarray(behind_xy, dtype=float)[on]
        t0 = np.linalg.norm(np.asarray(initial_xy, dtype=float)[on] - behind, axis=1)
        t1 = np.linalg.norm(wall[on] - behind, axis=1)
        squeeze = (t0 - t1) / np.maximum(t0, 1e-12)
        thr["max_compression_mm"] = float(np.max(t0 - t1))
        thr["max_compression_fraction"] = float(np.max(squeeze))
        if float(np.max(squeeze)) > 0.9:
            flags.append(
                f"thrombus compressed by {float(np.max(squeeze)):.0%} of its thickness: the "
                "linear layer model is out of its range there (docs/tissue.md)"
            )
    out["seal_on_thrombus_threshold"] = SEAL_ON_THROMBUS_FRACTION
    out["seal_on_thrombus"] = bool(thr["contact_fraction"] > SEAL_ON_THROMBUS_FRACTION)
    if out["seal_on_thrombus"]:
        flags.append(
            f"seal on thrombus: the stent meets thrombus over {thr['contact_length_mm']:.1f} mm, "
            f"{thr['contact_fraction']:.0%} of the circumference (above the "
            f"{SEAL_ON_THROMBUS_FRACTION:.0%} judgement threshold): thrombus is compressible, "
            "a warning, not a reliable seal"
        )
    out["flags"] = flags
    return out
