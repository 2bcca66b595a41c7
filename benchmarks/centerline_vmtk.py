"""VMTK centerline of the shared thoracic aorta: run time and sections against the shipped one.

Reads ../shared/data/saitta-thoracic-aorta (never copied into the repo); exits with a
message where it or vmtk is absent. Computes the centerline from the ascending inlet to the
descending outlet (as the shipped ``parentCenterline.vtp`` runs), then cuts both at the same
places and prints D_area of each, with the machine and versions.

    python benchmarks/centerline_vmtk.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _bench import provenance

from stent_pymunk.anatomy import read_centerline, read_surface, section_at
from stent_pymunk.centerline import compute_centerlines, vmtk_available

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "saitta-thoracic-aorta"


def main() -> None:
    if not DATA.is_dir() or not vmtk_available():
        print(f"real data folder ({DATA}) or vmtk absent; nothing to measure")
        return
    mesh = read_surface(DATA / "aorta.vtp")
    ref = read_centerline(DATA / "parentCenterline.vtp")
    t = time.perf_counter()
    (cl,) = compute_centerlines(mesh, source_point=ref.points[0], target_points=[ref.points[-1]])
    wall = time.perf_counter() - t
    print(f"vmtkCenterlines, one branch: {wall:.1f} s wall, {cl.length_mm:.1f} mm")
    print("| s shipped (mm) | s VMTK (mm) | D_area shipped (mm) | D_area VMTK (mm) | difference |")
    print("|---|---|---|---|---|")
    for s_ref in (0.0, 20.0, 40.0, 80.0, 140.0, 180.0, 260.0, 360.0):
        p = np.array([np.interp(s_ref, ref.arc_length_mm, ref.points[:, k]) for k in range(3)])
        i = int(np.argmin(np.linalg.norm(cl.points - p, axis=1)))
        s = float(cl.arc_length_mm[i])
        d_ref = section_at(mesh, ref, s_ref).metrics.diameter_area_eq_mm
        d = section_at(mesh, cl, s).metrics.diameter_area_eq_mm
        print(f"| {s_ref:.0f} | {s:.1f} | {d_ref:.2f} | {d:.2f} | {d - d_ref:+.2f} |")
    print(provenance())


if __name__ == "__main__":
    main()
