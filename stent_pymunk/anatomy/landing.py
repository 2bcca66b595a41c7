"""The landing zone: top and bottom stent planes, their distance, and the seal-zone slices."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from stent_pymunk.anatomy.frames import Plane, _check_s, _check_step
from stent_pymunk.anatomy.mesh_io import Centerline, SurfaceMesh
from stent_pymunk.anatomy.sections import (
    Section,
    SectionTissue,
    section_at,
    section_tissue,
    sections_at,
    tissue_extent_deg,
)
from stent_pymunk.errors import InputError

__all__ = [
    "TISSUE_ZONE_MM",
    "LandingZone",
    "SealZone",
    "distance_along_centerline",
    "landing_zone",
    "seal_zone",
    "zone_tissue",
]


def distance_along_centerline(a, b, landmarks: Mapping[str, float] | None = None) -> float:
    """Distance between two planes along the centerline (arc-length difference), mm.

    ``a``, ``b``: planes/sections carrying ``s_mm``, arc lengths in mm, or landmark names.
    ``landmarks``: needed when ``a`` or ``b`` is a name.

    Returns float: ``|s_b - s_a|``.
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

    ``proximal``, ``distal``: sections at the top and bottom of the stent. ``length_mm``:
    arc-length distance between the two planes along the centerline.
    """

    proximal: Section
    distal: Section
    length_mm: float

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        d = {"proximal": self.proximal.to_dict(), "distal": self.distal.to_dict()}
        return d | {"length_mm": self.length_mm}


def landing_zone(
    mesh: SurfaceMesh,
    centerline: Centerline,
    proximal_s_mm: float,
    distal_s_mm: float,
    *,
    tangent_window_mm: float = 1.0,
) -> LandingZone:
    """Sections at the top and bottom of the stent and their arc-length distance.

    Arc lengths in mm along ``centerline``; ``tangent_window_mm`` as in :func:`plane_at`.
    """
    marks = {"proximal": proximal_s_mm, "distal": distal_s_mm}
    secs = sections_at(mesh, centerline, marks, tangent_window_mm=tangent_window_mm)
    top, bottom = secs["proximal"], secs["distal"]
    return LandingZone(top, bottom, distance_along_centerline(top, bottom))


@dataclass(frozen=True, eq=False)
class SealZone:
    """Sections every ``step_mm`` from the proximal plane through the landing zone.

    The geometry of the seal zone along the neck (issue 12, item 4): each slice is a
    cross-section polygon in its own plane frame, ready to be simulated with the same device;
    this record holds the geometry only.

    ``proximal_s_mm``, ``distal_s_mm``: arc lengths of the first and last slice, mm. ``step_mm``:
    spacing of the slices along the centerline, mm (the last one may be closer). ``sections``: the
    slices, proximal first.
    """

    proximal_s_mm: float
    distal_s_mm: float
    step_mm: float
    sections: tuple[Section, ...]

    @property
    def s_mm(self) -> np.ndarray:
        """Arc lengths of the slices, ``(n,)``, mm."""
        return np.array([sec.s_mm for sec in self.sections], dtype=float)

    @property
    def polygons_mm(self) -> tuple[np.ndarray, ...]:
        """The slice polygons, each ``(k, 2)`` counter-clockwise, mm, plane frame."""
        return tuple(sec.polygon_mm for sec in self.sections)

    @property
    def length_mm(self) -> float:
        """Arc length covered, ``distal_s_mm - proximal_s_mm``."""
        return self.distal_s_mm - self.proximal_s_mm

    def to_dict(self, *, include_polygons: bool = False) -> dict:
        """JSON-ready dict (the polygons only if asked)."""
        return {
            "proximal_s_mm": self.proximal_s_mm,
            "distal_s_mm": self.distal_s_mm,
            "step_mm": self.step_mm,
            "slices": [s.to_dict(include_polygon=include_polygons) for s in self.sections],
        }


def seal_zone(
    mesh: SurfaceMesh,
    centerline: Centerline,
    proximal_s_mm: float,
    distal_s_mm: float,
    *,
    step_mm: float = 2.0,
    tangent_window_mm: float = 1.0,
) -> SealZone:
    """Slices normal to the centerline every ``step_mm`` from the proximal to the distal plane.

    ``mesh``: lumen surface, mm. ``centerline``: its centerline (distal = increasing arc length).
    ``proximal_s_mm``, ``distal_s_mm``: arc lengths of the top and bottom of the landing zone, mm;
    ``distal > proximal``. ``step_mm``: spacing, mm (> 0, default 2). The distal plane is always a
    slice. ``tangent_window_mm``: see :func:`~stent_pymunk.anatomy.plane_at`.

    Raises InputError: if ``step_mm`` is not > 0, a plane lies off the centerline, ``distal_s_mm``
    is not greater than ``proximal_s_mm``, or a slice cannot be cut (the message gives its arc
    length): a seal zone with a missing slice cannot be assessed.
    """
    step = _check_step(step_mm)
    s0 = _check_s(centerline, proximal_s_mm, "proximal_s_mm")
    s1 = _check_s(centerline, distal_s_mm, "distal_s_mm")
    if s1 <= s0:
        raise InputError(f"distal_s_mm = {s1:.6g}: must be greater than proximal_s_mm = {s0:.6g}")
    n = int(math.floor((s1 - s0) / step + 1e-9))
    ss = [s0 + k * step for k in range(n + 1)]
    if s1 - ss[-1] > 1e-9:
        ss.append(s1)
    secs = []
    for k, s in enumerate(ss):
        try:
            secs.append(
                section_at(
                    mesh, centerline, s, name=f"slice {k}", tangent_window_mm=tangent_window_mm
                )
            )
        except InputError as exc:
            raise InputError(f"seal zone slice {k} at s_mm = {s:.6g}: {exc}") from None
    return SealZone(s0, s1, step, tuple(secs))


#: Length below the proximal plane whose slices give the lights' thrombus and calcium extents
#: when no seal zone is simulated, mm: the 15 mm of a standard neck [D, judgement].
TISSUE_ZONE_MM = 15.0


def zone_tissue(path, kinds: Mapping, mesh, centerline, s0: float, s1: float, step_mm=2.0):
    """The wall tissue of the slices every ``step_mm`` from ``s0`` to ``s1`` of a label map.

    ``kinds`` maps ``"thrombus"``/``"calcium"`` to a segment (name or label value) of ``path``.
    Returns the record of ``selection.json`` (each slice's extents, degrees), the
    ``PatientAnatomy`` fields (``thrombus_pct``, ``calcium_deg``: the largest extent) and
    ``tissue(section) -> SectionTissue``.
    """
    from stent_pymunk.anatomy.label_map import read_segments

    masks = dict(zip(kinds, read_segments(path, list(kinds.values())), strict=True))

    def tissue(sec: Section) -> SectionTissue:
        return section_tissue(sec, masks.get("thrombus"), masks.get("calcium"))

    slices: list[dict] = []
    for sec in seal_zone(mesh, centerline, s0, s1, step_mm=step_mm).sections:
        t = tissue(sec)
        ext = {f"{k}_deg": tissue_extent_deg(t.polygon_mm, t.labels, k) for k in kinds}
        slices.append({"s_mm": sec.s_mm, **ext})
        slices[-1]["thrombus_max_mm"] = float(t.thickness_mm.max())
    deg: dict[str, float] = {k: max(sl[f"{k}_deg"] for sl in slices) for k in kinds}
    fields = {"thrombus_pct": deg["thrombus"] / 3.6} if "thrombus" in deg else {}
    fields |= {"calcium_deg": deg["calcium"]} if "calcium" in deg else {}
    note = "the largest extent of the slices fills the lights (docs/tissue.md)"
    return {"segments": dict(kinds), "slices": slices, "note": note}, fields, tissue
