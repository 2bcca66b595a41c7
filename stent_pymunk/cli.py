"""Command-line interface: a thin argparse layer over importable functions.

Exit codes: 0 success, 2 bad input (one line on stderr), 3 the simulation became
unstable (nothing is written).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from .engines import ENGINES, QUALITIES
from .errors import InputError, SimulationUnstable

__all__ = ["main", "build_parser"]

EXIT_OK, EXIT_INPUT, EXIT_UNSTABLE = 0, 2, 3


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage dump
        self.exit(EXIT_INPUT, f"stent-pymunk: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``stent-pymunk``."""
    p = _Parser(prog="stent-pymunk", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="simulate a scene; write result.json and final.png")
    r.add_argument("scene", help="built-in scene name, a scene .toml, or a result.json")
    r.add_argument("--engine", choices=list(ENGINES), help="default: the scene's")
    r.add_argument("--out", help="output folder (default: out/<scene name>)")
    r.add_argument("--dt", type=float, help="time step, s (default: from the stability bound)")
    r.add_argument("--quality", choices=list(QUALITIES))
    r.add_argument("--response", choices=["simple", "rigid", "nonrigid"], help="collision response")
    r.add_argument("--stent-circumference", type=float, help="override stent circumference, mm")
    r.add_argument("--force", action="store_true", help="run even above the stability bound")
    r.add_argument("--gif", action="store_true", help="also write expansion.gif")
    r.add_argument("--no-picture", action="store_true", help="do not write final.png")
    r.add_argument("--quiet", action="store_true")

    sub.add_parser("scenes", help="list the built-in scenes")

    from . import selection

    sel = sub.add_parser("select", help="rank catalog devices on a patient's landing zone")
    selection.add_select_arguments(sel)

    from . import explore

    e = sub.add_parser("explore", help="interactive 2D test environment (report 5.1)")
    explore.add_explore_arguments(e)

    c = sub.add_parser("criteria", help="static sizing criteria (report chapters 2-3)")
    c.add_argument("section", help="built-in scene name, scene .toml, or points file (.csv/.json)")
    c.add_argument("--stent-circumference", type=float, help="stent circumference, mm")
    c.add_argument("--stent-diameter", type=float, help="stent nominal diameter, mm")
    return p


def _scene_with_overrides(args):
    from .params import SimSettings
    from .scenario import load_scene

    scene = load_scene(args.scene)
    sim = scene.simulation
    changes = {}
    if args.engine:
        changes["engine"] = args.engine
    if args.dt is not None:
        changes["dt_s"] = args.dt
    if args.quality:
        changes["quality"] = args.quality
    if args.response:
        changes["collision_response"] = args.response
    if args.force:
        changes["stability_check"] = "force"
    if changes:
        scene = dataclasses.replace(scene, simulation=SimSettings(**{**sim.to_dict(), **changes}))
    if args.stent_circumference is not None:
        st = dataclasses.replace(scene.stent, circumference_mm=args.stent_circumference)
        scene = dataclasses.replace(scene, stent=st)
    return scene


def _cmd_run(args) -> int:
    from .simulation import simulate, write_outputs

    scene = _scene_with_overrides(args)
    out = Path(args.out) if args.out else Path("out") / scene.name
    result = simulate(scene, record=args.gif)
    paths = write_outputs(result, out, picture=not args.no_picture, gif=args.gif)
    if not args.quiet:
        seal = result.seal.to_dict() if result.seal is not None else {}
        verdict = {True: "sealed", False: "NOT sealed"}.get(seal.get("sealed"), "")
        print(
            f"{scene.name}: {result.engine} engine, {result.raw.status} after "
            f"{result.raw.steps} steps ({result.raw.sim_time_s:.2f} s simulated, "
            f"{result.wall_time_s:.2f} s wall); {verdict}"
        )
        for flag in result.flags:
            print(f"flag: {flag}")
        for key, path in paths.items():
            print(f"{key}: {path}")
    return EXIT_OK


def _cmd_scenes(_args) -> int:
    from .scenario import BUILTIN_SCENES

    for name, d in BUILTIN_SCENES.items():
        print(f"{name:12s} {d.get('description', '')}")
    return EXIT_OK


def _section_and_stent(source: str) -> tuple:
    """The aorta section of a points file, a scene or a built-in, and the scene's stent."""
    from . import geometry as geo
    from .engines.model import aorta_shape
    from .scenario import load_scene

    path = Path(source)
    if path.suffix.lower() == ".csv" or (
        path.suffix.lower() == ".json" and path.is_file() and "schema" not in path.read_text()
    ):
        return geo.read_points(path), None
    scene = load_scene(source)
    return aorta_shape(scene), scene.stent.circumference_mm


def _cmd_criteria(args) -> int:
    import math

    from . import geometry as geo
    from .criteria import format_criteria_table, static_criteria

    wall, stent_c = _section_and_stent(args.section)
    if args.stent_diameter is not None:
        stent_c = args.stent_diameter * math.pi
    if args.stent_circumference is not None:
        stent_c = args.stent_circumference
    if stent_c is None:
        raise InputError("criteria: give --stent-circumference or --stent-diameter (mm)")
    static = static_criteria(
        aorta_circumference_mm=geo.perimeter(wall),
        aorta_area_mm2=abs(geo.signed_area(wall)),
        stent_circumference_mm=stent_c,
    )
    print(format_criteria_table(static))
    return EXIT_OK


def _cmd_explore(args) -> int:
    from .explore import run_explore_command

    return run_explore_command(args)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``stent-pymunk``; returns the exit code."""
    args = build_parser().parse_args(argv)
    from .selection import run_select_command

    handlers = {
        "run": _cmd_run,
        "scenes": _cmd_scenes,
        "criteria": _cmd_criteria,
        "select": run_select_command,
        "explore": _cmd_explore,
    }
    try:
        return handlers[args.command](args)
    except InputError as exc:
        print(f"stent-pymunk: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except SimulationUnstable as exc:
        print(f"stent-pymunk: unstable: {exc}", file=sys.stderr)
        return EXIT_UNSTABLE
    except OSError as exc:
        print(f"stent-pymunk: error: {exc}", file=sys.stderr)
        return EXIT_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
