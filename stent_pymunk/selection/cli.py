"""The ``select``, ``devices`` and ``sizes`` commands: argument parsing and printing only.

Over 700 lines as one family: the three commands' argument builders and handlers.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import _io
from .._input import warn_diameter, warn_units
from ..errors import InputError
from ..limits import MAX_SECTIONS, MIN_SECTION_STEP_MM, PLAUSIBLE_NECK_MM
from ..sizing.inputs import CALCIFICATION_GRADES, REGIONS, PatientAnatomy
from .options import ENGINES, NECK_MEASURES, QUALITIES, RunOptions

__all__ = [
    "FORMATS",
    "add_run_options",
    "run_options",
    "add_select_arguments",
    "run_select_command",
    "add_devices_arguments",
    "run_devices_command",
    "add_sizes_arguments",
    "run_sizes_command",
]

#: Output formats of ``select``, ``criteria`` and ``devices``.
FORMATS: tuple[str, ...] = ("table", "csv", "json")

#: CLI flag -> PatientAnatomy field.
_ANATOMY_FLAGS: dict[str, str] = {
    "neck_length": "neck_length_mm",
    "infrarenal_angle": "infrarenal_angle_deg",
    "suprarenal_angle": "suprarenal_angle_deg",
    "conicity": "conicity_pct",
    "focal_bulge": "focal_bulge_mm",
    "wall_thickness": "wall_thickness_mm",
    "outer_diameter": "outer_diameter_mm",
    "thrombus": "thrombus_pct",
    "calcification": "calcification",
    "iliac_diameter": "iliac_diameter_mm",
    "iliac_seal_length": "iliac_seal_length_mm",
    "access_diameter": "access_diameter_mm",
    "region": "region",
    "sigma_mm": "sigma_mm",
    "repeat_mm": "repeat_mm",
    "pulse_pressure": "pulse_pressure_mmhg",
    "ep": "ep_kpa",
}


#: ``select``'s landing-zone and patient flags: ``(flags, type, help)`` or a dict of keywords.
# fmt: off
_MESH_FLAGS = (
    (("--mesh", "--label-map"), None, "lumen surface (.vtp .vtk .stl .obj .ply) or label map, mm"),
    ("--centerline", None,
     "centerline (.vtp/.vtk polyline or .csv x_mm,y_mm,z_mm); default: computed with VMTK"),
    ("--centerline-branch", {"type": int, "default": 0, "help": "line cell to use (default 0)"}),
    ("--neck-end", float, "arc length of the distal end of the neck, mm (default: the 10 %% "
     "rule on sections normal to the smoothed centerline, or the bend the sac starts at; "
     "docs/anatomy.md)"),
    ("--section-step",
     {"type": float, "default": 5.0, "help": "spacing of the neck sections, mm (default 5)"}),
    ("--proximal", float, "arc length of the proximal (neck) plane, mm (default: the lowest "
     "renal artery's inferior edge, found on the centerline network; required without renal "
     "branches)"),
    ("--distal", float, "arc length of the distal (iliac) plane, mm"),
    ("--landmarks", None, "Slicer .mrk.json fiducials 'lowest renal', 'bifurcation' "
     "(docs/input.md); the lowest renal gives the proximal plane when --proximal is not given"),
    ("--reverse-centerline", {"action": "store_true", "help": "arc length 0 at the other end"}),
)
#: The segments of a label map (docs/tissue.md, "From a label map").
_SEGMENT_FLAGS = (
    ("--segment", None, "the lumen (default: every nonzero voxel)"),
    ("--thrombus-segment", None, "thrombus: fills the thrombus light"),
    ("--calcium-segment", None, "calcium: fills the calcification light"),
    ("--thrombus-modulus", float, "thrombus compressive modulus, kPa, of the seal-zone runs (no "
     "sourced default: without it the thrombus is simulated as plain wall)"),
)
_PATIENT_FLAGS = (
    ("--neck-length", float, "neck length, mm (lowest renal to sac; default: from the mesh, "
     "else not assessed)"),
    ("--landing-length", {"type": float, "dest": "neck_length", "help": argparse.SUPPRESS}),
    ("--infrarenal-angle", float, "neck-to-sac angle, degrees"),
    ("--suprarenal-angle", float, "suprarenal-to-neck angle, degrees"),
    ("--conicity", float, "D_area change over 10-15 mm, %% (+ = widening distally)"),
    ("--focal-bulge", float, "largest focal D excess in the seal zone, mm"),
    ("--wall-thickness", float, "aortic wall thickness, mm (for outer-wall IFUs)"),
    ("--outer-diameter", float, "measured outer-wall neck diameter, mm"),
    ("--thrombus", float, "thrombus in the seal zone, %% circumference"),
    ("--calcification", {"choices": CALCIFICATION_GRADES, "help": "seal-zone calcium"}),
    ("--iliac-diameter", float, "iliac landing diameter, mm (lumen)"),
    ("--iliac-seal-length", float, "iliac seal length, mm"),
    ("--access-diameter", float, "smallest access-vessel diameter, mm"),
    ("--region", {"choices": REGIONS, "help": "anatomical region of the sections"}),
    ("--sigma-mm", {"type": float, "default": 2.0,
                    "help": "diameter measurement uncertainty, mm (default: %(default)s)"}),
    ("--repeat-mm", float, "repeat-measurement interval D +/- this of the oversizing light, mm, "
     "in (0, --sigma-mm] (default: 1, or --sigma-mm when smaller)"),
)
_CATALOG_FLAGS = (
    ("--catalog", None, "device catalog TOML (default: the packaged one)"),
    ("--family", {"action": "append", "help": "restrict to this device family key (repeatable)"}),
    ("--include-unverified",
     {"action": "store_true", "help": "also assess catalog rows tagged R (recalled, unverified)"}),
    ("--neck-measure", {"choices": list(NECK_MEASURES), "default": "area", "help":
                        "section diameter used as the neck diameter (default: %(default)s)"}),
)
_OUTPUT_FLAGS = (
    ("--format", {"choices": FORMATS, "default": "table",
                  "help": "stdout format (default: %(default)s)"}),
    ("--out", {"default": str(Path("out") / "select"),
               "help": "output folder (default: %(default)s)"}),
    ("--no-picture", {"action": "store_true", "help": "do not write the pictures"}),
    ("--report", {"action": "store_true", "help": "also write report.html (self-contained "
                  "planning page) with the sizing chart (sizes.csv, sizes.png; one more "
                  "simulation per oversize step)"}),
    ("--seal-zone", {"nargs": "?", "type": float, "const": 20.0, "metavar": "LENGTH_MM",
                     "help": "mesh input: simulate each device size in slices every 2 mm over "
                     "LENGTH_MM (default 20) below --proximal (calibrated set without --ep: at "
                     "both Ep ends, the shorter seal reported); seal-length light, "
                     "seal_zone.json, seal_map_*.png"}),
    ("--quiet", {"action": "store_true", "help": "no progress bar or lines"}),
)
# fmt: on


def add_flag_table(group, table) -> None:
    """Add a table of flags (:data:`_MESH_FLAGS`) to an argument group."""
    for flags, *spec in table:
        flags = (flags,) if isinstance(flags, str) else flags
        kw = spec[0] if isinstance(spec[0], dict) else {"type": spec[0], "help": spec[1]}
        group.add_argument(*flags, **{k: v for k, v in kw.items() if v is not None})


def add_select_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``stent-pymunk select`` to ``parser``; returns it."""
    add_flag_table(parser.add_argument_group("landing zone from a mesh"), _MESH_FLAGS)
    title = "segments of a label map: a .seg.nrrd name or a label value"
    add_flag_table(parser.add_argument_group(title), _SEGMENT_FLAGS)
    f = parser.add_argument_group("landing zone from section files")
    f.add_argument("--section", help="proximal (neck) section CSV (x_mm,y_mm), lumen")
    f.add_argument("--distal-section", help="distal (iliac) section CSV (x_mm,y_mm), lumen")
    _add_patient_arguments(parser)
    add_flag_table(parser, _CATALOG_FLAGS)
    add_run_options(parser, ENGINES, probes=True)
    add_flag_table(parser, _OUTPUT_FLAGS)
    return parser


