"""Device selection on a landing zone: catalog filter, per-candidate runs, ranking, outputs."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

from stent_pymunk import selection
from stent_pymunk.anatomy import section_at, synthetic, write_stl
from stent_pymunk.catalog import load_catalog
from stent_pymunk.errors import InputError

DATA = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "saitta-thoracic-aorta"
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
        progress=lambda done, total, c: calls.append((done, total, c.label)),
    )
    return res, calls


def test_24mm_neck_indicated_devices_are_candidates_and_ranked(neck24, tmp_path):
    res, calls = neck24
    assert res.indicated
    assert res.neck_diameter_mm == pytest.approx(24.0, abs=0.01)
    expected = {
        d.label
        for d in load_catalog().devices
        if d.family_key in FAMILIES
        and d.confidence in ("V", "V-peer", "D")
        and d.neck_min_mm <= 24 <= d.neck_max_mm
    }
    assert expected and {c.label for c in res.candidates} == expected
    assert [c.rank for c in res.candidates] == list(range(1, len(expected) + 1))
    keys = [(c.risk, abs(c.oversize)) for c in res.candidates]
    assert all(r is not None for r, _ in keys) and keys == sorted(keys)
    for c in res.candidates:
        assert c.proximal.ok and c.distal is None
        assert c.proximal.status in ("sealed", "not sealed")
        assert c.oversize == pytest.approx(c.nominal_diameter_mm / res.neck_diameter_mm - 1)
        assert "circumference" in c.static and "contact_margin" in c.static
        assert c.proximal.stent_xy.shape == (10, 2) and c.proximal.aorta_xy.shape == (40, 2)
    assert [d for d, _, _ in calls] == list(range(1, len(expected) + 1))
    assert {t for _, t, _ in calls} == {len(expected)}

    paths = selection.write_selection_outputs(res, tmp_path)
    d = json.loads(paths["selection"].read_text())
    assert d["schema"] == "stent_pymunk.selection" and d["indicated"] is True
    assert [c["label"] for c in d["candidates"]] == [c.label for c in res.candidates]
    assert d["candidates"][0]["proximal"]["seal"]["sealed"] in (True, False)
    assert paths["candidates"].stat().st_size > 10_000
    assert paths["candidates"].read_bytes()[:4] == b"\x89PNG"
    table = selection.format_selection_table(res)
    assert res.candidates[0].label in table and "lowest risk" in table


def test_40mm_neck_no_device_indicated_with_reason(tmp_path):
    res = selection.select_devices(_tube_section(20.0))
    assert not res.indicated and res.candidates == ()
    assert "above the largest treated range" in res.reasons[0]
    table = selection.format_selection_table(res)
    assert "no device of the catalog is indicated" in table and res.reasons[0] in table
    paths = selection.write_selection_outputs(res, tmp_path)
    d = json.loads(paths["selection"].read_text())
    assert d["indicated"] is False and d["reasons"][0] == res.reasons[0]
    assert "candidates" not in paths


def test_parallel_jobs_give_the_same_result(neck24):
    res1, _ = neck24
    res2 = selection.select_devices(_tube_section(12.0), families=FAMILIES, jobs=2)
    assert res2.jobs == 2
    assert _numbers(res2) == _numbers(res1)


def test_bad_api_inputs():
    poly = _tube_section(12.0)
    with pytest.raises(InputError, match="jobs"):
        selection.select_devices(poly, jobs=0)
    with pytest.raises(InputError, match="quality"):
        selection.select_devices(poly, quality="best")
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
    # a centerline beside the tube: its planes cut the tube but enclose no centerline point
    (d / "beside.csv").write_text(
        "x_mm,y_mm,z_mm\n" + "\n".join(f"40.0,0.0,{z:.1f}" for z in range(61)) + "\n"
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
    with pytest.raises(InputError, match="--centerline"):
        selection.run_select_command(_parser().parse_args(["--mesh", "m.stl", "--proximal", "1"]))


def test_cli_mesh_input_writes_every_output(tube_files, tmp_path, capsys):
    out = tmp_path / "sel"
    argv = ["--mesh", str(tube_files / "tube.stl"), "--centerline", str(tube_files / "cl.csv")]
    argv += ["--proximal", "20", "--distal", "40", "--family", "endurant-ii", "--out", str(out)]
    argv += ["--stent-length", "150"]
    assert selection.run_select_command(_parser().parse_args(argv)) == 0
    cap = capsys.readouterr()
    assert "[1/1] Medtronic Endurant II" in cap.err and "risk" in cap.err
    assert "rank" in cap.out and "Endurant II" in cap.out
    for name in ("selection.json", "candidates.png", "anatomy.png"):
        assert (out / name).stat().st_size > 1000
    assert (out / "section_proximal.png").is_file() and (out / "section_distal.png").is_file()
    d = json.loads((out / "selection.json").read_text())
    (cand,) = d["candidates"]
    assert cand["nominal_diameter_mm"] == 28.0 and cand["distal"]["status"] in (
        "sealed",
        "not sealed",
    )
    assert d["input"]["proximal_s_mm"] == 20.0 and d["input"]["stent_length_mm"] == 150.0


def test_cli_section_file_input(tmp_path, capsys):
    poly = _tube_section(12.0)
    f = tmp_path / "neck.csv"
    f.write_text("x_mm,y_mm\n" + "\n".join(f"{x!r},{y!r}" for x, y in poly.tolist()) + "\n")
    out = tmp_path / "o"
    argv = ["--section", str(f), "--family", "excluder-c3", "--out", str(out), "--quiet"]
    assert selection.run_select_command(_parser().parse_args(argv)) == 0
    cap = capsys.readouterr()
    assert cap.err == "" and "Excluder" in cap.out
    d = json.loads((out / "selection.json").read_text())
    assert d["candidates"][0]["stent_circumference_mm"] == pytest.approx(28.5 * math.pi)
    assert not (out / "anatomy.png").exists()


@pytest.mark.skipif(not (DATA / "aorta.vtp").is_file(), reason="Saitta thoracic aorta not present")
def test_real_thoracic_aorta_end_to_end(tmp_path, capsys):
    out = tmp_path / "real"
    argv = ["--mesh", str(DATA / "aorta.vtp"), "--centerline", str(DATA / "parentCenterline.vtp")]
    argv += ["--proximal", "140", "--distal", "280", "--family", "endurant-ii"]
    argv += ["--out", str(out), "--quality", "fast"]
    assert selection.run_select_command(_parser().parse_args(argv)) == 0
    d = json.loads((out / "selection.json").read_text())
    assert d["neck_diameter_mm"] == pytest.approx(26.3, abs=0.2)  # docs/anatomy.md: 26.33
    assert d["indicated"] and d["candidates"][0]["nominal_diameter_mm"] == 32.0  # band 26-28
    assert d["candidates"][0]["risk"] is not None
    for name in ("candidates.png", "anatomy.png", "section_proximal.png", "section_distal.png"):
        assert (out / name).is_file()
    assert "[1/1]" in capsys.readouterr().err
