"""The bad-input corpus of issue 17 (``tests/corpus/``) through every command that accepts it.

Each entry must give exit 2, exactly one line on stderr, no traceback and no file written;
the mesh in metres must give the unit warning. Entries are text files in ``tests/corpus/``
and generated ones (:mod:`tests.corpus.make_corpus`).
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from stent_pymunk.cli import main

CORPUS = Path(__file__).resolve().parent / "corpus"
REPO = CORPUS.parent.parent
GOOD_SECTION = REPO / "examples" / "neck_round22.csv"
GOOD_CENTERLINE = REPO / "examples" / "aaa_neck45_cl.vtp"


def _load_maker():
    spec = importlib.util.spec_from_file_location("make_corpus", CORPUS / "make_corpus.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("corpus")
    _load_maker().make(out)
    return out


def _scene(f):
    return [["run", f, "--out", "{out}"], ["criteria", f, "--stent-diameter", "30"]]


def _points(f):
    return [
        ["criteria", f, "--stent-diameter", "30"],
        ["select", "--section", f, "--engine", "none", "--out", "{out}"],
        ["sizes", "--section", f, "--out", "{out}"],  # issue 28: refused before its banner
    ]


def _mesh(f):
    cl = str(GOOD_CENTERLINE)
    return [
        ["select", "--mesh", f, "--centerline", cl, "--proximal", "5", "--out", "{out}"],
        ["centerline", f, "--out", "{out}/cl.vtp"],
    ]


def _centerline(f):
    mesh = str(REPO / "examples" / "aaa_neck45.vtp")
    return [["select", "--mesh", mesh, "--centerline", f, "--proximal", "5", "--out", "{out}"]]


#: entry -> (where: 'corpus' tracked or 'gen' generated, command lines with {out} for --out)
ENTRIES: dict[str, tuple[str, list[list[str]]]] = {
    "nonutf8_points.csv": ("gen", _points("{f}")),
    "nonutf8_scene.toml": ("gen", _scene("{f}")),
    "nonutf8_catalog.toml": (
        "gen",
        [["select", "--section", str(GOOD_SECTION), "--catalog", "{f}", "--out", "{out}"]],
    ),
    "nonutf8_plan.toml": ("gen", [["sweep", "{f}", "--out", "{out}"]]),
    "nonutf8_centerline.csv": ("gen", _centerline("{f}")),
    "extra_columns_centerline.csv": ("corpus", _centerline("{f}")),
    "overflow_scene.toml": ("corpus", _scene("{f}")),
    "overflow_constant.toml": ("corpus", [["run", "{f}", "--out", "{out}"]]),
    "overflow_tmax.toml": ("corpus", [["run", "{f}", "--out", "{out}"]]),
    "overflow_points.csv": ("corpus", _points("{f}")),
    "huge_nodes.toml": ("corpus", _scene("{f}")),
    "huge_points.csv": ("gen", _points("{f}")),
    "tiny_dt.toml": ("corpus", [["run", "{f}", "--out", "{out}"]]),
    "self_intersecting.csv": ("corpus", _points("{f}")),
    "self_intersecting_scene.toml": ("corpus", _scene("{f}")),
    "extra_columns.csv": ("corpus", _points("{f}")),
    "tiny_polygon.csv": ("corpus", _points("{f}")),
    "rigid_string.toml": ("corpus", _scene("{f}")),
    "enum_case.toml": ("corpus", [["run", "{f}", "--out", "{out}"]]),
    "garbage_attributes.vtp": (
        "gen",
        [
            [
                "select",
                "--mesh",
                "{f}",
                "--centerline",
                str(GOOD_CENTERLINE),
                "--proximal",
                "5",
                "--out",
                "{out}",
            ]
        ],
    ),  # fmt: skip
    "bad_connectivity_centerline.vtp": ("gen", _centerline("{f}")),
    "nested_scene.toml": ("gen", _scene("{f}")),
    "nested_points.json": ("gen", [["criteria", "{f}", "--stent-diameter", "30"]]),
    "nested_plan.toml": ("gen", [["sweep", "{f}", "--out", "{out}"]]),
    "nested_catalog.toml": (
        "gen",
        [["select", "--section", str(GOOD_SECTION), "--catalog", "{f}", "--out", "{out}"]],
    ),
    # issue 28's hostile-user pass (the number of its table's defect)
    "crafted_counts.ply": ("gen", _mesh("{f}")),  # 1: VTK segfaulted
    "crafted_index.ply": ("gen", _mesh("{f}")),  # 1
    "crafted_ascii.ply": ("gen", _mesh("{f}")),  # 1: a ValueError traceback
    "crafted_count.stl": ("gen", _mesh("{f}")),
    "crafted_index.obj": ("gen", _mesh("{f}")),
    "bomb_label.nii.gz": ("gen", _mesh("{f}")),  # 2
    "third_field.csv": ("corpus", _points("{f}")),  # 4: select and sizes dropped the field
    "big_field.csv": ("gen", _points("{f}")),  # 5: _csv.Error traceback
    "nonutf8_points.json": ("gen", _points("{f}")),  # 6: UnicodeDecodeError in criteria
    "underscore_number.csv": ("corpus", _points("{f}")),  # 9: read as 11.0
    "string_numbers.json": ("corpus", _points("{f}")),  # 9: "10" taken as a number
    "long_centerline.csv": ("gen", _centerline("{f}")),  # 8
}

CASES = [
    pytest.param(name, i, id=f"{name}-{cmds[i][0]}")
    for name, (_, cmds) in ENTRIES.items()
    for i in range(len(cmds))
]


def _argv(name: str, i: int, generated: Path, out: Path) -> list[str]:
    where, cmds = ENTRIES[name]
    f = str((generated if where == "gen" else CORPUS) / name)
    return [a.format(f=f, out=out) for a in cmds[i]]


def _files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file()] if folder.exists() else []


def test_every_corpus_file_has_an_entry():
    tracked = {p.name for p in CORPUS.iterdir() if p.suffix in (".csv", ".toml", ".json")}
    assert tracked <= set(ENTRIES), sorted(tracked - set(ENTRIES))


@pytest.mark.parametrize(("name", "i"), CASES)
def test_corpus_entry_in_process(name, i, generated, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a default out/ would land here, and be seen
    out = tmp_path / "o"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no floating-point (or other) warning reaches the user
        rc = main(_argv(name, i, generated, out))
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("stent-pymunk: error: ")
    assert "Traceback" not in err
    assert _files(tmp_path) == []


def test_select_refuses_a_self_intersecting_section_as_run_does(generated, tmp_path, capsys):
    """One validator: ``select --section`` and ``run`` give the same reason for the same file."""
    reasons = []
    for name, i in (("self_intersecting.csv", 1), ("self_intersecting_scene.toml", 0)):
        assert main(_argv(name, i, generated, tmp_path / "o")) == 2
        reasons.append(capsys.readouterr().err.split(": ", 3)[-1])
    assert reasons[0] == reasons[1]
    assert reasons[0].startswith("self-intersecting; edge 0-1 crosses edge 2-3")


def _subprocess(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-W", "error::RuntimeWarning", "-m", "stent_pymunk", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
    )


def _assert_clean(proc: subprocess.CompletedProcess, cwd: Path) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert _files(cwd) == []


def test_corpus_entry_point_nonutf8_scene(generated, tmp_path):
    """One entry through the real entry point (the fast tier); all of them in the slow tier."""
    _assert_clean(
        _subprocess(_argv("nonutf8_scene.toml", 0, generated, tmp_path / "o"), tmp_path), tmp_path
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ENTRIES))
def test_corpus_entry_as_subprocess(name, generated, tmp_path):
    _assert_clean(_subprocess(_argv(name, 0, generated, tmp_path / "o"), tmp_path), tmp_path)


def test_metres_mesh_gets_one_unit_warning(generated, tmp_path):
    argv = [
        "select",
        "--mesh",
        str(generated / "metres_mesh.vtp"),
        "--centerline",
        str(generated / "metres_centerline.csv"),
        "--proximal",
        "0.03",
        "--engine",
        "none",
        "--out",
        str(tmp_path / "o"),
    ]
    proc = subprocess.run(
        [sys.executable, "-m", "stent_pymunk", *argv], capture_output=True, text=True, cwd=tmp_path
    )
    assert "Traceback" not in proc.stderr
    warn = [ln for ln in proc.stderr.splitlines() if "warning" in ln]
    assert len(warn) == 1, proc.stderr
    assert "looks like metres: coordinates x1000?" in warn[0]


# -- issue 28: the defects that are not one file through every command -----------------------


def test_section_step_and_tiny_stent_are_refused_with_their_limit(capsys, tmp_path):
    """Defects 8 and 10: ``--section-step 1e-9`` ran until killed; ``criteria
    --stent-diameter 1e-300`` printed 16 lines of numpy warnings and exited 0."""
    mesh, cl = str(REPO / "examples" / "aaa_neck45.vtp"), str(GOOD_CENTERLINE)
    cases = [
        ["select", "--mesh", mesh, "--centerline", cl, "--proximal", "5", "--section-step",
         "1e-9", "--engine", "none", "--out", str(tmp_path / "o")],
        ["criteria", str(GOOD_SECTION), "--stent-diameter", "1e-300"],
        ["criteria", str(GOOD_SECTION), "--stent-circumference", "1e300"],
    ]  # fmt: skip
    limits = ("--section-step", "stent diameter", "stent diameter")
    for argv, limit in zip(cases, limits, strict=True):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            assert main(argv) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line.startswith(f"stent-pymunk: error: {limit}")
    assert _files(tmp_path) == []


def test_devices_escapes_control_characters_of_the_catalog(generated, capsys):
    """Defect 12: ANSI escapes in a catalog string reached the terminal raw."""
    for fmt in ("table", "csv", "json"):
        assert (
            main(["devices", "--catalog", str(generated / "ansi_catalog.toml"), "--format", fmt])
            == 0
        )
        out = capsys.readouterr().out
        assert "\x1b" not in out
        assert ("\\u001b" if fmt == "json" else "\\x1b[31mEndurant") in out


def test_one_section_reader_for_every_command(generated, tmp_path, capsys):
    """Defect 4: the same file gets the same verdict, word for word, from every command."""
    reasons = set()
    for i in range(3):
        assert main(_argv("third_field.csv", i, generated, tmp_path / "o")) == 2
        reasons.add(capsys.readouterr().err.split(": ", 2)[-1])
    assert reasons == {
        "points_file third_field.csv: row 3 has 3 fields ('10,0,3.0'); the header x_mm,y_mm has 2\n"
    }
    from stent_pymunk import anatomy

    assert not hasattr(anatomy, "read_section_points")  # the second reader is gone


def test_label_map_checks_name_the_file_and_the_fault(tmp_path):
    """Defect 3 and issue 28 item 4: NaN (read as all lumen), inf, no lumen, bad spacing,
    a lumen cut off at the volume's side."""
    import nibabel
    import numpy as np

    from stent_pymunk.anatomy.label_map import read_label_map, surface_from_label
    from stent_pymunk.errors import InputError

    tube = np.zeros((12, 12, 8), np.float32)
    tube[4:8, 4:8, :] = 1.0
    nan = np.full_like(tube, np.nan)
    inf = tube.copy()
    inf[0, 0, 0] = np.inf
    cases = {
        "nan": (nan, 1.0, "NaN or inf voxels"),
        "inf": (inf, 1.0, "NaN or inf voxels"),
        "empty": (np.zeros_like(tube), 1.0, "no lumen label"),
        "spacing": (tube, 1e-5, "voxel spacing"),
    }
    for name, (vol, mm, msg) in cases.items():
        f = tmp_path / f"{name}.nii"
        nibabel.save(nibabel.Nifti1Image(vol, np.diag([mm, mm, mm, 1.0])), str(f))
        with pytest.raises(InputError, match=msg) as info:
            read_label_map(f)
        assert f.name in str(info.value)
    side = tube.copy()
    side[0:3, 5:7, 2:6] = 1.0  # a lumen that leaves through the x face
    f = tmp_path / "side.nii"
    nibabel.save(nibabel.Nifti1Image(side, np.eye(4)), str(f))
    with pytest.raises(InputError, match="touches the volume's side"):
        surface_from_label(read_label_map(f), label=1)
    f = tmp_path / "tube.nii"  # leaving through the two axial faces is how a neck is cropped
    nibabel.save(nibabel.Nifti1Image(tube, np.eye(4)), str(f))
    assert surface_from_label(read_label_map(f), label=1).n_triangles > 0