#: RunOptions field -> its flag (the library names fields; the CLI says flags).
_RUN_FLAGS: dict[str, str] = {
    "engine": "--engine",
    "quality": "--quality",
    "solver": "--solver",
    "parameter_set": "--parameter-set",
    "ep_kpa": "--ep",
    "pulse_pressure_mmhg": "--pulse-pressure",
    "jobs": "--jobs",
    "probes": "--probes",
    "warm_start": "--no-warm-start",
}


def _add_patient_arguments(parser: argparse.ArgumentParser) -> None:
    """The patient inputs of ``select`` (``--ep`` and ``--pulse-pressure``: run options)."""
    title = "patient inputs (each optional: a missing one is 'not assessed', never a pass)"
    add_flag_table(parser.add_argument_group(title), _PATIENT_FLAGS)


# fmt: off
_RUN_OPTION_FLAGS = (
    ("--quality", {"choices": list(QUALITIES), "default": "fast", "help": "speed-accuracy "
                   "preset of the simulations (docs/performance.md; default: %(default)s)"}),
    ("--jobs", {"type": int, "default": 1,
                "help": "parallel simulations, 0 = all cores (default: 1)"}),
    ("--parameter-set", {"choices": ["calibrated", "report"], "default": "calibrated",
                         "help": "simulation parameters: calibrated (wall from Ep, both ends of "
                         "40-313 kPa without --ep, quasi-static solve; docs/calibration.md) or "
                         "report (Table 5.1 tuning, physical time) (default: %(default)s)"}),
    ("--solver", {"choices": ["dynamic", "quasi_static"], "help": "solver of the runs (default: "
                  "quasi_static for the calibrated set, dynamic for the report set)"}),
    ("--ep", float, "the patient's aortic Ep, kPa (default: a range)"),
    ("--pulse-pressure", float, "pulse pressure, mmHg (default 40)"),
    ("--no-warm-start", {"dest": "warm_start", "action": "store_false", "help": "start every "
                         "run crimped (default: a size's Ep 313 kPa run continues from its Ep "
                         "40 kPa equilibrium where the wall holds it all round; "
                         "docs/selection.md)"}),
)
_PROBE_FLAGS = (
    ("--probes", {"type": int, "default": 3, "choices": range(4), "metavar": "N",
                  "help": "uniqueness probes: repeat each simulation from N other starts, 0-3; "
                  "an amber light when the verdict depends on the start (docs/selection.md; "
                  "default: 3)"}),
    ("--no-probes", {"dest": "probes", "action": "store_const", "const": 0, "help": "--probes 0"}),
)
# fmt: on


