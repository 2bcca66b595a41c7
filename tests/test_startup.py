"""Start-up: parsing any command's ``--help``, and ``scenes``, imports no heavy module.

What is checked is ``sys.modules`` in a fresh interpreter after each command, not a time
(the start-up time is measured by ``benchmarks/startup.py``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import pytest

from stent_pymunk.cli import build_parser

#: top-level packages that must not be imported by ``--help`` or ``scenes``
HEAVY = (
    "numpy",
    "scipy",
    "matplotlib",
    "PIL",
    "shapely",
    "pymunk",
    "vtk",
    "vtkmodules",
    "vmtk",
    "nibabel",
    "dask",
    "distributed",
    "pandas",
    "hypothesis",
)


#: the commands; a fresh interpreter runs them in this order and reports after each one
def _subcommands() -> list[str]:
    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return list(sub.choices)


COMMANDS = [["--help"], ["scenes"]] + [[c, "--help"] for c in _subcommands()]

_PROBE = """
import contextlib, io, json, sys
from stent_pymunk.cli import main
heavy = set(json.loads(sys.argv[1]))
report = []
for argv in json.loads(sys.argv[2]):
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    loaded = sorted({m.split(".")[0] for m in sys.modules} & heavy)
    report.append([argv, code, loaded])
print(json.dumps(report))
"""


@pytest.fixture(scope="module")
def report():
    r = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(HEAVY), json.dumps(COMMANDS)],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(r.stdout)


def test_every_command_is_probed(report):
    assert [argv for argv, _, _ in report] == COMMANDS
    assert all(code in (0, None) for _, code, _ in report)  # help and scenes succeed


@pytest.mark.parametrize("i", range(len(COMMANDS)), ids=[" ".join(c) for c in COMMANDS])
def test_no_heavy_module_imported(report, i):
    argv, _, loaded = report[i]
    assert loaded == [], f"stent-pymunk {' '.join(argv)} imported {loaded}"


def test_the_probe_sees_a_heavy_import():
    """The check can fail: the simulation's public names do import numpy."""
    code = "import sys; from stent_pymunk import simulate; print('numpy' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "True"


def test_package_names_stay_public():
    import stent_pymunk

    for name in stent_pymunk.__all__:
        assert getattr(stent_pymunk, name) is not None
    assert set(stent_pymunk.__all__) <= set(dir(stent_pymunk))
    with pytest.raises(AttributeError, match="no_such_name"):
        _ = stent_pymunk.no_such_name


@pytest.mark.slow  # four quasi-static simulations in a fresh interpreter
def test_a_quiet_json_select_without_pictures_imports_no_matplotlib_or_scipy(tmp_path):
    """The sizing runs, their residuals (the contact reactions' NNLS) and the JSON output
    need neither matplotlib nor scipy; the default pictures do need matplotlib."""
    from conftest import REPO

    argv = ["select", "--section", str(REPO / "examples" / "neck_round22.csv"), "--probes", "0"]
    argv += ["--no-picture", "--quiet", "--format", "json", "--out", str(tmp_path)]
    r = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(["matplotlib", "scipy"]), json.dumps([argv])],
        capture_output=True,
        text=True,
        check=True,
    )
    ((_, code, loaded),) = json.loads(r.stdout)
    assert code in (0, None)
    assert loaded == []
    assert (tmp_path / "selection.json").is_file()
