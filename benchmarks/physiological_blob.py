"""The blob scene in physiological mode (elderly aorta Ep, the report's stent law).

Prints status, steps, wall time and the sealing verdict for a 100 mm and a 110 mm stent.

    python benchmarks/physiological_blob.py [--engine reference|pymunk]
"""

from __future__ import annotations

import argparse
import time

from stent_pymunk.scenario import load_scene, scene_from_dict
from stent_pymunk.simulation import simulate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--engine", default="reference")
    args = ap.parse_args()
    d = load_scene("blob").to_dict()
    d["params"].update(
        aorta_ep_preset="elderly",
        stent_law="report",
        b_linear_stent_Ns_per_m=20.0,
        b_linear_aorta_Ns_per_m=20.0,
        tissue="none",
    )
    d["stent"]["crimped_diameter_mm"] = 12.0
    d["simulation"].update(engine=args.engine, quality="fast", t_max_s=10.0)
    for c in (100.0, 110.0):
        d["stent"]["circumference_mm"] = c
        t = time.perf_counter()
        r = simulate(scene_from_dict(d))
        print(
            f"stent {c:g} mm: {r.raw.status}, {r.raw.steps} steps, "
            f"{time.perf_counter() - t:.1f} s wall, sealed={r.seal.sealed}, "
            f"gap {r.seal.gap_area_mm2:.2f} mm^2, fit={r.fit()}",
            flush=True,
        )


if __name__ == "__main__":
    main()