def add_run_options(parser: argparse.ArgumentParser, engines, *, probes: bool = False):
    """The :class:`~.options.RunOptions` flags of ``select`` and ``sizes`` (:func:`run_options`)."""
    g = parser.add_argument_group("simulations")
    none = "; none = no simulation" * ("none" in engines)
    help_ = f"simulation engine{none} (default: %(default)s)"
    g.add_argument("--engine", choices=list(engines), default="pymunk", help=help_)
    add_flag_table(g, _RUN_OPTION_FLAGS + (_PROBE_FLAGS if probes else ()))
    return parser


def run_options(args: argparse.Namespace) -> RunOptions:
    """The :class:`~.options.RunOptions` of the flags of :func:`add_run_options`, checked once.

    The report set has no Ep: ``--ep`` and ``--pulse-pressure`` then stay with the patient
    inputs only. A refused value names its flag.
    """
    jobs = args.jobs
    if jobs is None or jobs < 0:
        raise InputError(f"--jobs {jobs}: must be >= 0 (0 = all cores)")
    report = args.parameter_set == "report"
    try:
        return RunOptions(
            engine=args.engine,
            quality=args.quality,
            solver=args.solver,
            parameter_set=args.parameter_set,
            ep_kpa=None if report else args.ep,
            pulse_pressure_mmhg=None if report else args.pulse_pressure,
            jobs=jobs or (os.cpu_count() or 1),
            probes=getattr(args, "probes", 0),
            warm_start=args.warm_start,
        )
    except InputError as exc:
        msg = str(exc)
        for field, flag in _RUN_FLAGS.items():
            msg = msg.replace(f"{field} =", f"{flag} =")
        raise InputError(msg) from None


def _run_head(opts: RunOptions, n_runs: int | None = None) -> str:
    """What a command simulates: engine, quality, parameters, solver, runs and Ep, in words."""
    if opts.engine == "none":
        return "no simulation (--engine none)"
    base = f"{opts.engine} engine, {opts.quality} quality"
    solve = "quasi-static" if opts.run_solver == "quasi_static" else "physical time"
    eps = opts.ep_list_kpa
    runs = f"{'one' if len(eps) == 1 else 'two'} simulation{'s' * (len(eps) > 1)} per distinct size"
    runs = runs if n_runs is None else f"{n_runs} simulations"
    if opts.parameter_set == "report":
        return f"{base}, report parameters, {solve} ({runs})"
    at = f"at Ep {eps[0]:g} kPa" if len(eps) == 1 else f"at Ep {eps[0]:g} and {eps[1]:g} kPa"
    at += "" if opts.ep_kpa is not None else ": Ep not given"
    return f"{base}, calibrated parameters, {solve} ({runs}, {at})"


@dataclass
class _Zone:
    """The landing zone of ``select``: its sections and, from a mesh, what they were cut from."""

    prox: Any
    dist: Any
    anatomy: PatientAnatomy
    sections: dict = dataclasses.field(default_factory=dict)
    mesh: Any = None
    cl: Any = None
    morphology: Any = None
    lengths: Any = None
    warned: str | None = None
    tissue: Any = None  # a label map's slice tissue (_wall_tissue)


