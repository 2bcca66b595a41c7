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
