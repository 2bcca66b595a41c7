"""Command-line interface: a thin argparse layer over importable functions.

Exit codes: 0 success, 2 bad input or an output that cannot be written (one line on stderr),
3 the simulation became unstable (nothing is written), 130 Ctrl-C, 143 SIGTERM.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib
import math
import sys
from pathlib import Path

from . import _io, _progress
from .engines import ENGINES, QUALITIES, SOLVERS
from .errors import InputError, SimulationUnstable
from .limits import MAX_STEPS

__all__ = ["main", "build_parser"]

EXIT_OK, EXIT_INPUT, EXIT_UNSTABLE = 0, 2, 3
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143  # 128 + SIGINT, 128 + SIGTERM


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage dump
        self.exit(EXIT_INPUT, f"stent-pymunk: error: {message}\n")


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows each option's default, unless its help already says it or it is a flag."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if (
            "default" in text
            or action.nargs == 0  # store_true and friends: the default is "off"
            or action.default in (None, argparse.SUPPRESS)
        ):
            return text
        return super()._get_help_string(action)


def _version_line() -> str:
    from importlib import metadata

    from . import __version__

    try:
        v = metadata.version("stent_pymunk")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        v = __version__
    commit = _io.git_commit()
    git = f" (git {commit[:12]}{'-dirty' if commit.endswith('-dirty') else ''})" if commit else ""
    return f"stent-pymunk {v}{git}, Python {sys.version.split()[0]}"


class _VersionAction(argparse.Action):
    """``--version``, computed only when asked (it runs git for the commit)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(_version_line())
        parser.exit(EXIT_OK)


#: The flags of ``run`` (``selection.cli._add_flags``); the 9th and 10th exclude each other.
# fmt: off
_RUN_FLAGS = (
    ("scene", None, "built-in scene name, a scene .toml, or a result.json"),
    ("--engine", {"choices": list(ENGINES), "help": "simulation engine (default: the scene's)"}),
    ("--out", None, "output folder (default: out/<scene name>)"),
    ("--dt", float, "time step, s (default: from the stability bound)"),
    ("--quality", {"choices": list(QUALITIES), "help": "speed-accuracy preset "
                   "(docs/performance.md); default: the scene's (balanced)"}),
    ("--solver", {"choices": list(SOLVERS),
                  "help": "physical time or statics (default: the scene's)"}),
    ("--probes", {"type": int, "default": 0, "metavar": "N",
                  "help": "N other starts, 0-3, as select"}),
    ("--response", {"choices": ["simple", "rigid", "nonrigid"],
                    "help": "collision response (default: the scene's)"}),
    ("--stent-circumference", float, "override stent circumference, mm (default: the scene's)"),
    ("--stent-diameter", float, "override the stent's free (nominal) diameter, mm: "
     "circumference = pi x diameter (default: the scene's)"),
    ("--force", {"action": "store_true", "help": "run even above the stability bound"}),
    ("--max-steps", {"type": float, "default": MAX_STEPS, "help": "refuse a run estimated above "
                     "this many steps of a 50-node scene (default %(default).0f; docs/limits.md)"}),
    ("--gif", {"action": "store_true", "help": "also write expansion.gif"}),
    ("--no-picture", {"action": "store_true", "help": "do not write final.png"}),
    ("--quiet", {"action": "store_true",
                 "help": "print nothing on success, and no progress bar"}),
)
# fmt: on


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``stent-pymunk``."""
    p = _Parser(prog="stent-pymunk", description=__doc__.splitlines()[0])
    p.add_argument("--version", action=_VersionAction, help="print the version and exit")
    p.add_argument("-v", "--verbose", action="count", default=0, help="log each step (-vv: debug)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add = functools.partial(sub.add_parser, formatter_class=_HelpFormatter)

    from .selection import cli as selection_cli

    r = add("run", help="simulate a scene; write result.json and final.png")
    selection_cli.add_flag_table(r, _RUN_FLAGS[:8])
    selection_cli.add_flag_table(r.add_mutually_exclusive_group(), _RUN_FLAGS[8:10])
    selection_cli.add_flag_table(r, _RUN_FLAGS[10:])

    add("scenes", help="list the built-in scenes")
    sel = add("select", help="IFU-first device sizing on a patient's landing zone")
    selection_cli.add_select_arguments(sel)
    dev = add("devices", help="list the catalog's device families, bands and sources")
    selection_cli.add_devices_arguments(dev)
    siz = add("sizes", help="sizing chart: one section simulated at a range of sizes")
    selection_cli.add_sizes_arguments(siz)

    from ._centerline_cli import add_centerline_arguments

    add_centerline_arguments(
        add("centerline", help="compute a centerline from a surface with VMTK")
    )

    from .explore.cli import add_explore_arguments

    add_explore_arguments(add("explore", help="interactive 2D test environment (report 5.1)"))

    from .sweep.cli import add_sweep_arguments

    sw = add("sweep", help="cohort study on Dask: patients x devices x uncertainty")
    add_sweep_arguments(sw)

    from .sizing.cli import add_criteria_arguments

    add_criteria_arguments(add("criteria", help="static sizing criteria (report ch. 3)"))
    return p


def _scene_with_overrides(args):
    from .params import SimSettings
    from .scenario import load_scene

    scene = load_scene(args.scene)
    flags = {"engine": args.engine, "dt_s": args.dt, "quality": args.quality, "solver": args.solver}
    flags |= {"collision_response": args.response, "stability_check": args.force and "force"}
    changes = {k: v for k, v in flags.items() if v is not None and v is not False}
    if changes:
        sim = SimSettings(**{**scene.simulation.to_dict(), **changes})
        scene = dataclasses.replace(scene, simulation=sim)
    circumference = args.stent_circumference
    if args.stent_diameter is not None:
        d = args.stent_diameter
        if not (math.isfinite(d) and d > 0):
            raise InputError(f"--stent-diameter {d:g}: must be a finite number > 0 (mm)")
        circumference = math.pi * d
    if circumference is not None:
        st = dataclasses.replace(scene.stent, circumference_mm=circumference)
        scene = dataclasses.replace(scene, stent=st)
    return scene


def _cmd_run(args) -> int:
    from ._progress import SimulationBar, bar_wanted
    from .simulation import check_run, simulate, write_outputs

    scene = _scene_with_overrides(args)
    if not (math.isfinite(args.max_steps) and args.max_steps >= 1):
        raise InputError(f"--max-steps {args.max_steps:g}: must be a finite number >= 1")
    if scene.aorta.shape == "points":  # one line when implausible in mm (docs/limits.md)
        from ._input import warn_units
        from .engines.model import aorta_shape

        warn_units(aorta_shape(scene))
    if not 0 <= args.probes <= 3:
        raise InputError(f"--probes {args.probes}: must be an integer in 0..3")
    check_run(scene, max_steps=args.max_steps)  # bounded work, before any folder is made
    if args.out:
        out = _io.prepare_output_dir(args.out)
    else:  # out/<sanitised scene name>, and it must stay inside out/ (no symlink out of it)
        out = _io.prepare_output_dir(_io.default_out_dir(scene.name), root="out")
    with SimulationBar(scene.name, 1, enabled=bar_wanted(args.quiet)) as bar:
        result = simulate(
            scene,
            record=args.gif,
            progress=bar.run_step if bar.enabled else None,
            max_steps=args.max_steps,
        )
    if args.probes:
        from .simulation import probe_result

        result.extra["probes"] = probe_result(result, args.probes, max_steps=args.max_steps)
    result.extra["provenance"] = _io.provenance(_run_inputs(args.scene, scene))
    if not args.quiet:  # the answer first, then the files (final.png takes longer than the run)
        verdict = result.verdict_text
        verdict = f"verdict {verdict} ({result.no_verdict})" if result.no_verdict else verdict
        print(
            f"{scene.name}: {result.engine} engine, {scene.simulation.quality} quality, "
            f"{result.raw.status} after "
            f"{result.raw.steps} steps ({result.raw.sim_time_s:.2f} s simulated, "
            f"{result.wall_time_s:.2f} s wall); {verdict}"
        )
        for flag in result.flags:
            print(f"flag: {flag}")
        if probes := result.extra.get("probes"):
            low = probes["lowest_energy"]
            print(f"start ({probes['light']['colour']}): {probes['light']['reason']}")
            if low["status"] != result.verdict:  # the lowest minimum has another verdict
                print(f"lower-energy minimum from start '{low['label']}': {low['status']}")
        sys.stdout.flush()
    paths = write_outputs(result, out, picture=not args.no_picture, gif=args.gif)
    if not args.quiet:
        for key, path in paths.items():
            print(f"{key}: {path}")
    return EXIT_OK


def _run_inputs(source: str, scene) -> dict:
    """The input files of a run: the scene file and the aorta's points file, if any."""
    inputs: dict = {"scene": source if Path(source).is_file() else None}
    pf = scene.aorta.points_file
    if pf:
        p = Path(pf)
        inputs["aorta_points"] = (
            p if p.is_absolute() or not scene.base_dir else Path(scene.base_dir) / p
        )
    return inputs