def _mesh_mode(args: argparse.Namespace) -> bool:
    """Whether ``select`` reads a mesh (else section files); refuses a mix or neither."""
    mesh_mode = any(
        getattr(args, k) is not None for k in ("mesh", "centerline", "proximal", "landmarks")
    )
    file_mode = args.section is not None or args.distal_section is not None
    if mesh_mode and file_mode:
        raise InputError(
            "select: give either --mesh/--centerline/--proximal or --section, not both"
        )
    if not mesh_mode and not file_mode:
        raise InputError(
            "select: give --mesh M --centerline C --proximal S_MM [--distal S_MM], "
            "or --section FILE [--distal-section FILE]"
        )
    if getattr(args, "seal_zone", None) is not None and (not mesh_mode or args.engine == "none"):
        raise InputError("--seal-zone: needs mesh input (--mesh, --proximal) and an engine")
    if mesh_mode and args.mesh is None:
        raise InputError("select: mesh input needs --mesh as well")
    return mesh_mode


def _mesh_zone(args: argparse.Namespace, anatomy: PatientAnatomy, extra: dict) -> _Zone:
    """The sections cut from ``--mesh`` at ``--proximal`` (and ``--distal``), its morphology."""
    from ..anatomy import read_surface, section_at
    from ..centerline import resolve_network

    mesh = read_surface(_require_file("--mesh", args.mesh), label=args.segment)
    narrow = float(min(mesh.points.max(axis=0) - mesh.points.min(axis=0)))
    warned = None
    if narrow < PLAUSIBLE_NECK_MM[0]:  # a mesh in metres: warn now, sections may fail
        warned = warn_diameter(narrow, "mesh width")
    cl, network = resolve_network(  # computed with VMTK when --centerline is not given
        mesh,
        args.centerline and _require_file("--centerline", args.centerline),
        branch=args.centerline_branch,
        reverse=args.reverse_centerline,
    )
    network = network if args.centerline_branch == 0 else [cl]  # landmarks: on branch 0
    lengths = _landmarks(args, mesh, cl, network, extra)
    marks = {"proximal": args.proximal}
    if args.distal is not None:
        marks["distal"] = args.distal
    sections = {}
    for name, s in marks.items():
        if not (math.isfinite(s) and 0.0 <= s <= cl.length_mm):
            raise InputError(
                f"--{name} {s:g}: position beyond the centerline; must be in "
                f"[0, {cl.length_mm:.1f}] mm (centerline length)"
            )
        try:
            sections[name] = section_at(mesh, cl, s, name=name)
        except InputError as exc:
            raise InputError(f"--{name} {s:g}: {exc}") from None
    extra["input"] = {
        "mesh": str(args.mesh),
        "centerline": str(args.centerline) if args.centerline else cl.source,
        "centerline_branch": args.centerline_branch,
        "centerline_length_mm": cl.length_mm,
        "reverse_centerline": bool(args.reverse_centerline),
        "proximal_s_mm": args.proximal,
        "distal_s_mm": args.distal,
        "planes": {k: v.plane.to_dict() for k, v in sections.items()},
    }
    morphology = _neck_morphology(args, mesh, cl)
    extra["neck_morphology"] = morphology.to_dict()
    dist = sections["distal"].polygon_mm if "distal" in sections else None
    from .pipeline import section_input

    prox = section_input(sections["proximal"].polygon_mm, "proximal section")
    anatomy, tissue = _wall_tissue(args, mesh, cl, _with_morphology(anatomy, morphology), extra)
    return _Zone(prox, dist, anatomy, sections, mesh, cl, morphology, lengths, warned, tissue)


def _file_zone(args: argparse.Namespace, anatomy: PatientAnatomy, extra: dict) -> _Zone:
    """The sections of ``--section`` and ``--distal-section`` (read and checked once here)."""
    from .pipeline import section_input

    if args.section is None:
        raise InputError("select: --distal-section needs --section (the proximal one)")
    prox = section_input(_require_file("--section", args.section))
    dist = None
    if args.distal_section is not None:
        dist = section_input(_require_file("--distal-section", args.distal_section))
    extra["input"] = {"section": str(args.section), "distal_section": args.distal_section}
    return _Zone(prox, dist, anatomy)


