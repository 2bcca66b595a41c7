"""A hand-drawn aorta (report 5.1.2, "manual aorta") read from a points file.

The wall is ``scenarios/hand_drawn_aorta.csv`` (header ``x_mm,y_mm``, 25 points drawn by
hand, an irregular section of about 95 mm perimeter with a flattened, dented side),
resampled to 40 wall nodes; the stent is the default 100 mm ring of 10 nodes.

Run: ``python scenarios/run_hand_drawn.py [--out DIR] [--engine ...] [--quick]``.
Writes result.json, final.png and hand_drawn.png (initial and final pose side by side).
"""

from __future__ import annotations

import _common as C

from stent_pymunk import geometry, scene_from_dict

NAME = "hand_drawn"
POINTS_FILE = C.SCENARIOS_DIR / "hand_drawn_aorta.csv"
WHAT = "Hand-drawn aorta (report 5.1.2) from hand_drawn_aorta.csv, 100 mm stent."


def hand_drawn_scene():
    """The scene: aorta shape 'points' read from the CSV next to this script."""
    wall = geometry.read_points(POINTS_FILE)
    return scene_from_dict(
        {
            "name": NAME,
            "description": f"Hand-drawn aorta ({len(wall)} points, perimeter "
            f"{geometry.perimeter(wall):.1f} mm) with a 100 mm stent (report 5.1.2).",
            "aorta": {
                "shape": "points",
                "points_file": POINTS_FILE.name,
                "n_nodes": 40,
                "resample": True,
            },
            "stent": {"circumference_mm": 100.0, "n_nodes": 10},
        },
        base_dir=C.SCENARIOS_DIR,
    )


def main(argv=None) -> int:
    return C.run_single(NAME, hand_drawn_scene(), WHAT, argv)


if __name__ == "__main__":
    raise SystemExit(C.cli(main))
