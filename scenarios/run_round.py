"""Round aorta (96 mm), 100 mm stent: the report's symmetric pre-shaped aorta (5.1.1).

Run: ``python scenarios/run_round.py [--out DIR] [--engine reference|pymunk] [--quick]``.
Writes result.json, final.png and round.png (initial and final pose side by side).
"""

from __future__ import annotations

import _common as C

from stent_pymunk import load_scene

WHAT = "Round aorta (96 mm), 100 mm stent: the report's symmetric pre-shaped aorta (5.1.1)."


def main(argv=None) -> int:
    return C.run_single("round", load_scene("round"), WHAT, argv)


if __name__ == "__main__":
    raise SystemExit(C.cli(main))
