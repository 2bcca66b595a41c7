"""Report figures 5.3-5.4: one blob aorta (96 mm), stents of several circumferences.

The static circumference criterion (report 3.2: stent circumference > aorta
circumference) says "fits" for every stent larger than the aorta. The dynamic simulation
disagrees for the small ones: the 100 mm stent (figure 5.3) cannot push the blob out and
leaves gaps; only a much larger stent (figure 5.4) seals.

Run: ``python scenarios/compare_stent_sizes.py [--out DIR] [--engine ...] [--quick]
[--sizes 100 140]``. Writes sizes.png (final poses side by side), sizes.md and sizes.csv
(the sealing numbers, one row per stent) and one folder per stent with result.json.
``--quick`` runs only 100 and 140 mm unless ``--sizes`` is given.
"""

from __future__ import annotations

import csv
import math
import sys

import _common as C

from stent_pymunk import geometry, load_scene

NAME = "compare_stent_sizes"
WHAT = "Blob aorta (96 mm) with stents of several circumferences (report figures 5.3-5.4)."
SIZES_MM = (96.0, 100.0, 110.0, 120.0, 130.0, 140.0)
QUICK_SIZES_MM = (100.0, 140.0)
COLUMNS = (
    "circumference_mm",
    "oversize_pct",
    "status",
    "sealed",
    "n_gaps",
    "gap_area_mm2",
    "max_gap_mm",
    "apposition",
    "infolded",
    "risk",
    "static_circumference",
)


def row(result) -> dict:
    """The table row of one run."""
    seal, static = result.seal, result.static
    aorta_c = geometry.perimeter(result.model.aorta.init_xy)
    stent_c = result.scene.stent.circumference_mm
    return {
        "circumference_mm": f"{stent_c:g}",
        # diameter oversize from the circumferences, as the simulation's risk score uses it
        "oversize_pct": f"{100.0 * (stent_c / aorta_c - 1.0):.1f}",
        "status": result.raw.status,
        "sealed": "yes" if seal.sealed else "no",
        "n_gaps": str(seal.n_gaps),
        "gap_area_mm2": f"{seal.gap_area_mm2:.2f}",
        "max_gap_mm": f"{seal.max_gap_mm:.2f}",
        "apposition": f"{seal.apposition:.3f}",
        "infolded": "yes" if seal.infolded else "no",
        "risk": f"{result.risk.value:.3f}",
        "static_circumference": "fits" if static.circumference.fits else "does not fit",
    }


def write_csv(path, rows) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)


def write_md(path, rows, *, aorta_c: float, engine: str, quick: bool) -> None:
    lines = [
        "# Blob aorta: stent size against sealing (report figures 5.3-5.4)",
        "",
        f"Aorta: built-in scene `blob`, wall perimeter {aorta_c:.1f} mm (diameter "
        f"{aorta_c / math.pi:.1f} mm) with an inward blob of 5 mm; stent rings of 10 nodes; "
        f"{engine} engine{', quick runs (--quick)' if quick else ''}.",
        "`oversize_pct` is the diameter oversize `C_stent / C_aorta - 1`; "
        "`static_circumference` is the static criterion of report 3.2 "
        "(stent circumference > aorta circumference).",
        "",
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "|".join("---" for _ in COLUMNS) + "|",
    ]
    lines += ["| " + " | ".join(r[c] for c in COLUMNS) + " |" for r in rows]
    fits_not_sealed = [
        r["circumference_mm"]
        for r in rows
        if r["static_circumference"] == "fits" and r["sealed"] == "no"
    ]
    lines.append("")
    if fits_not_sealed:
        lines.append(
            "The static circumference criterion says *fits* but the simulation leaves a gap "
            f"for: {', '.join(s + ' mm' for s in fits_not_sealed)}."
        )
    else:
        lines.append("The static criterion and the simulation agree for every stent here.")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _add_sizes(parser) -> None:
    parser.add_argument(
        "--sizes",
        type=float,
        nargs="+",
        metavar="MM",
        help="stent circumferences, mm (default: "
        f"{' '.join(f'{s:g}' for s in SIZES_MM)}; with --quick: "
        f"{' '.join(f'{s:g}' for s in QUICK_SIZES_MM)})",
    )


def main(argv=None) -> int:
    args = C.parse_args(NAME, WHAT, argv, _add_sizes)
    sizes = args.sizes or (QUICK_SIZES_MM if args.quick else SIZES_MM)
    if any(s <= 0 for s in sizes):
        print(f"--sizes: circumferences must be > 0 mm, got {sizes}", file=sys.stderr)
        return 2
    C.start(args, WHAT)
    base = C.prepare(load_scene("blob"), args)
    results = [C.run(C.with_stent(base, c), args) for c in sizes]
    written = []
    for r in results:
        written += C.save_result(
            r, args.out / f"stent_{r.scene.stent.circumference_mm:g}mm"
        ).values()
    rows = [row(r) for r in results]
    aorta_c = geometry.perimeter(results[0].model.aorta.init_xy)
    csv_path, md_path = args.out / "sizes.csv", args.out / "sizes.md"
    write_csv(csv_path, rows)
    write_md(md_path, rows, aorta_c=aorta_c, engine=args.engine, quick=args.quick)
    ncols = min(len(results), 3)
    cases = [
        C.case(
            r,
            f"{r.scene.stent.circumference_mm:g} mm stent (static: "
            f"{'fits' if r.static.circumference.fits else 'does not fit'})",
        )
        for r in results
    ]
    png = C.write_panels(
        args.out / "sizes.png",
        cases,
        ncols=ncols,
        title=f"Blob aorta, {aorta_c:.1f} mm: final poses by stent circumference",
    )
    written += [csv_path, md_path, png]
    published = C.publish(png, args, "sizes")
    if published:
        written.append(published)
    print(md_path.read_text(encoding="utf-8"))
    return C.finish(args, written)


if __name__ == "__main__":
    raise SystemExit(C.cli(main))
