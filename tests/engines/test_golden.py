"""Every built-in scene, both engines, physical-time mode: the result numbers of
``tests/golden/*.json`` reproduced within stated tolerances (issue 14: "every result number
unchanged"; issue 28: the goldens were written on Intel, and the last digits of a float move
with the CPU, the BLAS kernel and the numpy version).

Tolerances, each far above that floating-point noise and far below any clinical resolution
(a CT voxel is about 0.5 mm, a sizing step 1 mm). A physical-time run integrates 5,000-35,000
steps with contacts that open and close, which amplifies a last-digit difference: measured
between this AMD EPYC and the Intel machine that wrote the goldens,
``round`` on the reference engine moved by 1e-12 D but ``triangle`` by 2.8e-4 D (9 um), and
the pymunk engine's ``round`` by 1e-7 D; the contact force (a mean of impulses over the last
settle window) by up to 1.05e-2 relative (``rectangle``, reference) and the seal's apposition
by 2.4e-3 (``python tests/golden/make_golden.py`` writes the numbers
compared; ``--compare`` prints the spread). Hence, with about ten times the measured spread:

* poses: every node within ``POSE_TOL`` = 3e-3 of the stent diameter (0.1 mm on a 32 mm
  stent);
* contact force: relative ``FORCE_RTOL`` = 0.1; the seal's areas, lengths and apposition:
  relative ``RTOL`` = 2e-2;
* status, the seal verdict, its rule and gap count: exact;
* steps: a run stops at a settle check, so a tiny difference can move the stop by at most
  one settle window (``settle_hold / dt`` steps); within it the pose may differ by what a
  settled ring moves in the extra steps (below ``settle_speed``).

The runs take 5-30 s each and are in the slow tier. The fast tier keeps the exact
determinism test: the same short pymunk run twice in one process gives the same numbers bit
for bit (the quasi-static solves' is ``tests/engines/test_quasi_static.py``).
"""

from __future__ import annotations

import importlib.util
import json
import re

import numpy as np
import pytest
from conftest import REPO

GOLDEN = REPO / "tests" / "golden"
SCENES = ("round", "asymmetric", "blob", "triangle", "rectangle")
POSE_TOL = 3e-3  # fraction of the stent diameter
FORCE_RTOL = 0.1
RTOL = 2e-2
SEAL_FLOATS = ("gap_area_mm2", "max_gap_mm", "apposition")
SEAL_EXACT = ("sealed", "rule", "n_gaps")


def _make_golden():
    spec = importlib.util.spec_from_file_location("make_golden", GOLDEN / "make_golden.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["reference", "pymunk"])
@pytest.mark.parametrize("scene", SCENES)
def test_builtin_scene_matches_golden_within_tolerance(scene, engine):
    from stent_pymunk.engines.model import build_model
    from stent_pymunk.scenario import load_scene

    want = json.loads((GOLDEN / f"{scene}.json").read_text())[engine]
    got = _make_golden().golden_record(scene, engine)
    model = build_model(load_scene(scene))
    diameter = float(model.stent.rest_circumference) / np.pi
    assert got["status"] == want["status"]
    assert got["dt_s"] == pytest.approx(want["dt_s"], rel=1e-12)
    window = max(1, round(model.settle_hold / want["dt_s"]))
    extra = abs(got["steps"] - want["steps"])
    assert extra <= window, (got["steps"], want["steps"], window)
    tol = POSE_TOL * diameter + model.settle_speed * extra * want["dt_s"]
    for ring in ("stent", "aorta"):
        err = np.max(np.hypot(*(np.array(got[ring]) - np.array(want[ring])).T))
        assert err <= tol, (ring, err, tol)
    force = got["contact_total_force_mN"]
    assert force == pytest.approx(want["contact_total_force_mN"], rel=FORCE_RTOL, abs=1e-12)
    for k in SEAL_EXACT:
        assert got["seal"][k] == want["seal"][k], k
    for k in SEAL_FLOATS:
        assert got["seal"][k] == pytest.approx(want["seal"][k], rel=RTOL, abs=1e-9), k
    assert got["seal_verdict"] == want["seal_verdict"]


def test_same_run_twice_in_one_process_is_identical():
    from stent_pymunk.scenario import load_scene
    from stent_pymunk.simulation import simulate

    scene = load_scene("blob").replace(simulation={"t_max_s": 0.1})
    a, b = (simulate(scene, engine="pymunk").to_dict() for _ in range(2))
    assert a["steps"] == b["steps"] > 0
    for key in ("stent", "aorta", "contact", "seal"):
        assert a[key] == b[key], key  # exactly equal: one process, one machine


def test_golden_files_cover_every_builtin_scene():
    from stent_pymunk.scenario import BUILTIN_SCENES

    # Scenes with wall tissue (calcium, thrombus) are newer than the golden files: their
    # tests are tests/test_tissue.py.
    tissue = {n for n, d in BUILTIN_SCENES.items() if d.get("aorta", {}).get("tissue_arcs")}
    assert set(SCENES) == set(BUILTIN_SCENES) - tissue
    for s in SCENES:
        assert set(json.loads((GOLDEN / f"{s}.json").read_text())) == {"reference", "pymunk"}


def test_readme_test_command_is_what_ci_runs():
    """README's test command (after its venv set-up) is `.ci/run`'s, constraints included."""
    readme = (REPO / "README.md").read_text()
    ci = (REPO / ".ci" / "run").read_text()
    (cmd,) = re.findall(r"^README_CMD='(.*)'$", ci, flags=re.M)
    assert "-c constraints.txt" in cmd and (REPO / "constraints.txt").is_file()
    assert any(line.endswith(f"&& {cmd}") for line in readme.splitlines()), cmd