def test_compressed_label_map_is_counted_before_it_is_read(tmp_path):
    """Defect 2 and issue 28 item 3: the bytes a gzip stream inflates to are capped."""
    import gzip

    from stent_pymunk.anatomy.label_map import _check_inflation
    from stent_pymunk.errors import InputError

    data = gzip.compress(bytes(4 << 20))  # 4 MiB of zeros in 4 KiB
    with pytest.raises(InputError, match="inflate beyond"):
        _check_inflation(tmp_path / "x.nii.gz", data, False, 1 << 20, "the declared voxels")
    _check_inflation(tmp_path / "x.nii.gz", data, False, 5 << 20, "the declared voxels")


def test_self_crossing_polygon_near_the_node_limit_names_the_crossing():
    """Defect 7 (its time is measured by ``benchmarks/polygon_check.py``, not here)."""
    import numpy as np

    from stent_pymunk.errors import InputError
    from stent_pymunk.geometry import validate_polygon

    n = 19_000
    t = 2 * np.pi * (np.arange(n) + 0.5) / n
    bowtie = np.stack([12 * np.sin(t), 12 * np.sin(t) * np.cos(t)], axis=1)
    with pytest.raises(InputError, match=f"edge {n // 2 - 1}-{n // 2} crosses edge {n - 1}-0"):
        validate_polygon(bowtie, "bowtie")


def test_centerline_checks_out_before_any_work(tmp_path, capsys, monkeypatch):
    """Issue 28: ``centerline`` checked ``--out`` after 21 s of work."""
    import stent_pymunk.centerline as cl_mod

    def no_work(*a, **k):
        raise AssertionError("the surface was read before --out was checked")

    monkeypatch.setattr(cl_mod, "read_surface", no_work)
    mesh = str(REPO / "examples" / "aaa_neck45.vtp")
    (tmp_path / "d.vtp").mkdir()
    for out, why in (
        (tmp_path / "cl.csv", "must end in .vtp"),
        (tmp_path / "d.vtp", "is a folder"),
    ):
        assert main(["centerline", mesh, "--out", str(out)]) == 2
        assert why in capsys.readouterr().err