def run_select_command(args: argparse.Namespace) -> int:
    """Handler of ``stent-pymunk select``: assess, print, then write the files.

    Gives: 0 (also when every device is outside IFU: that is an answer, printed with reasons).

    Raises ``InputError``: Missing or conflicting inputs, unreadable files, a plane beyond the
    centerline, bad patient inputs.
    """
    from ..catalog import ACCEPTED_CONFIDENCE
    from .pipeline import select_devices

    mesh_mode = _mesh_mode(args)
    opts = run_options(args)
    anatomy = _anatomy(args)
    extra: dict[str, Any] = {}
    zone = (_mesh_zone if mesh_mode else _file_zone)(args, anatomy, extra)
    if not zone.warned:
        warn_units(
            zone.prox.polygon
        )  # one line when the neck is implausible in mm (docs/limits.md)
    print(f"select: {_run_head(opts)}; not for clinical use", file=_stream(args), flush=True)
    out = Path(args.out)
    _io.prepare_output_dir(out)  # before the runs: an unusable --out fails now, not after
    keys = ("mesh", "centerline", "section", "distal_section", "catalog")
    extra["provenance"] = _io.provenance({k: getattr(args, k) for k in keys})
    with _bar(args, "select") as bar:
        result = select_devices(
            zone.prox,
            opts,
            distal_polygon_mm=zone.dist,
            anatomy=zone.anatomy,
            catalog=args.catalog,
            families=args.family,
            confidence=ACCEPTED_CONFIDENCE + (("R",) if args.include_unverified else ()),
            neck_measure=args.neck_measure,
            extra=extra,
            progress=None if args.quiet else _progress_printer(bar),
            step_progress=bar.step if bar.enabled else None,
        )
    if zone.lengths:  # the order list (docs/anatomy.md "Lengths and the order list")
        from .planning import planning_sheet

        result.extra["planning"] = planning_sheet(result.sizing, zone.lengths)
    seal_runs: tuple = ()
    if getattr(args, "seal_zone", None) is not None and zone.mesh is not None:
        from .seal_select import attach_seal_zone

        result, seal_runs = attach_seal_zone(
            result, zone.mesh, zone.cl, args.proximal, args.seal_zone, opts, tissue=zone.tissue
        )
    _print_selection(args, result)
    paths = _write_select_outputs(args, result, zone, out, seal_runs, opts)
    for key, path in paths.items():
        print(f"{key}: {path}", file=_stream(args))
    return 0


def _print_selection(args: argparse.Namespace, result) -> None:
    """The answer on stdout (table, CSV or JSON) before any file is written."""
    from .report import format_selection_table, rows_as_csv, selection_rows

    if args.format == "json":
        print(json.dumps(selection_rows(result), indent=1, allow_nan=False))
    elif args.format == "csv":
        print(rows_as_csv(selection_rows(result)), end="")
    else:
        print(format_selection_table(result, colour=sys.stdout.isatty()))
    if "planning" in result.extra:
        from .planning import planning_text

        print(planning_text(result.extra["planning"]), file=_stream(args))
    sys.stdout.flush()


def _write_select_outputs(args, result, zone: _Zone, out: Path, seal_runs, opts) -> dict:
    """``selection.json``, the plan markups, the pictures, the seal zone and the report."""
    from .report import write_candidates_png, write_selection_json

    paths = {"selection": write_selection_json(result, out)}
    paths |= _write_plan_markups(out, zone.cl, zone.sections, result.extra, zone.morphology)
    if not args.no_picture:
        png = write_candidates_png(result, out)
        if png is not None:
            paths["candidates"] = png
        if zone.cl is not None:  # mesh mode (the centerline is resolved there)
            paths |= _anatomy_pictures(zone, result.extra, out)
    if seal_runs:
        from .seal_select import write_seal_zone_outputs

        paths.update(
            write_seal_zone_outputs(seal_runs, args.seal_zone, out, picture=not args.no_picture)
        )
    if args.report:
        paths.update(_write_report(args, result, zone.prox, opts, out, paths))
    return paths


def _anatomy_pictures(zone: _Zone, extra: dict, out: Path) -> dict:
    """``anatomy.png`` and one ``section_<name>.png`` per plane (mesh input)."""
    from ..anatomy import plots
    from ..anatomy.landmarks import landmark_marks

    paths = {
        "anatomy": plots.save_centerline_png(
            out / "anatomy.png",
            zone.cl,
            list(zone.sections.values()),
            mesh=zone.mesh,
            morphology=zone.morphology,
            landmarks=landmark_marks(extra.get("landmarks")),
        )
    }
    for name, sec in zone.sections.items():
        paths[f"section_{name}"] = plots.save_section_png(out / f"section_{name}.png", sec)
    return paths


