"""Aorta (96 mm) with an inward blob, 100 mm stent: report figure 5.3, the blob stays in.

Run: ``python scenarios/run_blob.py [--out DIR] [--engine reference|pymunk] [--quick]``.
Writes result.json, final.png and blob.png (initial and final pose side by side).
"""

from __future__ import annotations

import _common as C

from stent_pymunk import load_scene

WHAT = "Aorta (96 mm) with an inward blob, 100 mm stent: report figure 5.3, the blob stays in."


def main(argv=None) -> int:
    return C.run_single("blob", load_scene("blob"), WHAT, argv)


if __name__ == "__main__":
    raise SystemExit(C.cli(main))
