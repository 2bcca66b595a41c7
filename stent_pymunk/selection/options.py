"""The choices of ``select`` (engines, qualities, neck measures), importable without numpy."""

from __future__ import annotations

__all__ = ["ENGINES", "QUALITIES", "NECK_MEASURES"]

#: Engines ``select`` can use ("none": no simulation, lights only).
ENGINES: tuple[str, ...] = ("pymunk", "reference", "none")
#: Run qualities (time-step fraction of the runs).
QUALITIES: tuple[str, ...] = ("fast", "balanced", "accurate")
#: Which section diameter is the neck diameter -> SectionMetrics attribute.
NECK_MEASURES: dict[str, str] = {
    "area": "diameter_area_eq_mm",
    "perimeter": "diameter_perimeter_eq_mm",
    "caliper_min": "caliper_min_mm",
    "caliper_max": "caliper_max_mm",
}
