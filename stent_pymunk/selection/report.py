"""Output of ``select``: the terminal table (one column per light), CSV/JSON rows, files."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import TYPE_CHECKING

from .. import _io
from ..errors import InputError
from ..sizing.registry import COLUMNS
from ..sizing.verdicts import Light

if TYPE_CHECKING:  # pragma: no cover
    from .records import Candidate, SelectionResult

__all__ = ["COLUMNS", "light_columns", "format_selection_table", "selection_rows", "rows_as_csv"]
__all__ += ["write_selection_json", "write_candidates_png", "write_selection_outputs"]

#: Column heading of each light: the light registry's (``sizing/registry.py``).
_ANSI = {"green": "\033[42;30m", "amber": "\033[43;30m", "red": "\033[41;97m"}
_RESET = "\033[0m"
_MPL = {"green": "#3a9d23", "amber": "#f0a202", "red": "#d62828", "grey": "#b0b0b0"}


def light_columns(result: SelectionResult) -> list[str]:
    """The light columns: seal length and start-spread only when the seal zone / probes ran."""
    has_sl = any(c.seal_zone is not None for c in result.candidates)
    has_st = any(r.probe is not None for r in result.runs)
    return [k for k in COLUMNS if (k != "seal_length" or has_sl) and (k != "start" or has_st)]


def _cell(light: Light | None, colour: bool, width: int) -> str:
    if light is None:
        return " " * width
    text = light.letter.center(width)
    if colour and light.colour in _ANSI:
        return f"{_ANSI[light.colour]}{text}{_RESET}"
    return text


def _short(c: Candidate) -> str:
    a = c.assessment
    name = a.family_label.split(" (")[0]
    size = f"{a.device.proximal_diameter_mm:g} mm" if a.device is not None else "-"
    return f"{name} {size}"


def _os(c: Candidate) -> str:
    o = c.assessment.oversize.get("d_area")
    return "-" if o is None else f"{o:+.1%}"


def _head_lines(result: SelectionResult) -> list[str]:
    """Headline, sections, neck diameter, hostile neck and stability: before any rank."""
    m = result.proximal_metrics
    anat = result.sizing.anatomy
    lines = [
        result.sizing.headline,
        "NOT FOR CLINICAL USE: planning aid; check every size against the current IFU.",
        f"proximal section: perimeter {m.perimeter_mm:.1f} mm, area {m.area_mm2:.0f} mm^2, "
        f"D_area {m.diameter_area_eq_mm:.2f} mm, D_perim {m.diameter_perimeter_eq_mm:.2f} mm, "
        f"caliper {m.caliper_min_mm:.1f}/{m.caliper_max_mm:.1f} mm",
    ]
    if result.distal_metrics is not None:
        what = (
            "thoracic: the distal landing, never matched against iliac limbs"
            if anat.region == "thoracic"
            else "the iliac diameter, matched against limbs, not the main body"
        )
        d_area = result.distal_metrics.diameter_area_eq_mm
        lines.append(f"distal section:   D_area {d_area:.2f} mm ({what})")
    wall = "" if anat.wall_thickness_mm is None else f", wall {anat.wall_thickness_mm:g} mm"
    lines.append(
        f"neck diameter ({result.neck_measure}, lumen): {anat.neck_diameter_mm:.2f} mm, "
        f"sigma {anat.sigma_mm:g} mm{wall}"
    )
    lines.append(result.sizing.hostile_summary)
    lines += [result.sizing.stability] if result.sizing.stability else []
    lines += [
        f"  {x.colour.upper()} {x.criterion}: {x.reason}"
        for x in result.sizing.hostile
        if x.colour in ("red", "amber")
    ]
    return lines


def _rows(result: SelectionResult, colour: bool) -> list[str]:
    """The column heads, the rule and one line per candidate."""
    crit = light_columns(result)
    head = ["rank", "device", "oversize"]
    rows = []
    for c in result.candidates:
        by_crit = {x.criterion: x for x in c.lights}
        rank = f"{c.rank}{'=' if c.assessment.tied else ''}"
        rows.append(([rank, _short(c), _os(c)], [by_crit.get(k) for k in crit]))
    w_text = [max(len(h), *(len(r[0][j]) for r in rows)) for j, h in enumerate(head)]
    w_l = [max(3, len(COLUMNS[k])) for k in crit]

    def line(text, cells) -> str:
        return "  ".join(x.ljust(w) for x, w in zip(text, w_text, strict=True)) + "  " + cells

    lines = [line(head, " ".join(COLUMNS[k].center(w) for k, w in zip(crit, w_l, strict=True)))]
    lines.append("-" * (sum(w_text) + 6 + sum(w_l) + len(w_l) - 1))
    for text, lights in rows:
        cells = " ".join(_cell(x, colour, w) for x, w in zip(lights, w_l, strict=True))
        lines.append(line(text, cells))
    return lines


def _tail_lines(result: SelectionResult) -> list[str]:
    """Ties, OUTSIDE IFU / CANNOT SIZE reasons, families left out, the simulations."""
    lines = []
    for r in sorted({c.rank for c in result.candidates if c.assessment.tied}):
        names = [_short(c) for c in result.candidates if c.rank == r]
        lines.append(f"rank {r}: equivalent on the available criteria: {', '.join(names)}")
    for c in result.candidates:
        a = c.assessment
        if a.ifu_status == "outside":
            lines.append(f"OUTSIDE IFU {_short(c)}: {'; '.join(a.ifu_reasons)}")
        elif a.ifu_status == "cannot size":
            ifu = a.light("ifu")  # every assessment has one (LIGHT_ORDER)
            lines.append(f"CANNOT SIZE {_short(c)}: {'' if ifu is None else ifu.reason}")
    lines += [f"left out: {e}" for e in result.sizing.excluded]
    return lines + _simulation_lines(result)


def _simulation_lines(result: SelectionResult) -> list[str]:
    """What was simulated, shared, and probed."""
    lines = []
    if result.runs:
        eps = sorted({r.ep_kpa for r in result.runs if r.ep_kpa is not None})
        per = "one per distinct stent diameter"
        if eps:  # the calibrated set: per diameter (and device law), one run per Ep
            ep_text = ", ".join(f"{e:g}" for e in eps)
            per = f"per distinct stent diameter one at each Ep ({ep_text} kPa)"
        lines.append(
            f"{len(result.runs)} simulation(s) ({result.engine}, {result.quality}), {per}, "
            "shared by the devices of that diameter"
        )
    probes = [r.probe for r in result.runs if r.probe is not None]
    if probes:
        done = [p for p in probes if not p.skipped]
        lines.append(
            f"uniqueness probes: {len(done)} of {len(probes)} simulation(s) probed, "
            f"{sum(p.extra_runs for p in done)} extra run(s); the rest are clear of their seal "
            "tolerance (ST grey, docs/selection.md)"
        )
    return lines


_LEGEND = (
    "G green, A amber, R red, - not assessed (missing input or limit not in catalog: never a "
    "pass), i info; CAT = what the catalog does not know, never ranks; * = advisory "
    "(uncalibrated physics or simulation), never ranks; '=' equivalent on the available criteria"
)


def format_selection_table(result: SelectionResult, *, colour: bool = False) -> str:
    """The terminal table: headline, sections, hostile neck, one row per candidate and light.

    ``colour``: ANSI background colours (for a terminal), else G/A/R/- letters only. One line
    when nothing is ranked (a thoracic section without a thoracic family).
    """
    if result.sizing.note:  # nothing to rank (a thoracic section, no thoracic family)
        return f"{result.sizing.note} (NOT FOR CLINICAL USE)"
    lines = [*_head_lines(result), *_rows(result, colour), _LEGEND, *_tail_lines(result)]
    return "\n".join(lines)


def selection_rows(result: SelectionResult) -> list[dict]:
    """One flat row per candidate: rank, device, oversizing and each light with its reason.

    Keys ``rank``, ``tied``, ``device``, ``ifu_status``, ``oversize_pct``, and per light
    ``<criterion>`` (colour) and ``<criterion>_reason``.
    """
    out = []
    for c in result.candidates:
        o = c.assessment.oversize.get("d_area")
        row = {
            "rank": c.rank,
            "tied": c.assessment.tied,
            "device": c.label,
            "ifu_status": c.assessment.ifu_status,
            "oversize_pct": None if o is None else round(100.0 * o, 3),
        }
        for x in c.lights:
            row[x.criterion] = x.colour
            row[f"{x.criterion}_reason"] = x.reason
        out.append(row)
    return out


def rows_as_csv(rows: list[dict]) -> str:
    """CSV text of :func:`selection_rows` (or any list of flat dicts), header first."""
    buf = io.StringIO()
    keys = list(dict.fromkeys(k for r in rows for k in r))
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _mkdir(out_dir: str | Path) -> Path:
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"out_dir = {str(out_dir)!r}: cannot create the folder ({exc})") from None
    return out


def write_selection_json(result: SelectionResult, out_dir: str | Path) -> Path:
    """Write ``selection.json`` (schema version 2) into ``out_dir``; returns its path."""
    # atomic: a full disk leaves the old file intact
    return _io.write_json(_mkdir(out_dir) / "selection.json", result.to_dict())


#: ``candidates.png`` light grid, points: font size (>= 8 pt legible at 100 %), column pitch,
#: row height, the headings' top under the axes (below the x label) and their (upright) height.
_GRID_PT = {"font": 8.0, "pitch": 14.0, "row": 12.0, "top": 36.0, "head": 24.0}


def _grid_height_in(n_lines: int) -> float:
    """Height of the light grid under a panel with ``n_lines`` devices, inches."""
    return (_GRID_PT["top"] + _GRID_PT["head"] + 2 * _GRID_PT["row"] * n_lines + 8.0) / 72.0


def _light_grid(ax, crit: list[str], users: list[Candidate]) -> None:
    """Headings and one row of light squares per device, placed in points under ``ax``."""
    g = _GRID_PT
    x0 = -g["pitch"] * (len(crit) - 1) / 2.0

    def put(x, y, text, **kw):
        ax.annotate(
            text,
            (0.5, 0.0),
            xycoords="axes fraction",
            xytext=(x, y),
            textcoords="offset points",
            fontsize=g["font"],
            va="top",
            **kw,
        )

    for j, k in enumerate(crit):
        put(x0 + g["pitch"] * j, -g["top"], COLUMNS[k].rstrip("*"), ha="center", rotation=90)
    squares = []  # (x, y, colour) in points: one scatter, not a text per light
    for i, c in enumerate(users):
        y = -g["top"] - g["head"] - 2 * g["row"] * i
        put(x0 - g["pitch"] / 2, y, f"#{c.rank}{'=' if c.assessment.tied else ''} {_short(c)}")
        lights = {x.criterion: x for x in c.lights}
        squares += [
            (x0 + g["pitch"] * j, y - g["row"] - 2, _MPL.get(lights[k].colour, "white"))
            for j, k in enumerate(crit)
            if k in lights
        ]
    if squares:
        from matplotlib.transforms import ScaledTranslation

        at = ax.figure.dpi_scale_trans + ScaledTranslation(0.5, 0.0, ax.transAxes)
        xs, ys, colours = zip(*squares, strict=True)
        inch = ([v / 72.0 for v in xs], [v / 72.0 for v in ys])
        ax.scatter(*inch, s=g["font"] ** 2 / 2, c=colours, marker="s", transform=at, clip_on=False)


def candidates_figure(result: SelectionResult):
    """The figure of ``candidates.png`` (None when nothing was simulated)."""
    runs = [r for r in result.runs if r.ok]
    if not runs:
        return None
    from .. import render

    per_run = [
        [
            c
            for c in result.candidates
            if (c.sim is r or any(x is r for x in c.sims)) and c.assessment.device is not None
        ]
        for r in runs
    ]
    cases = [
        {
            "wall_xy": r.aorta_xy,
            "stent_xy": r.stent_xy,
            "seal": r.seal_result,
            "label": f"stent {r.stent_diameter_mm:g} mm"
            + ("" if r.ep_kpa is None else f", Ep {r.ep_kpa:g} kPa"),
            "wall_initial_xy": r.aorta_initial_xy,
        }
        for r in runs
    ]
    below = _grid_height_in(max(len(u) for u in per_run))
    fig, _ = render._render_side_by_side(
        cases,
        # two lines: one line overflowed the figure with two panels (issue 15)
        title=f"candidates ({result.engine} engine, {result.quality}): lights per device\n"
        "green / amber / red; grey = not assessed. Not for clinical use.",
        ncols=min(len(cases), 3),
        panel_size=(4.6, 3.4 + 0.6 + below),
        dpi=100,
    )
    crit = [k for k in light_columns(result) if k not in ("acute_dilation",)]
    for ax, users in zip(fig.axes, per_run, strict=False):
        _light_grid(ax, crit, users)
    nrows, height = -(-len(cases) // 3), fig.get_figheight() + 0.7
    fig.set_figheight(height)  # room for the two-line title
    axes_in = (height - 0.7 - nrows * (0.6 + below)) / nrows
    fig.subplots_adjust(top=1 - 1.3 / height, bottom=below / height, hspace=(0.6 + below) / axes_in)
    return fig


def write_candidates_png(result: SelectionResult, out_dir: str | Path) -> Path | None:
    """Write ``candidates.png``: each simulated diameter's pose, the devices' lights under it.

    Returns its path, or None when nothing was simulated.
    """
    fig = candidates_figure(result)
    if fig is None:
        return None
    return _io.savefig(fig, _mkdir(out_dir) / "candidates.png", dpi=100)


def write_selection_outputs(
    result: SelectionResult, out_dir: str | Path, *, picture: bool = True
) -> dict[str, Path]:
    """Write ``selection.json`` and (with ``picture``, when simulated) ``candidates.png``.

    Returns ``{"selection": path}`` and possibly ``"candidates"``; ``out_dir`` is created.
    """
    paths = {"selection": write_selection_json(result, out_dir)}
    if picture:
        png = write_candidates_png(result, out_dir)
        if png is not None:
            paths["candidates"] = png
    return paths