def _write_report(args, result, prox_poly, opts: RunOptions, out: Path, pictures: dict) -> dict:
    """The sizing chart (when an engine runs) and ``report.html``; returns their paths."""
    from .html import write_report_html

    paths: dict = {}
    sweep = None
    if opts.engine != "none":
        from .sweep import write_sweep_outputs

        if not args.quiet:
            print(
                f"sizing chart: simulating the proximal section at each oversize step "
                f"({opts.engine}, {opts.quality})",
                file=sys.stderr,
            )
        sweep = _size_sweep(args, "sizing chart", prox_poly, opts)
        paths.update(write_sweep_outputs(sweep, out, picture=not args.no_picture))
    pics = {**pictures, **paths}
    paths["report"] = write_report_html(result, out, pictures=pics, sweep=sweep)
    return paths


def _size_sweep(args: argparse.Namespace, desc: str, poly, opts: RunOptions, **kw):
    """:func:`size_sweep` of the command's run options and catalog, with a progress bar."""
    from .sweep import DEFAULT_OVERSIZES, size_sweep

    oversizes = kw.pop("oversizes", DEFAULT_OVERSIZES)
    with _bar(args, desc, len(oversizes) * len(opts.ep_list_kpa)) as bar:
        return size_sweep(
            poly,
            dataclasses.replace(opts, probes=0),
            oversizes=oversizes,
            catalog=args.catalog,
            progress=_progress_printer(bar) if bar.enabled else None,
            step_progress=bar.step if bar.enabled else None,
            **kw,
        )


def _require_file(flag: str, value: str) -> Path:
    p = Path(value)
    if not p.is_file():
        raise InputError(f"{flag} {value!r}: no such file")
    return p


def _anatomy(args: argparse.Namespace) -> PatientAnatomy:
    kw = {field: getattr(args, flag) for flag, field in _ANATOMY_FLAGS.items()}
    for k in ("sigma_mm", "repeat_mm"):
        if kw[k] is None:
            kw.pop(k)
    try:
        return PatientAnatomy(**kw)
    except InputError as exc:
        msg = str(exc)
        for flag, field in _ANATOMY_FLAGS.items():
            msg = msg.replace(f"{field} =", f"--{flag.replace('_', '-')} =")
        raise InputError(msg) from None


def _neck_morphology(args: argparse.Namespace, mesh, cl):
    """Neck morphology from the mesh and centerline (sections every ``--section-step`` mm)."""
    from ..anatomy.morphology import neck_morphology

    step, span = args.section_step, (args.neck_end or cl.length_mm) - args.proximal
    if step is None or not (math.isfinite(step) and step >= MIN_SECTION_STEP_MM):
        raise InputError(f"--section-step {step}: must be a number >= {MIN_SECTION_STEP_MM} mm")
    if span / step > MAX_SECTIONS:
        raise InputError(
            f"--section-step {step:g}: cuts {span / step:.0f} sections over {span:.1f} mm; "
            f"at most {MAX_SECTIONS} are allowed (docs/limits.md)"
        )
    if args.neck_end is not None and not (
        math.isfinite(args.neck_end) and args.proximal < args.neck_end <= cl.length_mm
    ):
        raise InputError(
            f"--neck-end {args.neck_end:g}: must lie distal to --proximal {args.proximal:g} "
            f"and within the centerline (<= {cl.length_mm:.1f} mm)"
        )
    return neck_morphology(mesh, cl, args.proximal, step_mm=step, distal_s_mm=args.neck_end)


def _landmarks(args: argparse.Namespace, mesh, cl, network: list, extra: dict):
    """Set ``args.proximal`` and put the landmark records into ``extra``; the tree's lengths.

    The proximal plane: ``--proximal``, else ``--landmarks``' lowest renal, else the tree's.
    """
    from ..anatomy.landmarks import resolve_landmarks

    from_file = False
    if args.landmarks is not None:
        from ..anatomy.markups import landmarks_on_centerline

        given = landmarks_on_centerline(_require_file("--landmarks", args.landmarks), cl)
        extra["landmarks_given"] = given
        if args.proximal is None and "lowest renal" in given:
            args.proximal, from_file = given["lowest renal"]["s_mm"], True
    args.proximal, extra["landmarks"], lengths = resolve_landmarks(mesh, network, args.proximal)
    if from_file and extra["landmarks"]:
        extra["landmarks"]["proximal_from"] = "--landmarks"
    return lengths


