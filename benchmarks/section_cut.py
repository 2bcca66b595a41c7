"""Time of one plane cut of the real thoracic aorta mesh (about 104k triangles).

Reads ../shared/data/saitta-thoracic-aorta (never copied into the repo); exits with a
message where it is absent. Prints the best of 20 cuts at several arc lengths.

    python benchmarks/section_cut.py
"""

from __future__ import annotations

import time
from pathlib import Path

from stent_pymunk.anatomy import cut_section, plane_at, read_centerline, read_surface

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "saitta-thoracic-aorta"


def main() -> None:
    if not DATA.is_dir():
        print(f"real data folder absent: {DATA}; nothing to time")
        return
    t = time.perf_counter()
    mesh = read_surface(DATA / "aorta.vtp")
    cl = read_centerline(DATA / "parentCenterline.vtp")
    print(f"read mesh + centerline: {time.perf_counter() - t:.3f} s, {len(mesh.triangles)} tri")
    for s in (40.0, 180.0, 260.0, 360.0):
        plane = plane_at(cl, s)
        best = float("inf")
        for _ in range(20):
            t = time.perf_counter()
            cut_section(mesh, plane)
            best = min(best, time.perf_counter() - t)
        print(f"cut at s = {s:5.1f} mm: best of 20 {best * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
