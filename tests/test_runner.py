"""One run request and one runner: select, sizes, the seal zone, the probes and the sweep."""

from __future__ import annotations

import argparse
import dataclasses
import pickle

import numpy as np
import pytest

from stent_pymunk.anatomy.synthetic import straight_centerline, straight_tube
from stent_pymunk.errors import InputError
from stent_pymunk.selection import cli, pipeline, probes, seal_zone, sweep
from stent_pymunk.selection.options import RunOptions, SimTask
from stent_pymunk.selection.records import SimRun
from stent_pymunk.sweep.evaluate import sim_task


def _recorder(monkeypatch, module):
    """Replace ``module.run_tasks`` by one that records the tasks and runs nothing."""
    seen: list[SimTask] = []

    def run_tasks(tasks, jobs=1, *args, **kw):
        seen.extend(tasks)
        return tuple(SimRun(t.section, t.diameter, "sealed", ep_kpa=t.ep_kpa) for t in tasks), 1

    monkeypatch.setattr(module, "run_tasks", run_tasks)
    return seen


def _same(task: SimTask) -> SimTask:
    """The task without what names it (section label, probe start, last-digit diameter)."""
    return dataclasses.replace(task, section="", start=None, diameter=round(task.diameter, 9))


def test_every_command_builds_the_same_task_from_the_same_options(monkeypatch):
    opts = RunOptions(ep_kpa=140.0, pulse_pressure_mmhg=45.0, n_wall_nodes=24, quality="fast")
    mesh, cl = straight_tube(11.0, 20.0, n_along=10), straight_centerline(20.0, 21)
    # the seal zone: one 2 mm slice; its polygon is the section of every other command
    zone_tasks = _recorder(monkeypatch, seal_zone)
    seal_zone.seal_zone_run(mesh, cl, 4.0, 25.0, opts, length_mm=2.0, step_mm=2.0)
    poly = zone_tasks[0].polygon
    # select, on that section (one family: its runs; the 25 mm one compared)
    select_tasks = _recorder(monkeypatch, pipeline)
    res = pipeline.select_devices(poly, opts, families=["endurant-iis"])  # a generic law
    (base,) = [t for t in select_tasks if t.diameter == 25.0]
    assert res.engine == opts.engine and res.n_wall_nodes == 24
    # sizes at the oversize of 25 mm
    size_tasks = _recorder(monkeypatch, sweep)
    d_area = sweep.section_metrics(sweep.np.asarray(poly)).diameter_area_eq_mm
    sweep.size_sweep(poly, opts, oversizes=(25.0 / d_area - 1.0,), mark_ifu=False)
    # the probes of the select run
    probe_tasks: list[SimTask] = []
    probes.probe_runs(
        [base],
        [SimRun("proximal", 25.0, "sealed")],
        1,
        lambda ts: probe_tasks.extend(ts) or [SimRun("proximal", 25.0, "sealed")] * len(ts),
    )
    # the cohort sweep's task of the same device, section and Ep
    sweep_task = {
        "task_id": "t",
        "polygon": [list(p) for p in poly],
        "draws": {"scale": 1.0, "ep_kPa": 140.0, "params": {}, "tissue": None},
        "device": {"diameter_mm": 25.0},
        "engine": opts.engine,
        "quality": opts.quality,
        "n_stent_nodes": opts.n_stent_nodes,
        "n_wall_nodes": opts.n_wall_nodes,
        "t_max_s": None,
        "parameter_set": "calibrated",
    }
    sweep_opts = dataclasses.replace(opts, pulse_pressure_mmhg=None)  # a plan has no pressure
    tasks = {
        "select": base,
        "sizes": size_tasks[0],
        "seal zone": zone_tasks[0],
        "probe": probe_tasks[0],
    }
    assert probe_tasks[0].start is not None and base.start is None
    for name, t in tasks.items():
        assert _same(t) == _same(base), name
    # the sweep: the same task, but for the pulse pressure no plan gives
    (want,) = sweep_opts.tasks(pipeline.section_input(poly, checked=True), [25.0])
    assert _same(sim_task(sweep_task)) == _same(want)
    assert base.params.lumen_pressure_mmHg == 45.0 and base.self_contact
    assert pickle.loads(pickle.dumps(base)) == base  # what a worker process receives


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("engine", "bullet", "engine = 'bullet': must be one of pymunk, reference, none"),
        ("quality", "best", "quality = 'best'"),
        ("solver", "newton", "solver = 'newton'"),
        ("n_stent_nodes", 2, "n_stent_nodes = 2: must be an integer >= 3"),
        ("n_wall_nodes", True, "n_wall_nodes = True"),
        ("parameter_set", "tuned", "parameter_set = 'tuned'"),
        ("ep_kpa", -1.0, "ep_kpa = -1.0: must be a finite number > 0"),
        ("pulse_pressure_mmhg", float("nan"), "pulse_pressure_mmhg = nan"),
        ("jobs", 0, "jobs = 0: must be an integer >= 1"),
        ("probes", 4, "probes = 4: must be an integer >= 0 and <= 3"),
    ],
)
def test_run_options_name_the_bad_field(field, value, message):
    with pytest.raises(InputError, match=message.replace("(", r"\(")):
        RunOptions(**{field: value})