def _write_plan_markups(out: Path, cl, sections: dict, extra: dict, morphology) -> dict:
    """``planes.mrk.json``: the section planes, the landmarks and the neck end (LPS, mm).

    Returns ``{"planes": path}``, or nothing without a centerline (section-file mode).
    """
    if cl is None:
        return {}
    from ..anatomy.landmarks import landmark_marks
    from ..anatomy.markups import plan_markups, write_markups

    marks = landmark_marks(extra.get("landmarks"))
    marks |= {f"{k} (given)": v["s_mm"] for k, v in extra.get("landmarks_given", {}).items()}
    if morphology is not None and morphology.neck_end_s_mm is not None:
        marks["neck end"] = morphology.neck_end_s_mm
    planes = {k: sec.plane for k, sec in sections.items()}
    return {"planes": write_markups(out / "planes.mrk.json", plan_markups(cl, planes, marks))}


def _with_morphology(anatomy: PatientAnatomy, morphology) -> PatientAnatomy:
    """Fill the anatomy fields that no flag gave from the mesh's neck morphology.

    A value given on the command line wins (a surgeon's own measurement); the lumen
    diameters stay with the proximal section's metrics, as in section-file mode.
    """
    fields = morphology.as_anatomy_fields()
    keep: tuple[str, ...] = ("neck_length_mm", "infrarenal_angle_deg", "suprarenal_angle_deg")
    keep += ("conicity_pct", "focal_bulge_mm")
    fill = {k: fields[k] for k in keep if getattr(anatomy, k) is None and fields[k] is not None}
    return dataclasses.replace(anatomy, **fill)


def _wall_tissue(args: argparse.Namespace, mesh, cl, anatomy: PatientAnatomy, extra: dict):
    """``--thrombus-segment``/``--calcium-segment``: their lights' extents, the slices' tissue.

    Returns the anatomy with ``thrombus_pct`` and ``calcium_deg`` filled (a flag's value
    wins) and ``tissue(section) -> (polygon, aorta fields)`` for the seal-zone runs, or None.
    """
    from ..anatomy.landing import TISSUE_ZONE_MM, zone_tissue

    kinds = {k: getattr(args, f"{k}_segment") for k in ("thrombus", "calcium")}
    kinds = {k: v for k, v in kinds.items() if v is not None}
    modulus = args.thrombus_modulus
    if modulus is not None and not (math.isfinite(modulus) and 0 < modulus <= 1e6):
        raise InputError(f"--thrombus-modulus {modulus}: must be a number > 0 kPa")
    if not kinds:
        return anatomy, None
    if args.segment is None:
        raise InputError("--thrombus-segment, --calcium-segment: need --segment (the lumen)")
    end = min(args.proximal + (args.seal_zone or TISSUE_ZONE_MM), cl.length_mm)
    extra["wall_tissue"], fields, tissue = zone_tissue(
        args.mesh, kinds, mesh, cl, args.proximal, end
    )
    extra["wall_tissue"]["thrombus_modulus_kpa"] = modulus  # None: run as plain wall
    fill = {k: v for k, v in fields.items() if getattr(anatomy, k) is None}
    return dataclasses.replace(anatomy, **fill), lambda sec: tissue(sec).scene_wall(modulus)


def _stream(args: argparse.Namespace):
    """The stream of the planning lines: stdout for the table format, else stderr."""
    return sys.stdout if args.format == "table" else sys.stderr


def _progress_printer(bar):
    """``progress(done, total, run)``: a line per finished run, printed through ``bar``."""

    def show(done: int, total: int, run) -> None:
        bar.finished(done, total)
        bar.write(
            f"[{done}/{total}] stent {run.stent_diameter_mm:g} mm"
            f"{'' if run.ep_kpa is None else f', Ep {run.ep_kpa:g} kPa'}: {run.status} "
            f"({run.wall_time_s:.1f} s)"
        )

    return show


def _bar(args: argparse.Namespace, desc: str, n_runs: int = 1):
    """The progress bar of a command (drawn only on a terminal and without ``--quiet``)."""
    from .._progress import SimulationBar, bar_wanted

    return SimulationBar(desc, n_runs, enabled=bar_wanted(args.quiet))


