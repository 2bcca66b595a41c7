"""Which equilibrium a calibrated sizing run ends on: the reference Newton solve's folds.

``select --engine reference`` on the example ellipse (``examples/neck_ellipse26x22.csv``)
calls every run "not sealed", where the pymunk default seals them all. For each of
``select``'s runs on that section (its devices' sizes and laws, both Ep ends, crimped starts)
this script solves the reference engine's quasi-static model three ways and compares the
equilibria in the reference model's own potential energy
(``engines.particles.ParticleSystem.energy``, at rest: the same model, so the energies are
comparable):

* **crimped**: the reference engine's run from the crimped stent (what ``select`` does);
* **staged**: a deployment in the stent's nominal diameter, 0.7, 0.8, 0.9, 0.95 and 1 times
  it (the stent's law scaled to each, ``StentPressureLaw.scaled_to``), each stage a Newton
  solve from the last one's equilibrium (``engines.model.continued``);
* **from pymunk**: the pymunk relaxation's pose (on its contact surface), then the reference
  Newton solve from it: the apposed equilibrium of the reference model, if it is one.

Per equilibrium: the smallest stent radius about its centroid over the free radius (a fold
shows as a small ratio), the energy (mN mm; lower is the more stable of two equilibria) and
the residual. Writes ``benchmarks/out/reference_folds.md``; ``--docs`` also its block of
``docs/robustness.md``.

    python benchmarks/reference_folds.py [--docs]
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._bench import provenance  # noqa: E402
from benchmarks._docblocks import publish, write_block  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SECTION = REPO / "examples" / "neck_ellipse26x22.csv"
STAGES = (0.7, 0.8, 0.9, 0.95, 1.0)


def _tasks():
    """``select``'s base tasks on the section (reference engine, every run crimped)."""
    from stent_pymunk.selection import pipeline, select_devices
    from stent_pymunk.selection.options import RunOptions

    res = select_devices(str(SECTION), RunOptions(engine="none"))
    devices = [c.assessment.device for c in res.candidates if c.assessment.device is not None]
    opts = RunOptions(engine="reference", warm_start=False)
    return pipeline.device_tasks(opts, pipeline.section_input(str(SECTION)), devices)


def _staged(model, lam: float):
    """The model with the stent's nominal diameter ``lam`` times its own (law scaled too)."""
    from stent_pymunk.engines.model import EdgeLaw

    st, el = model.stent, model.stent.edge_law
    c = st.rest_xy.mean(axis=0)
    law = EdgeLaw(el.law.scaled_to(lam * el.law.nominal_diameter_mm), el.n, el.h, lam * el.L0)
    ring = replace(st, rest_xy=c + lam * (st.rest_xy - c), rest_length=lam * st.rest_length)
    return replace(model, stent=replace(ring, edge_law=law))


def _row(model, raw, system) -> tuple[float, float, float]:
    s = raw.stent_xy
    r_free = model.stent.rest_circumference / (2 * np.pi)
    x = np.vstack([s, raw.aorta_xy])
    e = float(system.energy(x, np.zeros_like(x)))
    r_min = float(np.hypot(*(s - s.mean(axis=0)).T).min()) / r_free
    return r_min, e, float(raw.diagnostics.residual_rel)


def _lowest(rows: dict) -> str:
    """The equilibria of the lowest energy (within 1e-4 of its size: the same one)."""
    e = min(v[1] for v in rows.values())
    return " = ".join(k for k, v in rows.items() if abs(v[1] - e) <= 1e-4 * max(1.0, abs(e)))


def main(argv: list[str] | None = None) -> int:
    """Solve each run three ways; returns 0."""
    import argparse

    from stent_pymunk.engines import get_engine
    from stent_pymunk.engines.model import build_model, continued, offset_outward
    from stent_pymunk.engines.particles import ParticleSystem
    from stent_pymunk.selection.pipeline import task_scene

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--docs", action="store_true", help="write the block of docs/robustness.md")
    args = ap.parse_args(argv)
    ref, pm = get_engine("reference"), get_engine("pymunk")
    lines = [
        f"Reproduce: `python benchmarks/reference_folds.py`. {provenance()} Section "
        f"`examples/{SECTION.name}`; select's runs (pymunk `fast` quality for the pymunk pose, "
        "reference `fast` Newton solves). Per equilibrium: smallest stent radius / free "
        "radius, energy mN mm (the reference model's; lower is more stable), residual.",
        "",
        "| stent mm | law | Ep kPa | crimped | staged | from pymunk | lowest energy |",
        "|---|---|---|---|---|---|---|",
    ]
    for task in _tasks():
        model = build_model(task_scene(task))
        system = ParticleSystem([model.stent, model.aorta])
        rows = {"crimped": _row(model, ref.run(model), system)}
        pose = (model.stent.init_xy, model.aorta.init_xy)
        for lam in STAGES:
            raw = ref.run(continued(model if lam == 1.0 else _staged(model, lam), *pose))
            pose = (raw.stent_xy, raw.aorta_xy)
        rows["staged"] = _row(model, raw, system)
        p = pm.run(build_model(task_scene(replace(task, engine="pymunk"))))
        start = (offset_outward(p.stent_xy, p.contact_thickness_mm), p.aorta_xy)
        rows["from pymunk"] = _row(model, ref.run(continued(model, *start)), system)
        low = _lowest(rows)
        cells = [f"{r:.2f}, {e:.0f}, {res:.0e}" for r, e, res in rows.values()]
        lines.append(
            f"| {task.diameter:g} | {task.stent_law} | {task.ep_kpa:g} | "
            + " | ".join(cells)
            + f" | {low} |"
        )
    text = "\n".join(lines) + "\n"
    publish("reference_folds.py", text, docs=False)
    if args.docs:
        print(f"wrote {write_block('reference_folds.py', text, REPO / 'docs' / 'robustness.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
