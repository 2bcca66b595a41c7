"""The landing zone: the top and bottom stent planes and the distance between them."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from stent_pymunk.anatomy.frames import Plane
from stent_pymunk.anatomy.mesh_io import Centerline, SurfaceMesh
from stent_pymunk.anatomy.sections import Section, sections_at
from stent_pymunk.errors import InputError

__all__ = ["LandingZone", "distance_along_centerline", "landing_zone"]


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
