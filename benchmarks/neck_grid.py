"""Neck length and infrarenal angle on the grid of generated necks (issue 24, item 1).

Each case is ``anatomy.synthetic.aaa_neck(D / 2, L, infrarenal_angle_deg=a, taper_mm=c D,
ring_step_mm=1.0, n_around=48)`` read by ``anatomy.morphology.neck_morphology(mesh, cl, 30.0)``
(no distal landmark). Truth: the neck length is ``L`` (proximal plane to the corner between neck
and sac), the angle is ``a``. A case passes when |length error| <= 1.5 mm and |angle error| <=
3 deg; otherwise it must be "estimated" (the IFU gate then reads it as not assessed) or not
measured (an error that names why). Run from the repository root::

    PYTHONPATH=. python benchmarks/neck_grid.py [--quick] [--docs]

``--docs`` rewrites the ``neck_grid.py`` block of ``docs/anatomy.md``. The whole grid (252
cases) takes about a minute on one core; ``--quick`` runs :data:`QUICK` only.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from dataclasses import dataclass
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stent_pymunk.anatomy.morphology import neck_morphology  # noqa: E402
from stent_pymunk.anatomy.synthetic import aaa_neck  # noqa: E402
from stent_pymunk.errors import InputError  # noqa: E402

LENGTHS_MM = (8.0, 10.0, 12.0, 15.0, 20.0, 25.0, 30.0)
ANGLES_DEG = (0.0, 30.0, 45.0, 60.0, 75.0, 90.0)
CONICITIES = (0.0, 0.10, -0.10)  # diameter change over the neck, fraction of D
DIAMETERS_MM = (20.0, 28.0)
TOL_MM, TOL_DEG = 1.5, 3.0
GRID = tuple(itertools.product(DIAMETERS_MM, CONICITIES, LENGTHS_MM, ANGLES_DEG))
#: the fast test's subset: three of the issue's necks (22 mm) and a conical one
QUICK = (
    (22.0, 0.0, 15.0, 45.0),
    (22.0, 0.0, 20.0, 70.0),
    (22.0, 0.0, 10.0, 60.0),
    (28.0, 0.10, 15.0, 75.0),
)
ANATOMY_MD = Path(__file__).resolve().parents[1] / "docs" / "anatomy.md"


@dataclass(frozen=True)
class Case:
    """One grid case and what the morphology read (None: not measured)."""

    d_mm: float
    conicity: float
    length_mm: float
    angle_deg: float
    read_length_mm: float | None
    read_angle_deg: float | None
    estimated: bool
    why: str

    @property
    def within(self) -> bool:
        """Both errors within the targets."""
        if self.read_length_mm is None or self.read_angle_deg is None:
            return False
        return (
            abs(self.read_length_mm - self.length_mm) <= TOL_MM
            and abs(self.read_angle_deg - self.angle_deg) <= TOL_DEG
        )

    @property
    def status(self) -> str:
        """``ok``, ``estimated`` (amber, gate not assessed), ``not measured`` or ``FAIL``."""
        if self.read_length_mm is None and self.why:
            return "not measured"
        if self.estimated:
            return "estimated"
        return "ok" if self.within else "FAIL"


def run_case(d_mm: float, conicity: float, length_mm: float, angle_deg: float) -> Case:
    """Generate one neck and read its morphology."""
    neck = aaa_neck(
        d_mm / 2,
        length_mm,
        infrarenal_angle_deg=angle_deg,
        taper_mm=conicity * d_mm,
        ring_step_mm=1.0,
        n_around=48,
    )
    try:
        m = neck_morphology(neck.mesh, neck.centerline, neck.proximal_s_mm)
    except InputError as exc:
        return Case(d_mm, conicity, length_mm, angle_deg, None, None, False, str(exc)[:90])
    est = {"neck_length_mm", "infrarenal_angle_deg"} & set(m.estimated)
    why = next((n for n in m.notes if "estimated" in n), "")
    return Case(
        d_mm,
        conicity,
        length_mm,
        angle_deg,
        m.neck_length_mm,
        m.infrarenal_angle_deg,
        bool(est),
        why.split("confirm: ", 1)[-1] if est else "",
    )


def _cell(c: Case) -> str:
    if c.status == "not measured":
        return "not measured"
    err = f"{c.read_length_mm - c.length_mm:+.1f} / {c.read_angle_deg - c.angle_deg:+.1f}"  # type: ignore[operator]
    return {"ok": err, "estimated": f"est. ({err})", "FAIL": f"**FAIL {err}**"}[c.status]


def table(cases: list[Case]) -> str:
    """Markdown: a summary line, then per diameter and conicity a length x angle matrix."""
    counts = {k: sum(c.status == k for c in cases) for k in ("ok", "estimated", "not measured")}
    fail = sum(c.status == "FAIL" for c in cases)
    ok = [c for c in cases if c.status == "ok"]
    worst_l = max((abs(c.read_length_mm - c.length_mm) for c in ok), default=0.0)  # type: ignore[operator]
    worst_a = max((abs(c.read_angle_deg - c.angle_deg) for c in ok), default=0.0)  # type: ignore[operator]
    lines = [
        f"{len(cases)} cases: {counts['ok']} within {TOL_MM:g} mm / {TOL_DEG:g} deg, "
        f'{counts["estimated"]} estimated (amber "estimated, confirm": the gate reads them as '
        f"not assessed), {counts['not measured']} not measured (the proximal section cannot be "
        f"cut: an error naming it), **{fail} outside the targets unflagged**. Largest errors of "
        f"the unflagged cases: length {worst_l:.2f} mm, angle {worst_a:.2f} deg. Cells: length "
        "error mm / angle error deg.",
    ]
    keys = sorted({(c.d_mm, c.conicity) for c in cases}, key=lambda k: (k[0], -abs(k[1]), -k[1]))
    for d, con in keys:
        sub = [c for c in cases if (c.d_mm, c.conicity) == (d, con)]
        angles = sorted({c.angle_deg for c in sub})
        lines += ["", f"D {d:g} mm, conicity {con:+.0%}:", ""]
        lines.append("| L mm | " + " | ".join(f"{a:g} deg" for a in angles) + " |")
        lines.append("|---" * (len(angles) + 1) + "|")
        for length in sorted({c.length_mm for c in sub}):
            row = {c.angle_deg: _cell(c) for c in sub if c.length_mm == length}
            lines.append(f"| {length:g} | " + " | ".join(row.get(a, "") for a in angles) + " |")
    reasons = sorted({c.why.split(" (")[0] for c in cases if c.why})
    if reasons:
        lines += ["", "Reasons given (first words of the notes):", ""]
        lines += [f"- {r}" for r in reasons]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the grid, print the table; ``--docs`` writes it into ``docs/anatomy.md``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the fast test's subset only")
    ap.add_argument("--docs", action="store_true", help="write the block of docs/anatomy.md")
    args = ap.parse_args(argv)
    cases = [run_case(*k) for k in (QUICK if args.quick else GRID)]
    text = "Generated by `PYTHONPATH=. python benchmarks/neck_grid.py --docs`.\n\n" + table(cases)
    print(text)
    if args.docs and not args.quick:
        from _docblocks import write_block

        print(f"wrote {write_block('neck_grid.py', text, ANATOMY_MD)}")
    return 1 if any(c.status == "FAIL" for c in cases) else 0


if __name__ == "__main__":
    raise SystemExit(main())
