"""Write the example landing-zone sections shipped in ``examples/`` (run from the repo root).

``python examples/make_examples.py`` rewrites, byte for byte:

- ``neck_round22.csv``: a round neck, 22 mm diameter, 64 points;
- ``neck_ellipse26x22.csv``: an elliptical neck, axes 26 mm and 22 mm, 64 points;
- ``aaa_neck45.vtp`` and ``aaa_neck45_cl.vtp``: a generated abdominal aorta (lumen surface and
  its centerline, :func:`stent_pymunk.anatomy.synthetic.aaa_neck`): 22 mm neck, 25 mm long,
  45 deg infrarenal angle, 50 mm sac; the neck starts at arc length 30 mm;
- ``tube24.stl``: a straight open tube, 24 mm diameter, 80 mm long (vertices jittered by
  0.02 mm: a perfectly regular cylinder is a degenerate input for VMTK's Delaunay step), for
  ``stent-pymunk centerline``.

The section files have the header ``x_mm,y_mm`` (the section format of ``docs/input.md``), one
vertex a line, counter-clockwise, in mm. Everything here is synthetic, not patient data.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def ellipse(a_mm: float, b_mm: float, n: int = 64) -> str:
    """CSV text of an ellipse with semi-axes ``a_mm`` (x) and ``b_mm`` (y), ``n`` vertices."""
    lines = ["x_mm,y_mm"]
    for k in range(n):
        t = 2.0 * math.pi * k / n
        lines.append(f"{a_mm * math.cos(t):.6f},{b_mm * math.sin(t):.6f}")
    return "\n".join(lines) + "\n"


def main() -> None:
    """Write the example files next to this script."""
    sys.path.insert(0, str(HERE.parent))  # run as a script from a checkout
    from stent_pymunk.anatomy.mesh_io import SurfaceMesh, write_centerline, write_surface
    from stent_pymunk.anatomy.synthetic import aaa_neck, straight_tube

    (HERE / "neck_round22.csv").write_text(ellipse(11.0, 11.0))
    (HERE / "neck_ellipse26x22.csv").write_text(ellipse(13.0, 11.0))
    neck = aaa_neck(11.0, 25.0, infrarenal_angle_deg=45.0, ring_step_mm=1.0, n_around=48)
    write_surface(HERE / "aaa_neck45.vtp", neck.mesh)
    write_centerline(HERE / "aaa_neck45_cl.vtp", neck.centerline)
    t = straight_tube(12.0, 80.0, n_around=48, n_along=40)
    rng = np.random.default_rng(1)
    jittered = SurfaceMesh(t.points + rng.normal(0.0, 0.02, t.points.shape), t.triangles)
    write_surface(HERE / "tube24.stl", jittered)


if __name__ == "__main__":
    main()
