"""Mesh convergence of the final pose: stent node counts 10 -> 20 -> 40 (-> 80 with --full).

Round aorta of 96 mm (80 wall nodes), 100 mm stent crimped to 20 mm, quality 'fast'.
Writes benchmarks/out/mesh_convergence.csv and .md with the versions it ran on.

    python benchmarks/mesh_convergence.py [--engine reference|pymunk] [--full]
"""

from __future__ import annotations

import argparse
import csv
import math
import platform
import time
from pathlib import Path

import numpy as np

from stent_pymunk import geometry as geo
from stent_pymunk.scenario import load_scene, scene_from_dict
from stent_pymunk.simulation import _versions, simulate

OUT = Path(__file__).resolve().parent / "out"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--engine", default="reference")
    ap.add_argument("--full", action="store_true", help="include 80 stent nodes (slow)")
    args = ap.parse_args()
    base = load_scene("round").to_dict()
    rows = []
    for n in (10, 20, 40, 80) if args.full else (10, 20, 40):
        d = {
            **base,
            "aorta": {**base["aorta"], "n_nodes": 80},
            "stent": {**base["stent"], "n_nodes": n, "crimped_diameter_mm": 20.0},
            "simulation": {**base["simulation"], "quality": "fast", "engine": args.engine},
        }
        t = time.perf_counter()
        r = simulate(scene_from_dict(d))
        wall = time.perf_counter() - t
        radius = float(np.hypot(*(r.stent_xy - r.stent_xy.mean(0)).T).mean())
        req = math.sqrt(abs(geo.signed_area(r.stent_xy)) / math.pi)
        rows.append(
            {
                "n_stent": n,
                "status": r.raw.status,
                "steps": r.raw.steps,
                "wall_time_s": round(wall, 2),
                "mean_node_radius_mm": round(radius, 4),
                "area_equiv_radius_mm": round(req, 4),
                "sealed": r.seal.sealed,
            }
        )
        print(rows[-1], flush=True)
    OUT.mkdir(exist_ok=True)
    with open(OUT / "mesh_convergence.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    v = _versions()
    lines = [
        f"# Mesh convergence ({args.engine} engine)",
        "",
        f"versions: {v}; machine: {platform.machine()} {platform.processor() or ''}",
        "",
        "| " + " | ".join(rows[0]) + " |",
        "|" + "---|" * len(rows[0]),
    ]
    lines += ["| " + " | ".join(str(x) for x in r.values()) + " |" for r in rows]
    (OUT / "mesh_convergence.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
