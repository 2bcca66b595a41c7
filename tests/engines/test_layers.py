"""Architecture guards of the engines package (issue 14): no import circle, no sizing,
selection or rendering inside ``engines/``, and the registry imports no engine eagerly."""

from __future__ import annotations

import ast
import subprocess
import sys

from conftest import REPO

ENGINES_DIR = REPO / "stent_pymunk" / "engines"
#: Package modules ``engines/`` must never import (sizing, selection, rendering, the app).
FORBIDDEN = {"selection", "render", "sealing", "catalog", "explore", "simulation", "cli"}
#: Imported by name only until the sizing split lands (``laws/``); the lead re-points it.
TRANSITIONAL = {"criteria"}


def _imports(path):
    """(level, module) of every import in a file, function-local ones included."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.module:
                out.append((node.level, node.module))
            else:  # ``from .. import geometry``
                out += [(node.level, a.name) for a in node.names]
        elif isinstance(node, ast.Import):
            out += [(0, a.name) for a in node.names]
    return out


def test_engines_import_nothing_from_sizing_selection_or_rendering():
    for path in ENGINES_DIR.glob("*.py"):
        for level, mod in _imports(path):
            top = mod.split(".")[0]
            if level == 2 or mod.startswith("stent_pymunk."):
                name = top if level == 2 else mod.split(".")[1]
                assert name not in FORBIDDEN, (path.name, mod)
                assert name in TRANSITIONAL | {"errors", "geometry", "params", "physio", "units"}, (
                    path.name,
                    mod,
                )


def test_no_engine_module_imports_its_implementations_back():
    # base.py, _run.py and model.py are the interface: they import no engine
    # implementation (only the registry's get_engine does, when asked).
    for name in ("base.py", "_run.py", "model.py"):
        mods = {m for lvl, m in _imports(ENGINES_DIR / name) if lvl == 1}
        assert not mods & {"reference", "pymunk_engine", "adapter"}, (name, mods)


def test_registry_loads_no_engine_until_asked():
    code = (
        "import sys, stent_pymunk.engines as e; "
        "names = ('pymunk', 'stent_pymunk.engines.reference', 'stent_pymunk.engines.pymunk_');"
        "print(sorted(m for m in sys.modules if m.startswith(names)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
