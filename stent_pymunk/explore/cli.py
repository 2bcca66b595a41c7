"""``stent-pymunk explore``: its arguments and the command that opens the window."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..engines import DEFAULT_ENGINE
from ..errors import InputError
from ..scenario import load_scene

__all__ = ["add_explore_arguments", "main", "run_explore_command"]


def add_explore_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``stent-pymunk explore`` to an argparse (sub)parser."""
    parser.add_argument(
        "scene", nargs="?", default=None, help="built-in scene name or scene .toml (default round)"
    )
    parser.add_argument("--out", help="folder the Save buttons write to (default out/explore)")
    parser.add_argument(
        "--steps-per-tick", type=int, help="simulation steps per redraw (default: adaptive)"
    )
    parser.add_argument(
        "--engine",
        default=DEFAULT_ENGINE,
        help=f"engine of the window (default {DEFAULT_ENGINE}; 'scene' keeps each scene's own)",
    )
    parser.add_argument(
        "--stent-diameter",
        type=float,
        help="the stent's free (nominal) diameter, mm (default: the scene's)",
    )


def run_explore_command(args: argparse.Namespace) -> int:
    """Run ``stent-pymunk explore`` from parsed arguments; returns the exit code."""
    return main(
        getattr(args, "scene", None),
        out_dir=getattr(args, "out", None),
        steps_per_tick=getattr(args, "steps_per_tick", None),
        engine=getattr(args, "engine", DEFAULT_ENGINE),
        stent_diameter_mm=getattr(args, "stent_diameter", None),
    )


def _interactive_backend() -> bool:
    """Whether matplotlib's current backend opens windows."""
    import matplotlib

    interactive: list[str]
    try:  # matplotlib >= 3.9
        from matplotlib.backends import BackendFilter, backend_registry

        interactive = backend_registry.list_builtin(BackendFilter.INTERACTIVE)
    except ImportError:  # pragma: no cover - matplotlib 3.8 (newer stubs lack the name)
        from matplotlib import rcsetup

        interactive = list(getattr(rcsetup, "interactive_bk", []))
    name = matplotlib.get_backend().lower()
    return name in {b.lower() for b in interactive} or name.startswith("module://")


def main(
    scene_name_or_path: str | None = None,
    *,
    out_dir: str | Path | None = None,
    steps_per_tick: int | None = None,
    engine: str | None = DEFAULT_ENGINE,
    stent_diameter_mm: float | None = None,
) -> int:
    """Open the explore window on a scene and block in ``plt.show()``; 0, or 2 on bad input.

    Without a display (a non-interactive matplotlib backend such as Agg) it says so on one
    line and returns 2 instead of opening nothing.
    """
    import matplotlib
    import matplotlib.pyplot as plt

    from .window import Explorer

    if not _interactive_backend():
        print(
            f"stent-pymunk: error: explore needs a display; matplotlib backend "
            f"{matplotlib.get_backend()!r} is not interactive (set DISPLAY, or MPLBACKEND to "
            "e.g. TkAgg or QtAgg)",
            file=sys.stderr,
        )
        return 2
    try:
        scene = load_scene(scene_name_or_path or "round")
        if stent_diameter_mm is not None:
            d = stent_diameter_mm
            if not (math.isfinite(d) and d > 0):
                raise InputError(f"--stent-diameter {d:g}: must be a finite number > 0 (mm)")
            scene = scene.replace(stent={"circumference_mm": math.pi * d})
        explorer = Explorer(
            scene,
            out_dir=out_dir,
            steps_per_tick=steps_per_tick,
            engine=None if engine == "scene" else engine,
        )
    except InputError as exc:
        print(f"stent-pymunk: error: {exc}", file=sys.stderr)
        return 2
    manager = explorer.fig.canvas.manager
    if manager is not None:
        manager.set_window_title(f"stent-pymunk explore: {scene.name}")
    plt.show()
    return 0
