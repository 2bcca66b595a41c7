"""3D anatomy: read vessel surfaces and centerlines, cut cross-sections, measure them.

Modules: :mod:`~stent_pymunk.anatomy.mesh_io` (records and readers),
:mod:`~stent_pymunk.anatomy.frames` (planes normal to the centerline),
:mod:`~stent_pymunk.anatomy.sections` (mesh cuts), :mod:`~stent_pymunk.anatomy.metrics`
(section size), :mod:`~stent_pymunk.anatomy.landing` (landing zone),
:mod:`~stent_pymunk.anatomy.morphology` (neck morphology),
:mod:`~stent_pymunk.anatomy.synthetic` (generated test meshes).

Plotting lives in :mod:`stent_pymunk.anatomy.plots` (imports matplotlib lazily) and is not
re-exported here.
"""

from stent_pymunk.anatomy.frames import Plane, centerline_tangents, make_plane, plane_at
from stent_pymunk.anatomy.landing import (
    LandingZone,
    SealZone,
    distance_along_centerline,
    landing_zone,
    seal_zone,
)
from stent_pymunk.anatomy.mesh_io import (
    Centerline,
    PolyData,
    SurfaceMesh,
    read_centerline,
    read_centerline_csv,
    read_stl,
    read_surface,
    read_vtp,
    write_stl,
    write_vtp,
)
from stent_pymunk.anatomy.metrics import SectionMetrics, section_metrics
from stent_pymunk.anatomy.morphology import NeckMorphology, NeckSectionRow, neck_morphology
from stent_pymunk.anatomy.sections import (
    Section,
    cut_loops,
    cut_section,
    section_at,
    section_from_points,
    sections_at,
)
from stent_pymunk.geometry.calipers import caliper_diameters, convex_hull

__all__ = [
    "Centerline",
    "PolyData",
    "SurfaceMesh",
    "read_centerline",
    "read_centerline_csv",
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
    "centerline_tangents",
    "convex_hull",
    "cut_loops",
    "cut_section",
    "distance_along_centerline",
    "landing_zone",
    "SealZone",
    "seal_zone",
    "make_plane",
    "NeckMorphology",
    "NeckSectionRow",
    "neck_morphology",
    "plane_at",
    "section_at",
    "section_from_points",
    "section_metrics",
    "sections_at",
]