def add_devices_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``stent-pymunk devices`` to ``parser``; returns it."""
    parser.add_argument("--catalog", help="device catalog TOML (default: the packaged one)")
    parser.add_argument(
        "--format", choices=FORMATS, default="table", help="stdout format (default: %(default)s)"
    )
    return parser


def device_rows(catalog) -> list[dict]:
    """One row per family: bands, convention, limits and sources."""
    rows = []
    for key in catalog.families:
        fam = catalog.family(key)
        d = fam[0]
        bands = ", ".join(
            f"{x.neck_min_mm:g}-{x.neck_max_mm:g}->{x.proximal_diameter_mm:g}" for x in fam
        )
        limbs = ", ".join(
            f"{x.vessel_min_mm:g}-{x.vessel_max_mm:g}->{x.limb_diameter_mm:g}" for x in d.limbs
        )
        rows.append(
            {
                "family": key,
                "device": f"{d.manufacturer} {d.family}",
                "region": d.region,
                "convention": d.measurement_convention,
                "confidence": ",".join(sorted({x.confidence for x in fam})),
                "bands_mm": bands,
                "min_neck_length_mm": d.min_neck_length_mm,
                "max_infrarenal_angle_deg": d.max_infrarenal_angle_deg,
                "long_neck_rule": None
                if d.long_neck_length_mm is None
                else f">= {d.long_neck_length_mm:g} mm neck: <= "
                f"{d.long_neck_max_infrarenal_angle_deg:g} deg",
                "max_suprarenal_angle_deg": d.max_suprarenal_angle_deg,
                "iliac_mm": None
                if d.iliac_min_mm is None
                else f"{d.iliac_min_mm:g}-{d.iliac_max_mm:g}",
                "limbs_mm": limbs or None,
                "source": d.source,
                "limits_source": d.limits_source or None,
                "iliac_source": d.iliac_source or None,
            }
        )
    return rows


def run_devices_command(args: argparse.Namespace) -> int:
    """Handler of ``stent-pymunk devices``: list the catalog's families."""
    from ..catalog import load_catalog
    from .report import rows_as_csv

    rows = device_rows(load_catalog(args.catalog))
    if args.format != "json":  # JSON escapes them itself; a terminal must not read them
        rows = [
            {k: _io.escape_controls(v) if isinstance(v, str) else v for k, v in r.items()}
            for r in rows
        ]
    if args.format == "json":
        print(json.dumps(rows, indent=1))
    elif args.format == "csv":
        print(rows_as_csv(rows), end="")
    else:
        print("NOT FOR CLINICAL USE: catalog rows are planning aids; check the current IFU.")
        for r in rows:  # every field; a limit the catalog lacks says so (never a pass)
            print(f"{r['family']}: {r['device']}")
            for k, v in list(r.items())[2:]:
                print(f"  {k}: {'not in catalog: check the IFU' if v is None else v}")
    return 0


def add_sizes_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``stent-pymunk sizes`` (the sizing chart) to ``parser``; returns it."""
    parser.add_argument("--section", required=True, help="section CSV (x_mm,y_mm), lumen")
    parser.add_argument(
        "--oversize",
        default="-5:40:5",
        help="oversizes on D_area, %%: FROM:TO:STEP or a comma list (default: %(default)s)",
    )
    add_run_options(parser, [e for e in ENGINES if e != "none"])
    parser.add_argument(
        "--catalog", help="device catalog TOML whose IFU sizes are marked (default: none marked)"
    )
    parser.add_argument(
        "--out", default=str(Path("out") / "sizes"), help="output folder (default: %(default)s)"
    )
    parser.add_argument("--no-picture", action="store_true", help="do not write sizes.png")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def _oversizes(text: str) -> tuple[float, ...]:
    """``FROM:TO:STEP`` or ``a,b,c`` (percent) -> fractions."""
    bad = InputError(
        f"--oversize {text!r}: must be FROM:TO:STEP (percent, STEP > 0, at most 100 values) "
        "or a comma list of percents, e.g. -5:40:5 or 0,10,20"
    )
    try:
        if ":" in text:
            lo, hi, step = (float(v) for v in text.split(":"))
            if not (step > 0 and hi >= lo and (hi - lo) / step <= 99):
                raise bad
            n = int(math.floor((hi - lo) / step + 1e-9)) + 1
            vals = [lo + k * step for k in range(n)]
        else:
            vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise bad from None
    if not vals or not all(math.isfinite(v) for v in vals):
        raise bad
    return tuple(round(v, 9) / 100.0 for v in vals)


def run_sizes_command(args: argparse.Namespace) -> int:
    """Handler of ``stent-pymunk sizes``: simulate the section at each oversize, write the chart.

    Raises ``InputError``: Missing section file, bad oversize list or run option.
    """
    from .pipeline import section_input
    from .sweep import sweep_csv, write_sweep_outputs

    ovs = _oversizes(args.oversize)
    opts = run_options(args)
    poly = section_input(_require_file("--section", args.section))
    out = _io.prepare_output_dir(args.out)
    print(  # on stderr: stdout is the CSV
        f"sizes: {_run_head(opts, len(ovs) * len(opts.ep_list_kpa))}; not for clinical use",
        file=sys.stderr,
        flush=True,
    )
    sweep = _size_sweep(args, "sizes", poly, opts, oversizes=ovs)
    print(sweep_csv(sweep), end="")
    for key, path in write_sweep_outputs(sweep, out, picture=not args.no_picture).items():
        print(f"{key}: {path}", file=sys.stderr)
    return 0
