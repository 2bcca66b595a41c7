"""Cross-sections as validated closed polygons in millimetres."""

from .points_io import read_points, write_points
from .polygon import (
    as_ring,
    centroid,
    edge_lengths,
    nearest_on_ring,
    orient_ccw,
    perimeter,
    points_inside,
    resample_closed,
    signed_area,
    turning_angles,
    validate_polygon,
)
from .shapes import SHAPES, blob, egg, ellipse, make, rectangle, round_section, triangle

__all__ = [
    "SHAPES",
    "as_ring",
    "blob",
    "centroid",
    "edge_lengths",
    "egg",
    "ellipse",
    "make",
    "nearest_on_ring",
    "orient_ccw",
    "perimeter",
    "points_inside",
    "read_points",
    "rectangle",
    "resample_closed",
    "round_section",
    "signed_area",
    "triangle",
    "turning_angles",
    "validate_polygon",
    "write_points",
]