def test_run_options_rules():
    with pytest.raises(InputError, match="report parameter set has no Ep"):
        RunOptions(parameter_set="report", ep_kpa=100.0)
    with pytest.raises(InputError, match="engine = 'none'"):
        RunOptions(engine="none").simulating()
    assert RunOptions().run_solver == "quasi_static"
    assert RunOptions(parameter_set="report").run_solver == "dynamic"
    assert RunOptions().ep_list_kpa == (40.0, 313.0) and RunOptions(ep_kpa=90).ep_list_kpa == (90,)
    assert RunOptions(parameter_set="report").ep_list_kpa == (None,)
    assert RunOptions.of(None, jobs=2) == RunOptions(jobs=2)
    with pytest.raises(InputError, match="warm_start = 1: must be True or False"):
        RunOptions(warm_start=1)
    at = ((0.0, 0.0), (0.0, 0.0))
    warm = [t.warm for t in RunOptions().tasks(at, [24.0, 26.0])]
    assert warm == [False, True, False, True]
    assert not any(t.warm for t in RunOptions(warm_start=False).tasks(at, [24.0]))
    assert not any(t.warm for t in RunOptions(solver="dynamic").tasks(at, [24.0]))


def test_cli_builds_the_options_once_and_names_flags():
    for add in (cli.add_select_arguments, cli.add_sizes_arguments):
        parser = add(argparse.ArgumentParser())
        args = parser.parse_args(["--section", "x.csv", "--ep", "120", "--jobs", "2"])
        assert cli.run_options(args) == RunOptions(
            ep_kpa=120.0, jobs=2, probes=3 if add is cli.add_select_arguments else 0
        )
        bad = parser.parse_args(["--section", "x.csv", "--ep", "-3"])
        with pytest.raises(InputError, match="--ep = -3.0: must be a finite number > 0"):
            cli.run_options(bad)
        report = parser.parse_args(["--section", "x.csv", "--parameter-set", "report", "--ep", "9"])
        assert cli.run_options(report).ep_kpa is None  # the report set has no Ep
        cold = cli.run_options(parser.parse_args(["--section", "x.csv", "--no-warm-start"]))
        assert cold.warm_start is False and RunOptions().warm_start is True


