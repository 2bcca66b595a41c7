"""Every ``stent-pymunk`` command shown in README.md and docs/selection.md runs as written.

The commands are taken from the pages' fenced ``bash`` blocks (continuation lines joined,
comments dropped) and run in a temporary folder that holds links to the repository's
``examples/`` and ``scenarios/`` and, where present, ``../shared/data`` (so every relative path
means what it means in a checkout, and default outputs such as ``out/blob`` land in the
temporary folder). The README's Python block runs too. ``explore`` needs a display and is left
out (its page, ``docs/explore.md``, is not read). The fast check: every input file a command
names exists.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, SHARED_DATA

#: Pages whose fenced bash blocks are run.
PAGES = ("README.md", "docs/selection.md")
#: Commands left out, with why.
EXCLUDED = {"explore": "opens an interactive window (needs a display)"}
#: The documented exit code of a command, when not 0 (none so far).
EXIT_CODES: dict[str, int] = {}
_INPUT_SUFFIXES = (".csv", ".vtp", ".vtk", ".stl", ".obj", ".ply", ".toml", ".nii.gz", ".nrrd")
_OUTPUT_FLAGS = ("--out",)
_FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def _commands(page: str, lang: str = "bash") -> list[str]:
    text = (REPO / page).read_text()
    out = []
    for m in _FENCE.finditer(text):
        if m.group(1) != lang:
            continue
        body = m.group(2).replace("\\\n", " ")
        for line in body.splitlines():
            line = line.split("  #")[0].strip()
            if line.startswith(("stent-pymunk ", "python -m stent_pymunk ")):
                out.append(line)
    return out


def _all_commands() -> list[tuple[str, str]]:
    return [(page, c) for page in PAGES for c in _commands(page)]


def _subcommand(cmd: str) -> str:
    words = shlex.split(cmd)
    return words[1] if words[0] == "stent-pymunk" else words[3]


def _inputs(cmd: str) -> list[str]:
    words = shlex.split(cmd)
    names = []
    for prev, w in zip(["", *words], words, strict=False):
        if prev in _OUTPUT_FLAGS:
            continue
        if w.lower().endswith(_INPUT_SUFFIXES):
            names.append(w)
    return names


def _needs_shared(cmd: str) -> bool:
    return "../shared/data" in cmd


def test_the_pages_show_commands():
    cmds = _all_commands()
    assert len(cmds) >= 10
    assert any(_subcommand(c) == "select" for _, c in cmds)


@pytest.mark.parametrize("page,cmd", _all_commands())
def test_every_input_a_command_names_exists(page, cmd):
    if _subcommand(cmd) in EXCLUDED:
        pytest.skip(EXCLUDED[_subcommand(cmd)])
    for name in _inputs(cmd):
        if name.startswith("../shared/data/"):
            path = SHARED_DATA / name.removeprefix("../shared/data/")
            if not SHARED_DATA.is_dir():
                pytest.skip(f"shared data absent: {SHARED_DATA}")
        else:
            path = REPO / name
        assert path.is_file(), f"{page}: {cmd!r} names {name}, which does not exist"


@pytest.fixture
def workdir(tmp_path) -> Path:
    """A folder where the pages' relative paths resolve as in a checkout."""
    w = tmp_path / "w"
    w.mkdir()
    for name in ("examples", "scenarios"):
        (w / name).symlink_to(REPO / name)
    if SHARED_DATA.is_dir():
        (tmp_path / "shared").mkdir()
        (tmp_path / "shared" / "data").symlink_to(SHARED_DATA)
    return w


def _run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True)


#: Each page command's run, once per session: a claim test reads the run of its command, and
#: two commands that differ only in their ``--out`` folder are one run (the same computation;
#: the folder itself is tested by tests/test_writes.py).
_RUNS: dict[str, subprocess.CompletedProcess] = {}


def _without_out(cmd: str) -> str:
    """The command without its ``--out FOLDER`` (the key of :data:`_RUNS`)."""
    words = shlex.split(cmd)
    keep = [
        w
        for i, w in enumerate(words)
        if w not in _OUTPUT_FLAGS and (i == 0 or words[i - 1] not in _OUTPUT_FLAGS)
    ]
    return shlex.join(keep)


def _run_command(cmd: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run a page's command as written (in ``cwd`` the first time; later calls reuse it)."""
    key = _without_out(cmd)
    if key not in _RUNS:
        _RUNS[key] = _run(_argv(cmd), cwd)
    return _RUNS[key]


def _argv(cmd: str) -> list[str]:
    words = shlex.split(cmd)
    if words[0] == "stent-pymunk":
        exe = Path(sys.executable).parent / "stent-pymunk"
        return [str(exe), *words[1:]]
    return [sys.executable, *words[1:]]


@pytest.mark.slow
@pytest.mark.parametrize("page,cmd", _all_commands())
def test_command_runs_as_written(page, cmd, workdir):
    sub = _subcommand(cmd)
    if sub in EXCLUDED:
        pytest.skip(EXCLUDED[sub])
    if _needs_shared(cmd) and not SHARED_DATA.is_dir():
        pytest.skip(f"shared data absent: {SHARED_DATA}")
    if sub == "centerline" or ("--mesh" in cmd and "--centerline" not in cmd):
        pytest.importorskip("vmtk", reason="computing a centerline needs VMTK")
    res = _run_command(cmd, workdir)
    want = EXIT_CODES.get(cmd, 0)
    assert res.returncode == want, f"{page}: {cmd}\n{res.stderr[-2000:]}"


@pytest.mark.slow
def test_readme_blob_claim_holds(workdir):
    # README: "a larger stent pushes the blob out (sealed)"
    (cmd,) = [c for c in _commands("README.md") if "pushes the blob out" in _line(c)]
    res = _run_command(cmd, workdir)  # the run of test_command_runs_as_written when it ran
    assert res.returncode == 0
    first = res.stdout.splitlines()[0]
    assert first.endswith("; sealed"), first


def _line(cmd: str) -> str:
    text = (REPO / "README.md").read_text()
    return next(line for line in text.splitlines() if line.startswith(cmd))


@pytest.mark.slow
def test_readme_python_example_runs(workdir):
    blocks = [m.group(2) for m in _FENCE.finditer((REPO / "README.md").read_text())]
    langs = [m.group(1) for m in _FENCE.finditer((REPO / "README.md").read_text())]
    code = [b for b, lang in zip(blocks, langs, strict=True) if lang == "python"]
    assert code, "README shows no Python example"
    for c in code:
        res = _run([sys.executable, "-c", c], workdir)
        assert res.returncode == 0, res.stderr[-2000:]
        assert "NOT FOR CLINICAL USE" in res.stdout
