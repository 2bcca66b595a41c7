"""3D anatomy: read vessel surfaces and centerlines, cut cross-sections, measure them.

Plotting lives in :mod:`stent_pymunk.anatomy.plots` (imports matplotlib lazily) and is not
re-exported here.
"""

from stent_pymunk.anatomy.mesh_io import (
    Centerline,
    PolyData,
    SurfaceMesh,
    read_centerline,
    read_centerline_csv,
    read_section_points,
    read_stl,
    read_surface,
    read_vtp,
    write_stl,
    write_vtp,
)
from stent_pymunk.anatomy.sections import (
    LandingZone,
    Plane,
    Section,
    SectionMetrics,
    caliper_diameters,
    convex_hull,
    cut_loops,
    cut_section,
    distance_along_centerline,
    landing_zone,
    make_plane,
    plane_at,
    section_at,
    section_from_points,
    section_metrics,
    sections_at,
)

__all__ = [
    "Centerline",
    "PolyData",
    "SurfaceMesh",
    "read_centerline",
    "read_centerline_csv",
    "read_section_points",
    "read_stl",
    "read_surface",
    "read_vtp",
    "write_stl",
    "write_vtp",
    "LandingZone",
    "Plane",
    "Section",
    "SectionMetrics",
    "caliper_diameters",
    "convex_hull",
    "cut_loops",
    "cut_section",
    "distance_along_centerline",
    "landing_zone",
    "make_plane",
    "plane_at",
    "section_at",
    "section_from_points",
    "section_metrics",
    "sections_at",
]