@pytest.mark.slow  # starts a local Dask cluster of one worker process
def test_a_dask_client_gives_the_runs_of_this_process():
    pytest.importorskip("distributed")
    from stent_pymunk.geometry import shapes
    from stent_pymunk.sweep.run import local_client

    opts = RunOptions(parameter_set="report", n_wall_nodes=24, n_stent_nodes=8)
    section = pipeline.section_input(shapes.round_section(22.0 * 3.141592653589793, 24))
    tasks = opts.tasks(section, [24.0, 26.0])
    here, used = pipeline.run_tasks(tasks)
    client = local_client(1, dashboard=False)
    try:
        there, workers = pipeline.run_tasks(tasks, client=client)
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert (used, workers) == (1, 1)
    # Another process: Dask's nanny sets the BLAS threads to 1 in its workers, so sums may be
    # ordered otherwise and the last digits move; the verdicts and step counts may not.
    for a, b in zip(here, there, strict=True):
        assert (a.status, a.steps, a.seal["sealed"]) == (b.status, b.steps, b.seal["sealed"])
        np.testing.assert_allclose(a.stent_xy, b.stent_xy, rtol=0, atol=1e-9)  # mm
        for k, v in a.seal.items():
            if isinstance(v, float):
                assert b.seal[k] == pytest.approx(v, rel=1e-9, abs=1e-12), k


@pytest.mark.parametrize("clockwise", [False, True])
def test_a_section_files_tissue_column_reaches_every_task(tmp_path, clockwise):
    """``select --section`` with a ``tissue`` column: the labels follow the reoriented polygon."""
    t = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    xy = np.c_[11 * np.cos(t), 11 * np.sin(t)]
    labels = ["calcium" if 0 < a < np.pi / 3 else "wall" for a in t]
    if clockwise:
        xy, labels = xy[::-1], labels[::-1]
    rows = [f"{x:.6f},{y:.6f},{k}" for (x, y), k in zip(xy, labels, strict=True)]
    path = tmp_path / "neck.csv"
    path.write_text("x_mm,y_mm,tissue\n" + "\n".join(rows) + "\n", encoding="utf-8")
    section = pipeline.section_input(path)
    assert section.tissue is not None
    by_point = dict(zip(map(tuple, np.round(section.polygon, 6)), section.tissue, strict=True))
    for (x, y), k in zip(np.round(xy, 6), labels, strict=True):
        assert by_point[(x, y)] == k
    (task, *_) = RunOptions().tasks(section, [24.0])
    assert task.tissue == {"tissue": list(section.tissue)}
    assert pipeline.task_scene(task).aorta.tissue == section.tissue


def test_a_section_files_thrombus_and_calcium_fill_the_lights_and_run(tmp_path):
    """A lumen file's thrombus runs as plain wall (no layer thickness, no sourced modulus; the
    label map's proximal run does the same) instead of failing every run; its extents fill the
    thrombus and calcification lights unless given (docs/tissue.md)."""
    from stent_pymunk.sizing.inputs import PatientAnatomy

    t = np.linspace(0, 2 * np.pi, 72, endpoint=False)
    xy = np.c_[11 * np.cos(t), 11 * np.sin(t)]
    labels = ["thrombus" if a < np.pi else "calcium" if a < 4 * np.pi / 3 else "wall" for a in t]
    rows = [f"{x:.6f},{y:.6f},{k}" for (x, y), k in zip(xy, labels, strict=True)]
    path = tmp_path / "neck.csv"
    path.write_text("x_mm,y_mm,tissue\n" + "\n".join(rows) + "\n", encoding="utf-8")
    (task, *_) = RunOptions().tasks(pipeline.section_input(path), [24.0])
    assert "thrombus" not in task.tissue["tissue"] and "calcium" in task.tissue["tissue"]
    res = pipeline.select_devices(str(path), families=("endurant-ii",), quality="fast")
    assert res.runs and all(r.status in ("sealed", "not sealed") for r in res.runs)
    anat = res.sizing.anatomy
    assert anat.thrombus_pct == pytest.approx(50.0, abs=1.0)  # 180 of 360 degrees
    assert anat.calcium_deg == pytest.approx(60.0, abs=5.0)
    given = PatientAnatomy(thrombus_pct=10.0)
    kw = {"families": ("endurant-ii",), "engine": "none", "anatomy": given}
    assert pipeline.select_devices(str(path), **kw).sizing.anatomy.thrombus_pct == 10.0
