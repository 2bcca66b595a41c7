"""Time the refusal of a self-crossing polygon near the node limit (issue 28, defect 7).

A bowtie (a figure of eight) of ``MAX_POLYGON_NODES - 1,000`` nodes goes through
:func:`stent_pymunk.geometry.validate_polygon`, which must refuse it with the crossing edges
named. The crossing search is an STR tree of the edges (O(n log n)); it was a quadratic loop
that took 57 s and more. Run from the repository root::

    python benchmarks/polygon_check.py
"""

from __future__ import annotations

import time

import numpy as np

from stent_pymunk.errors import InputError
from stent_pymunk.geometry import validate_polygon
from stent_pymunk.limits import MAX_POLYGON_NODES


def bowtie(n: int, r: float = 12.0) -> np.ndarray:
    """A figure of eight of ``n`` nodes: one crossing, at the centre."""
    t = 2 * np.pi * (np.arange(n) + 0.5) / n  # no node at the crossing
    return np.stack([r * np.sin(t), r * np.sin(t) * np.cos(t)], axis=1)


def main() -> None:
    n = MAX_POLYGON_NODES - 1_000
    xy = bowtie(n)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        try:
            validate_polygon(xy, "bowtie")
        except InputError as exc:
            msg = str(exc)
        else:
            raise SystemExit("the bowtie was accepted")
        best = min(best, time.perf_counter() - t0)
    print(f"{n} nodes: refused in {best:.3f} s (best of 3): {msg}")


if __name__ == "__main__":
    main()
