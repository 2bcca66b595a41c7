"""Read and write hand-made cross-sections (report section 5.1.2) as points files."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .._input import check_columns, parse_json, read_text
from ..errors import InputError
from .polygon import FloatArray, validate_polygon

__all__ = ["read_points", "write_points"]


def read_points(path: str | Path) -> FloatArray:
    """Read a closed polygon from a CSV (header ``x_mm,y_mm``) or JSON file.

    JSON may be ``{"x_mm": [...], "y_mm": [...]}``, ``{"points_mm": [[x, y], ...]}`` or a
    bare list of ``[x, y]`` pairs. The polygon is validated (finite, >= 3 nodes, simple).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"points_file = {str(path)!r}: no such file")
    text = read_text(p, "points_file", encoding="utf-8-sig")
    xy: ArrayLike
    if p.suffix.lower() == ".json":
        data = parse_json(text, f"points_file {p.name}")
        if isinstance(data, dict) and "x_mm" in data and "y_mm" in data:
            xy = np.column_stack([data["x_mm"], data["y_mm"]])
        elif isinstance(data, dict) and "points_mm" in data:
            xy = data["points_mm"]
        elif isinstance(data, list):
            xy = data
        else:
            raise InputError(
                f"points_file {p.name}: JSON must hold x_mm and y_mm lists, points_mm, or a list"
            )
    else:
        rows = list(csv.reader(text.splitlines()))
        rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
        if not rows or [c.strip() for c in rows[0][:2]] != ["x_mm", "y_mm"]:
            raise InputError(f"points_file {p.name}: the first line must be the header x_mm,y_mm")
        check_columns([c.strip() for c in rows[0]], ("x_mm", "y_mm"), f"points_file {p.name}")
        pairs: list[list[float]] = []
        for lineno, r in enumerate(rows[1:], start=2):
            try:
                if len(r) != 2:
                    raise ValueError
                pairs.append([float(r[0]), float(r[1])])
            except (ValueError, IndexError):
                raise InputError(
                    f"points_file {p.name}: row {lineno} ({','.join(r)!r}) is not two numbers"
                ) from None
        xy = pairs
    return validate_polygon(xy, f"points_file {p.name}")


def write_points(path: str | Path, xy) -> Path:
    """Write a polygon as CSV (``x_mm,y_mm``) or, for a ``.json`` path, as JSON."""
    p = Path(path)
    a = np.asarray(xy, dtype=float)
    if p.suffix.lower() == ".json":
        p.write_text(json.dumps({"x_mm": a[:, 0].tolist(), "y_mm": a[:, 1].tolist()}))
    else:
        lines = ["x_mm,y_mm"] + [f"{x!r},{y!r}" for x, y in a.tolist()]
        p.write_text("\n".join(lines) + "\n")
    return p
