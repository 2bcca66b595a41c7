"""The report's pre-shaped pairs (5.1.1): a triangle in a triangle, a box in a box.

Run: ``python scenarios/run_preshaped_pairs.py [--out DIR] [--engine ...] [--quick]``.
Writes triangle/ and rectangle/ (result.json, final.png each) and preshaped_pairs.png:
initial and final pose of both pairs (2 x 2 panels).
"""

from __future__ import annotations

import _common as C

from stent_pymunk import load_scene

NAME = "preshaped_pairs"
WHAT = "Pre-shaped pairs of report 5.1.1: triangular and rectangular stent and aorta."
PAIRS = ("triangle", "rectangle")


def main(argv=None) -> int:
    args = C.parse_args(NAME, WHAT, argv)
    C.start(args, WHAT)
    written, cases = [], []
    for pair in PAIRS:
        result = C.run(C.prepare(load_scene(pair), args), args)
        written += C.save_result(result, args.out / pair).values()
        cases += [C.initial_case(result), C.case(result, f"{C.label(result)}: final")]
    png = C.write_panels(args.out / f"{NAME}.png", cases, ncols=2)
    written.append(png)
    published = C.publish(png, args)
    if published:
        written.append(published)
    return C.finish(args, written)


if __name__ == "__main__":
    raise SystemExit(C.cli(main))
