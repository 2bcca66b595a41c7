"""Device selection on a landing zone: catalog filter, per-candidate runs, ranking, outputs."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest
from conftest import REPO
from conftest import SAITTA_DIR as DATA

from stent_pymunk import selection
from stent_pymunk.anatomy import section_at, synthetic, write_stl
from stent_pymunk.catalog import load_catalog
from stent_pymunk.errors import InputError

EXAMPLES = REPO / "examples"
FAMILIES = ("endurant-ii", "excluder-c3")  # two families keep the runs short


def _tube_section(radius_mm: float) -> np.ndarray:
    mesh = synthetic.straight_tube(radius_mm, 60.0)
    cl = synthetic.straight_centerline(60.0)
    return section_at(mesh, cl, 30.0).polygon_mm


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="stent-pymunk select")
    selection.add_select_arguments(p)
    return p


def _numbers(result: selection.SelectionResult) -> dict:
    """The result without wall times and the job count (which may differ between runs)."""

    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if k not in ("wall_time_s", "jobs")}
        if isinstance(x, list):
            return [strip(v) for v in x]
        return x

    return strip(result.to_dict())


@pytest.fixture(scope="module")
def neck24():
    calls = []
    res = selection.select_devices(
        _tube_section(12.0),
        families=FAMILIES,
        progress=lambda done, total, run: calls.append((done, total, run.stent_diameter_mm)),
    )
    return res, calls


def test_24mm_neck_ranked_by_lights_with_shared_simulations(neck24, tmp_path):
    res, calls = neck24
    assert res.sizing.anatomy.neck_diameter_mm == pytest.approx(24.0, abs=0.01)
    expected = {
        d.label
        for d in load_catalog().devices
        if d.family_key in FAMILIES and d.neck_min_mm - 0.5 <= 24.0 < d.neck_max_mm + 0.5
    }
    assert {c.label for c in res.inside} == expected
    keys = [c.assessment.sort_key for c in res.candidates]
    assert keys == sorted(keys)
    # the default: the calibrated set, quasi-static, no patient Ep -> each distinct diameter
    # (Endurant 28 mm, C3 28.5 mm) simulated at both ends of the Ep range, shared by its devices
    assert sorted(r.stent_diameter_mm for r in res.runs) == [28.0, 28.0, 28.5, 28.5]
    assert sorted((r.stent_diameter_mm, r.ep_kpa) for r in res.runs) == [
        (28.0, 40.0),
        (28.0, 313.0),
        (28.5, 40.0),
        (28.5, 313.0),
    ]
    assert {r.parameter_set for r in res.runs} == {"calibrated"}
    assert [d for d, _, _ in calls] == [1, 2, 3, 4] and {t for _, t, _ in calls} == {4}
    assert res.to_dict()["parameter_set"] == "calibrated"
    for c in res.inside:
        assert (
            c.sim is not None
            and c.sim.stent_diameter_mm == c.assessment.device.proximal_diameter_mm
        )
        assert c.sim.status in ("sealed", "not sealed")
        assert c.sim.stent_xy.shape == (10, 2) and c.sim.aorta_xy.shape == (40, 2)
        assert sorted(r.ep_kpa for r in c.sims) == [40.0, 313.0]
        sim = c.lights[-1]
        assert sim.criterion == "simulation" and sim.advisory and sim.colour in ("grey", "amber")
    paths = selection.write_selection_outputs(res, tmp_path)
    d = json.loads(paths["selection"].read_text())
    assert d["schema"] == "stent_pymunk.selection" and d["schema_version"] == 2
    assert [c["label"] for c in d["candidates"]] == [c.label for c in res.candidates]
    assert "hostile_neck" in d and "ranking_rule" in d and "risk" not in json.dumps(d["candidates"])
    assert paths["candidates"].stat().st_size > 10_000
    assert paths["candidates"].read_bytes()[:4] == b"\x89PNG"
    table = selection.format_selection_table(res)
    assert "hostile neck:" in table and "IFU" in table and "NOT FOR CLINICAL USE" in table
    assert "\033[" not in table and "\033[" in selection.format_selection_table(res, colour=True)
    rows = selection.selection_rows(res)
    assert rows[0]["rank"] == 1 and "oversizing_reason" in rows[0]


def test_40mm_neck_every_device_outside_ifu_listed_with_reason(tmp_path):
    res = selection.select_devices(_tube_section(20.0), engine="none")
    assert res.inside == () and res.runs == ()
    listed = {c.assessment.family_key for c in res.candidates}
    assert {"endurant-ii", "excluder-c3"} <= listed  # listed, not hidden
    end = [c for c in res.candidates if c.assessment.family_key == "endurant-ii"][0]
    assert end.assessment.ifu_status == "outside"
    assert "outside the printed range 19-32 mm" in end.assessment.ifu_reasons[0]
    table = selection.format_selection_table(res)
    assert "OUTSIDE IFU Medtronic Endurant II" in table
    paths = selection.write_selection_outputs(res, tmp_path)
    assert "candidates" not in paths


@pytest.mark.slow  # 1.7-2.9 s: the fast tier keeps under 60 s
def test_parallel_jobs_give_the_same_result(neck24, monkeypatch):
    res1, _ = neck24
    import multiprocessing

    from stent_pymunk.selection import pipeline

    # the default rule keeps a handful of runs in this process; force the pool on
    monkeypatch.setattr(pipeline, "MIN_TASKS_PER_WORKER", 1)
    res2 = selection.select_devices(_tube_section(12.0), families=FAMILIES, jobs=2)
    assert res2.jobs == 2
    assert _numbers(res2) == _numbers(res1)
    assert multiprocessing.active_children() == []  # no worker left behind


def test_jobs_rule_keeps_a_handful_of_runs_in_process(neck24):
    from stent_pymunk.selection.pipeline import MIN_TASKS_PER_WORKER, workers_for

    k = MIN_TASKS_PER_WORKER
    assert [workers_for(n, 2) for n in (0, 1, k, 2 * k - 1, 2 * k, 10 * k)] == [1, 1, 1, 1, 2, 2]
    assert workers_for(10 * k, 1) == 1 and workers_for(10 * k, 4) == 4
    res1, _ = neck24
    n = len(res1.runs)
    res = selection.select_devices(_tube_section(12.0), families=FAMILIES, jobs=2)
    assert res.jobs == workers_for(n, 2)


def test_bad_api_inputs():
    poly = _tube_section(12.0)
    with pytest.raises(InputError, match="jobs"):
        selection.select_devices(poly, jobs=0)
    with pytest.raises(InputError, match="quality"):
        selection.select_devices(poly, quality="best")
    with pytest.raises(InputError, match="engine"):
        selection.select_devices(poly, engine="bullet")
    with pytest.raises(InputError, match="families"):
        selection.select_devices(poly, families=["no-such-family"])
    with pytest.raises(InputError, match="proximal section"):
        selection.select_devices([[0.0, 0.0], [1.0, 1.0]])


@pytest.fixture(scope="module")
def tube_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("tube")
    write_stl(d / "tube.stl", synthetic.straight_tube(12.0, 60.0))
    pts = synthetic.straight_centerline(60.0).points
    lines = ["x_mm,y_mm,z_mm"] + [f"{x!r},{y!r},{z!r}" for x, y, z in pts.tolist()]
    (d / "cl.csv").write_text("\n".join(lines) + "\n")
    # a centerline just beside the tube (inside its box): its planes cut the tube but enclose
    # no centerline point; one far beside it is in another frame (centerline.check_frame)
    for name, x in (("beside.csv", 14.0), ("far.csv", 40.0)):
        (d / name).write_text(
            "x_mm,y_mm,z_mm\n" + "\n".join(f"{x},0.0,{z:.1f}" for z in range(61)) + "\n"
        )
    # a longer centerline: beyond z = 60 the plane misses the mesh
    (d / "long.csv").write_text(
        "x_mm,y_mm,z_mm\n" + "\n".join(f"0.0,0.0,{z:.1f}" for z in range(101)) + "\n"
    )
    return d


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--proximal", "100"], "beyond the centerline"),
        (["--proximal", "-5"], "beyond the centerline"),
        (["--proximal", "80", "--centerline", "long.csv"], "misses the mesh"),
        (["--proximal", "30", "--centerline", "beside.csv"], "no closed loop"),
        (["--proximal", "30", "--centerline", "far.csv"], "outside the surface's box"),
        (["--proximal", "30", "--mesh", "missing.stl"], "no such file"),
        (["--proximal", "30", "--section", "x.csv"], "not both"),
    ],
)
def test_cli_bad_inputs_raise_input_error(tube_files, argv, message):
    base = {"--mesh": "tube.stl", "--centerline": "cl.csv"}
    for i in range(0, len(argv), 2):
        base[argv[i]] = argv[i + 1]
    args = []
    for k, v in base.items():
        args += [k, v if k.startswith("--p") else str(tube_files / v)]
    with pytest.raises(InputError, match=message):
        selection.run_select_command(_parser().parse_args(args))


def test_cli_needs_a_landing_zone():
    with pytest.raises(InputError, match="give --mesh"):
        selection.run_select_command(_parser().parse_args([]))
    with pytest.raises(InputError, match="--mesh"):
        selection.run_select_command(
            _parser().parse_args(["--centerline", "c.csv", "--proximal", "1"])
        )


@pytest.mark.slow  # 1.7-2.9 s: the fast tier keeps under 60 s
def test_cli_mesh_input_writes_every_output(tube_files, tmp_path, capsys):
    out = tmp_path / "sel"
    argv = ["--mesh", str(tube_files / "tube.stl"), "--centerline", str(tube_files / "cl.csv")]
    argv += ["--proximal", "20", "--distal", "40", "--family", "endurant-ii", "--out", str(out)]
    argv += ["--neck-length", "20", "--infrarenal-angle", "30", "--access-diameter", "8"]
    argv += ["--probes", "0"]  # the probes have their own tests (tests/selection/test_probes.py)
    assert selection.run_select_command(_parser().parse_args(argv)) == 0
    cap = capsys.readouterr()
    assert "[1/2] stent 28 mm, Ep 40 kPa" in cap.err and "[2/2] stent 28 mm, Ep 313 kPa" in cap.err
    assert "rank" in cap.out and "Endurant II" in cap.out
    assert cap.out.index("rank") < cap.out.index("candidates:")  # the table before the files
    for name in ("selection.json", "candidates.png", "anatomy.png"):
        assert (out / name).stat().st_size > 1000
    assert (out / "section_proximal.png").is_file() and (out / "section_distal.png").is_file()
    d = json.loads((out / "selection.json").read_text())
    (cand,) = d["candidates"]
    assert cand["device"]["proximal_diameter_mm"] == 28.0
    assert cand["simulation"]["status"] in ("sealed", "not sealed")
    iliac = [x for x in cand["lights"] if x["criterion"] == "iliac"][0]
    # the 24 mm distal section is matched against the limbs (23-25 mm band -> 28 mm limb)
    assert iliac["colour"] == "green" and "limb 28 mm" in iliac["reason"]
    assert d["anatomy"]["iliac_diameter_mm"] == pytest.approx(24.0, abs=0.05)
    assert d["input"]["proximal_s_mm"] == 20.0


def test_cli_section_file_input_and_formats(tmp_path, capsys):
    poly = _tube_section(12.0)
    f = tmp_path / "neck.csv"
    f.write_text("x_mm,y_mm\n" + "\n".join(f"{x!r},{y!r}" for x, y in poly.tolist()) + "\n")
    out = tmp_path / "o"
    argv = ["--section", str(f), "--family", "excluder-c3", "--out", str(out), "--quiet"]
    argv += ["--probes", "0"]
    assert selection.run_select_command(_parser().parse_args(argv)) == 0
    cap = capsys.readouterr()
    assert cap.err == "" and "Excluder" in cap.out
    # the engine and quality that ran, first, before the table
    first = cap.out.splitlines()[0]
    assert first == (
        "select: pymunk engine, fast quality, calibrated parameters, quasi-static (two "
        "simulations per distinct size, at Ep 40 and 313 kPa: Ep not given); not for clinical use"
    )
    d = json.loads((out / "selection.json").read_text())
    assert d["candidates"][0]["device"]["proximal_diameter_mm"] == 28.5
    assert not (out / "anatomy.png").exists()
    argv += ["--format", "json", "--engine", "none", "--no-picture"]
    assert selection.run_select_command(_parser().parse_args(argv)) == 0
    cap = capsys.readouterr()
    rows = json.loads(cap.out)  # stdout stays machine-readable: the first line goes to stderr
    assert cap.err.splitlines()[0] == "select: no simulation (--engine none); not for clinical use"
    assert rows[0]["device"].startswith("Gore Excluder")
    argv[argv.index("json")] = "csv"
    assert selection.run_select_command(_parser().parse_args(argv)) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0].startswith("rank,tied,device,ifu_status,oversize_pct")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--wall-thickness", "-1"], "--wall-thickness = -1.0: must be >= 0"),
        (["--sigma-mm", "0"], "--sigma-mm = 0.0: must be > 0"),
        (["--infrarenal-angle", "nan"], "--infrarenal-angle = nan"),
    ],
)
def test_cli_bad_patient_inputs_one_line_exit_2(tmp_path, argv, message, capsys):
    from stent_pymunk.cli import main

    poly = _tube_section(12.0)
    f = tmp_path / "neck.csv"
    f.write_text("x_mm,y_mm\n" + "\n".join(f"{x!r},{y!r}" for x, y in poly.tolist()) + "\n")
    assert main(["select", "--section", str(f), "--engine", "none", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


@pytest.mark.slow
@pytest.mark.skipif(not (DATA / "aorta.vtp").is_file(), reason="Saitta thoracic aorta not present")
def test_real_thoracic_aorta_end_to_end(tmp_path, capsys):
    out = tmp_path / "real"
    argv = ["--mesh", str(DATA / "aorta.vtp"), "--centerline", str(DATA / "parentCenterline.vtp")]
    argv += ["--proximal", "140", "--distal", "280", "--region", "thoracic"]
    argv += ["--out", str(out), "--quality", "fast"]
    assert selection.run_select_command(_parser().parse_args(argv)) == 0
    d = json.loads((out / "selection.json").read_text())
    assert d["anatomy"]["neck_diameter_mm"] == pytest.approx(26.3, abs=0.2)  # docs/anatomy.md
    # no thoracic family in the catalog: one line, no ranking, no run (issue 23)
    assert d["candidates"] == [] and d["simulations"] == 0 and d["indicated"] is False
    assert d["headline"] == "no thoracic device in the catalog: no ranking"
    assert d["anatomy"]["iliac_diameter_mm"] is None  # the distal section is no iliac
    for name in ("anatomy.png", "section_proximal.png", "section_distal.png"):
        assert (out / name).is_file()
    assert not (out / "candidates.png").exists()
    assert "no thoracic device in the catalog: no ranking" in capsys.readouterr().out


def test_devices_and_criteria_commands_formats(capsys):
    from stent_pymunk.cli import main

    assert main(["devices"]) == 0
    out = capsys.readouterr().out
    assert "endurant-ii" in out and "<= 75 deg" in out and "limbs" in out
    assert main(["devices", "--format", "json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["family"] for r in rows} == set(load_catalog().families)
    assert all(r["convention"] in ("inner", "outer", "unknown") for r in rows)
    assert main(["devices", "--format", "csv"]) == 0
    assert capsys.readouterr().out.startswith("family,device,region,convention")
    assert main(["criteria", "round", "--stent-diameter", "34", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["oversizing"]["light"] == "green" and "hemodynamic" not in d
    assert main(["criteria", "round", "--stent-diameter", "34", "--format", "csv"]) == 0
    assert capsys.readouterr().out.startswith("criterion,verdict,details")


def test_calibrated_quasi_static_tasks_carry_self_contact():
    """Calibrated quasi-static sizing runs fold-proof (docs/infolding.md "Sizing runs")."""
    from stent_pymunk.geometry import shapes
    from stent_pymunk.selection.pipeline import RunOptions, section_input, task_scene

    section = section_input(shapes.round_section(24.0 * np.pi, 40))

    def scene(**kw):
        (task,) = RunOptions(**kw).tasks(section, [28.0])
        return task_scene(task).simulation

    sim = scene(ep_kpa=140.0)
    assert sim.solver == "quasi_static" and sim.self_contact is True
    assert not scene(parameter_set="report").self_contact  # golden runs untouched
    assert not scene(ep_kpa=140.0, solver="dynamic").self_contact


def test_the_upper_ep_run_starts_from_the_lower_ends_equilibrium():
    """``select``'s warm start (SimTask.warm) ends where a crimped start does, in fewer steps,
    and only follows an equilibrium the wall holds all round (``pipeline.held_all_round``).

    The 28 mm stent in the example's 26 x 22 mm ellipse, pymunk ``fast``: the Ep 313 kPa run
    from the Ep 40 kPa equilibrium against the same run from the crimped stent. Measured:
    0.03 mm apart (0.1 % of D; the relaxation stops at a residual of ``QS_TOL``), 65 steps
    against 343; the test allows 0.5 % of D and half the steps.
    """
    from dataclasses import replace

    from stent_pymunk.selection.options import RunOptions
    from stent_pymunk.selection.pipeline import chains, run_chain, section_input
    from stent_pymunk.selection.probes import pose_distance_mm

    at = section_input(EXAMPLES / "neck_ellipse26x22.csv")
    tasks = RunOptions().tasks(at, [28.0])
    assert [t.warm for t in tasks] == [False, True] and len(chains(tasks)) == 1
    warm = run_chain(tasks)
    cold = run_chain([replace(t, warm=False) for t in tasks])
    assert [r.start for r in warm] == ["crimped", "the equilibrium at Ep 40 kPa"]
    assert [r.start for r in cold] == ["crimped", "crimped"]
    assert warm[1].to_dict()["start"] == "the equilibrium at Ep 40 kPa"
    assert warm[1].status == cold[1].status == "sealed" and warm[1].run_status == "settled"
    d = pose_distance_mm(warm[1].stent_xy, warm[1].aorta_xy, cold[1].stent_xy, cold[1].aorta_xy)
    assert d < 0.005 * 28.0
    assert warm[1].steps < cold[1].steps / 2
    # a 20 mm stent floats in that neck at Ep 40 kPa: not held all round, the next run crimped
    small = run_chain(RunOptions().tasks(at, [20.0]))
    assert small[0].status == "not sealed" and [r.start for r in small] == ["crimped"] * 2
