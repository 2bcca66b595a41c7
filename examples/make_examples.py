"""Write the example landing-zone sections shipped in ``examples/`` (run from the repo root).

``python examples/make_examples.py`` rewrites, byte for byte:

- ``neck_round22.csv``: a round neck, 22 mm diameter, 64 points;
- ``neck_ellipse26x22.csv``: an elliptical neck, axes 26 mm and 22 mm, 64 points.

Each file has the header ``x_mm,y_mm`` (the section format of ``docs/input.md``), one vertex a
line, counter-clockwise, in mm. They are synthetic shapes, not patient data.
"""

from __future__ import annotations

import math
from pathlib import Path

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
    (HERE / "neck_round22.csv").write_text(ellipse(11.0, 11.0))
    (HERE / "neck_ellipse26x22.csv").write_text(ellipse(13.0, 11.0))


if __name__ == "__main__":
    main()
