"""Write the anatomy pictures shown in ``docs/anatomy.md``.

Run from the repository root::

    PYTHONPATH=. .venv/bin/python docs/make_anatomy_figures.py

Writes ``docs/images/anatomy_neck45.png`` (a generated neck with a 45° infrarenal and a 20°
suprarenal kink, :func:`stent_pymunk.anatomy.synthetic.aaa_neck`, no distal landmark),
``docs/images/anatomy_tree.png`` (the generated aorto-iliac tree with the landmarks found on
VMTK's centerline network; needs VMTK) and, when the shared thoracic
aorta is present (``$STENT_PYMUNK_DATA`` or ``../shared/data``),
``docs/images/anatomy_thoracic.png``.
Prints the morphology values the page quotes and the time the thoracic picture took.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stent_pymunk.anatomy import (  # noqa: E402
    neck_morphology,
    read_centerline,
    read_surface,
    sections_at,
)
from stent_pymunk.anatomy.plots import save_anatomy_png  # noqa: E402
from stent_pymunk.anatomy.synthetic import aaa_neck  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "docs" / "images"


def main() -> None:
    """Write the pictures and print the values."""
    OUT.mkdir(parents=True, exist_ok=True)
    neck = aaa_neck(
        11.0,
        30.0,
        infrarenal_angle_deg=45.0,
        suprarenal_angle_deg=20.0,
        sac_radius_mm=22.0,
        transition_mm=15.0,
    )
    m = neck_morphology(neck.mesh, neck.centerline, neck.proximal_s_mm)  # no distal landmark
    save_anatomy_png(
        OUT / "anatomy_neck45.png", neck.mesh, neck.centerline, morphology=m, up=(0, 0, -1)
    )
    print(
        "neck45", {k: None if v is None else round(v, 2) for k, v in m.as_anatomy_fields().items()}
    )
    _tree_picture()
    data = Path(os.environ.get("STENT_PYMUNK_DATA") or REPO.parent / "shared" / "data")
    d = data / "saitta-thoracic-aorta"
    if not (d / "aorta.vtp").is_file():
        print(f"skipped the thoracic picture: {d} absent")
        return
    mesh, cl = read_surface(d / "aorta.vtp"), read_centerline(d / "parentCenterline.vtp")
    secs = list(sections_at(mesh, cl, {"proximal": 140.0, "distal": 260.0}).values())
    m = neck_morphology(mesh, cl, 200.0, distal_s_mm=260.0)
    t0 = time.perf_counter()
    save_anatomy_png(OUT / "anatomy_thoracic.png", mesh, cl, secs, morphology=m)
    wall = time.perf_counter() - t0
    print(
        f"thoracic picture (profile cuts + drawing + PNG): {wall:.2f} s wall, one run, "
        f"Python {platform.python_version()}, {platform.machine()}"
    )
    print(
        "thoracic",
        {k: None if v is None else round(v, 2) for k, v in m.as_anatomy_fields().items()},
    )


def _tree_picture() -> None:
    """The generated aorto-iliac tree with the landmarks VMTK's network gives (needs VMTK)."""
    from stent_pymunk.anatomy.landmarks import landmark_marks, resolve_landmarks
    from stent_pymunk.anatomy.synthetic import aorto_iliac_tree
    from stent_pymunk.centerline import compute_centerlines

    tree = aorto_iliac_tree()
    lines = compute_centerlines(tree.mesh)
    s0, info, lengths = resolve_landmarks(tree.mesh, lines, None)
    m = neck_morphology(tree.mesh, lines[0], s0)
    secs = list(sections_at(tree.mesh, lines[0], {"proximal": s0}).values())
    save_anatomy_png(
        OUT / "anatomy_tree.png",
        tree.mesh,
        lines[0],
        secs,
        morphology=m,
        landmarks=landmark_marks(info),
    )
    print("tree", {k: v for k, v in (info or {}).items() if k != "notes"}, lengths)


if __name__ == "__main__":
    main()