def _cmd_scenes(_args) -> int:
    from .scenario import BUILTIN_SCENES

    for name, d in BUILTIN_SCENES.items():
        print(f"{name:12s} {d.get('description', '')}")
    return EXIT_OK


def _cmd_centerline(args) -> int:
    from ._centerline_cli import check_out

    check_out(args.out)  # before VMTK's work, not after it
    from .centerline import run_centerline_command

    return run_centerline_command(args)


def _lazy(module: str, name: str):
    """The handler ``module.name``, imported only when its command runs."""
    return lambda args: getattr(importlib.import_module(module, __package__), name)(args)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``stent-pymunk``; returns the exit code."""
    args = build_parser().parse_args(argv)
    _io.install_signal_handlers()  # SIGTERM unwinds, so temporary files are removed
    _io.set_command_line(["stent-pymunk", *(sys.argv[1:] if argv is None else argv)])
    _progress.configure_logging(args.verbose, quiet=getattr(args, "quiet", False))
    from .selection.cli import run_devices_command, run_select_command, run_sizes_command
    from .sizing.cli import run_criteria_command

    handlers = {
        "run": _cmd_run,
        "scenes": _cmd_scenes,
        "criteria": run_criteria_command,
        "select": run_select_command,
        "devices": run_devices_command,
        "sizes": run_sizes_command,
        "explore": _lazy(".explore", "run_explore_command"),
        "centerline": _cmd_centerline,
        "sweep": _lazy(".sweep.cli", "run_sweep_command"),
    }
    try:
        return handlers[args.command](args)
    except InputError as exc:
        print(f"stent-pymunk: error: {_io.escape_controls(str(exc))}", file=sys.stderr)
        return EXIT_INPUT
    except SimulationUnstable as exc:
        print(f"stent-pymunk: unstable: {exc}", file=sys.stderr)
        return EXIT_UNSTABLE
    except OSError as exc:
        print(f"stent-pymunk: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("stent-pymunk: interrupted (Ctrl-C); earlier outputs are intact", file=sys.stderr)
        return EXIT_INTERRUPTED
    except _io.Terminated:
        print("stent-pymunk: terminated (SIGTERM); earlier outputs are intact", file=sys.stderr)
        return EXIT_TERMINATED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
