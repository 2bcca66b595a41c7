"""Shared helpers of the scenario scripts: command line, quick mode, running and saving.

Every script in this folder is run as ``python scenarios/<script>.py [--out DIR]
[--engine reference|pymunk] [--quick] [--images]`` and writes its files into
``scenarios/out/<script name>/`` (git-ignored by the ``out/`` pattern) unless ``--out``
says otherwise. ``--quick`` shortens the runs (fast time step, ``t_max_s`` of
:data:`QUICK_T_MAX_S`) so the test suite can run every script in a few seconds;
``--images`` also refreshes the small pictures under ``scenarios/images/`` that
``scenarios/README.md`` links to.

Nothing here reads ``../shared/data``: the scenes are the package's built-in scenes and
the points file that sits next to the scripts.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

SCENARIOS_DIR = Path(__file__).resolve().parent
REPO_ROOT = SCENARIOS_DIR.parent
IMAGES_DIR = SCENARIOS_DIR / "images"
DEFAULT_OUT_ROOT = SCENARIOS_DIR / "out"

# Use the package of this checkout. A script is started as ``python scenarios/x.py``, so
# sys.path[0] is scenarios/, not the repository root; with a stale editable install the
# package can then resolve to an empty namespace package.
if (REPO_ROOT / "stent_pymunk" / "__init__.py").is_file() and str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

import stent_pymunk as sp  # noqa: E402
from stent_pymunk import render  # noqa: E402

#: Simulated time of a ``--quick`` run, s. The blob runs are decided well before 15 s
#: with the reference engine (the full runs settle after 32-40 s with the same verdicts).
QUICK_T_MAX_S = 15.0
#: Default engine: the numpy reference engine of the committed code.
DEFAULT_ENGINE = "reference"
#: Pictures: one panel is PANEL_IN x PANEL_IN inches at DPI dots per inch.
PANEL_IN = 4.0
DPI = 75


def parse_args(
    name: str,
    description: str,
    argv: Sequence[str] | None = None,
    add_arguments: Callable[[argparse.ArgumentParser], None] | None = None,
) -> argparse.Namespace:
    """Parse the common options; ``args.out`` is a Path (default ``scenarios/out/<name>``).

    ``add_arguments(parser)``, when given, adds a script's own options.
    """
    p = argparse.ArgumentParser(prog=f"scenarios/{name}.py", description=description)
    if add_arguments is not None:
        add_arguments(p)
    p.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT_ROOT / name,
        help=f"output folder (default: scenarios/out/{name})",
    )
    p.add_argument(
        "--engine",
        choices=("reference", "pymunk"),
        default=DEFAULT_ENGINE,
        help=f"simulation engine (default: {DEFAULT_ENGINE})",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"short runs for tests: quality 'fast', t_max_s <= {QUICK_T_MAX_S:g} s",
    )
    p.add_argument(
        "--images",
        action="store_true",
        help="also write the small README pictures into scenarios/images/",
    )
    args = p.parse_args(argv)
    args.name = name
    return args


def prepare(scene: sp.Scene, args: argparse.Namespace) -> sp.Scene:
    """The scene with the chosen engine and, with ``--quick``, shortened run settings."""
    sim = dataclasses.replace(scene.simulation, engine=args.engine)
    if args.quick:
        sim = dataclasses.replace(
            sim, quality="fast", t_max_s=min(sim.t_max_s, QUICK_T_MAX_S), record_every_s=None
        )
    return dataclasses.replace(scene, simulation=sim)


def with_stent(scene: sp.Scene, circumference_mm: float) -> sp.Scene:
    """The scene with another stent rest circumference, mm."""
    stent = dataclasses.replace(scene.stent, circumference_mm=float(circumference_mm))
    return dataclasses.replace(scene, stent=stent)


def run(scene: sp.Scene, args: argparse.Namespace) -> sp.SimulationResult:
    """Simulate ``scene`` with the command line's engine and print a one-line summary."""
    result = sp.simulate(scene, engine=args.engine)
    print(f"  {describe(result)}")
    return result


def describe(result: sp.SimulationResult) -> str:
    """One line: scene, stent, how the run ended and the seal verdict."""
    seal = render.seal_summary(result.seal) or "no seal analysis"
    return (
        f"{result.scene.name}: {result.scene.stent.circumference_mm:g} mm stent, "
        f"{result.engine}, {result.raw.status} after {result.raw.sim_time_s:.1f} s simulated "
        f"({result.wall_time_s:.1f} s wall) -> {seal}"
    )


def label(result: sp.SimulationResult) -> str:
    """Short panel title: scene and stent."""
    return f"{result.scene.name}, {result.scene.stent.circumference_mm:g} mm stent"


def case(result: sp.SimulationResult, title: str | None = None) -> dict:
    """A panel for :func:`stent_pymunk.render.plot_poses_side_by_side`."""
    return {
        "wall_xy": result.aorta_xy,
        "stent_xy": result.stent_xy,
        "seal": result.seal,
        "label": title or label(result),
        "wall_initial_xy": result.model.aorta.init_xy,
        "stent_initial_xy": result.model.stent.init_xy,
    }


def picture_size(n_panels: int, ncols: int | None = None) -> tuple[int, int]:
    """Pixel size ``(width, height)`` of :func:`write_panels`' PNG for ``n_panels``."""
    ncols = min(n_panels, 4) if ncols is None else ncols
    nrows = -(-n_panels // ncols)
    return round(PANEL_IN * ncols * DPI), round(PANEL_IN * nrows * DPI)


def write_panels(
    path: Path, cases: Sequence[dict], *, title: str | None = None, ncols: int | None = None
) -> Path:
    """Write the poses side by side (one panel per case) at the scripts' size and dpi."""
    return render.plot_poses_side_by_side(
        path, list(cases), title=title, ncols=ncols, panel_size=(PANEL_IN, PANEL_IN), dpi=DPI
    )


def save_result(result: sp.SimulationResult, out_dir: Path) -> dict[str, Path]:
    """``result.json`` and the package's ``final.png`` of one run in ``out_dir``."""
    return sp.write_outputs(result, out_dir, picture=True, gif=False)


def publish(png: Path, args: argparse.Namespace, name: str | None = None) -> Path | None:
    """With ``--images``, save a small copy of ``png`` as ``scenarios/images/<name>.png``."""
    if not args.images:
        return None
    from PIL import Image

    IMAGES_DIR.mkdir(parents=True, exist_ok=True)
    dest = IMAGES_DIR / f"{name or args.name}.png"
    # a 64-colour palette keeps the committed pictures well under 100 kB
    with Image.open(png) as im:
        im.convert("RGB").quantize(colors=64).save(dest, optimize=True)
    return dest


def finish(args: argparse.Namespace, written: Sequence[Path]) -> int:
    """Print where the files went; returns the exit code 0."""
    print(f"wrote {len(written)} file(s) to {args.out}:")
    for p in written:
        print(f"  {p}")
    return 0


def start(args: argparse.Namespace, what: str) -> None:
    """Print what the script is about to do."""
    mode = "quick" if args.quick else "full"
    print(f"{args.name}: {what} ({args.engine} engine, {mode} runs)")
    args.out.mkdir(parents=True, exist_ok=True)


def initial_case(result: sp.SimulationResult) -> dict:
    """A panel of the initial pose (crimped stent in the undeformed aorta)."""
    return {
        "wall_xy": result.model.aorta.init_xy,
        "stent_xy": result.model.stent.init_xy,
        "label": f"{result.scene.name}: initial pose (crimped stent)",
    }


def run_single(name: str, scene: sp.Scene, what: str, argv: Sequence[str] | None = None) -> int:
    """Run one scene: ``result.json``, ``final.png`` and ``<name>.png`` (initial | final)."""
    args = parse_args(name, what, argv)
    start(args, what)
    result = run(prepare(scene, args), args)
    written = list(save_result(result, args.out).values())
    png = write_panels(
        args.out / f"{name}.png",
        [initial_case(result), case(result, f"{label(result)}: final pose")],
        ncols=2,
    )
    written.append(png)
    published = publish(png, args)
    if published:
        written.append(published)
    return finish(args, written)


def cli(main: Callable[[], int]) -> int:
    """Run a script's ``main`` with the exit codes of ``stent-pymunk``.

    0 success; 2 bad input (one line on stderr); 3 the simulation became unstable.
    """
    try:
        return main()
    except sp.InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except sp.SimulationUnstable as exc:
        print(f"unstable: {exc}", file=sys.stderr)
        return 3
