"""Device selection on a patient's landing zone: catalog filter, static criteria, simulation, rank.

Pipeline of ``stent-pymunk select`` (``docs/selection.md``):

1. The proximal (and optionally distal) cross-section polygon, mm, from a mesh + centerline
   + arc lengths (:func:`stent_pymunk.anatomy.section_at`) or from CSV files ``x_mm,y_mm``.
2. Its metrics (:func:`stent_pymunk.anatomy.section_metrics`); the neck diameter (the
   area-equivalent diameter by default) filters the catalog by the IFU neck ranges and the
   lengths (:func:`stent_pymunk.catalog.candidates`). When nothing is indicated the result
   says so, with the catalog's reasons, and nothing is simulated.
3. Per candidate: the static criteria (:func:`stent_pymunk.criteria.static_criteria`) at the
   proximal section, and one dynamic run per section (stent circumference ``pi * D_nominal``,
   centred at the section's centroid, the section as the aorta wall).
4. Ranking by the risk score (the larger of the proximal and distal risks); ties: smaller
   oversize first. Failed runs (unstable, bad placement) rank last.

Candidate runs are independent: with ``jobs > 1`` they run in a
:class:`concurrent.futures.ProcessPoolExecutor` (spawn context) and give the same numbers
as ``jobs = 1``.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .anatomy.sections import SectionMetrics, section_from_points, section_metrics
from .catalog import Catalog, Device, Selection, candidates, load_catalog
from .errors import InputError, SimulationUnstable

__all__ = [
    "NECK_MEASURES",
    "SCHEMA",
    "SCHEMA_VERSION",
    "SectionRun",
    "CandidateResult",
    "SelectionResult",
    "select_devices",
    "format_selection_table",
    "write_selection_outputs",
    "add_select_arguments",
    "run_select_command",
]

SCHEMA = "stent_pymunk.selection"
SCHEMA_VERSION = 1

#: Which section diameter is compared with the IFU neck bands -> SectionMetrics attribute.
NECK_MEASURES: dict[str, str] = {
    "area": "diameter_area_eq_mm",
    "perimeter": "diameter_perimeter_eq_mm",
    "caliper_min": "caliper_min_mm",
    "caliper_max": "caliper_max_mm",
}

ProgressFn = Callable[[int, int, "CandidateResult"], None]


def _xy(a) -> list[list[float]]:
    return [[float(x), float(y)] for x, y in np.asarray(a, dtype=float)]


def _f(v) -> float | None:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


# --------------------------------------------------------------------------------------------
# records
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SectionRun:
    """One dynamic run of one candidate in one cross-section.

    Attributes
    ----------
    section : str
        ``"proximal"`` or ``"distal"``.
    status : str
        ``"sealed"``, ``"not sealed"``, ``"unstable"`` (the engine blew up) or ``"error"``
        (the scene could not be built, e.g. the crimped stent is not inside the wall).
    run_status : str or None
        The engine's end state (``"settled"`` or ``"time_limit"``); None when it did not run.
    risk : float or None
        ``RiskScore.value`` (0 best, 1 worst); None when it did not run.
    seal, risk_detail : dict or None
        ``SealResult.to_dict()`` and ``RiskScore.to_dict()``.
    seal_result : object or None
        The :class:`~stent_pymunk.sealing.SealResult` itself (for the figure).
    wall_time_s : float
        Wall time of the run, s (build + run + analysis).
    steps : int
        Engine steps.
    stent_xy, aorta_xy, aorta_initial_xy : numpy.ndarray or None
        Final stent ring, final wall and initial wall, mm.
    flags : tuple of str
        Flags of the run (e.g. not settled).
    message : str
        Why it failed, for ``"unstable"`` / ``"error"``.
    """

    section: str
    status: str
    run_status: str | None = None
    risk: float | None = None
    seal: dict | None = None
    risk_detail: dict | None = None
    seal_result: Any = None
    wall_time_s: float = 0.0
    steps: int = 0
    stent_xy: np.ndarray | None = None
    aorta_xy: np.ndarray | None = None
    aorta_initial_xy: np.ndarray | None = None
    flags: tuple[str, ...] = ()
    message: str = ""

    @property
    def ok(self) -> bool:
        """The run finished and was analysed."""
        return self.risk is not None

    def to_dict(self) -> dict:
        """JSON-safe dict (final poses included)."""
        return {
            "section": self.section,
            "status": self.status,
            "run_status": self.run_status,
            "risk": _f(self.risk),
            "seal": self.seal,
            "risk_detail": self.risk_detail,
            "wall_time_s": float(self.wall_time_s),
            "steps": int(self.steps),
            "stent_final_mm": None if self.stent_xy is None else _xy(self.stent_xy),
            "aorta_final_mm": None if self.aorta_xy is None else _xy(self.aorta_xy),
            "flags": list(self.flags),
            "message": self.message,
        }


@dataclass(frozen=True, eq=False)
class CandidateResult:
    """One indicated device with its static and dynamic assessment.

    Attributes
    ----------
    rank : int
        1 = lowest risk.
    device : Device
        The catalog row.
    nominal_diameter_mm : float
        Proximal graft diameter; the simulated stent has circumference ``pi`` times it.
    oversize : float
        ``D_nominal / D_neck - 1`` with the measured neck (catalog definition).
    in_oversizing_window : bool
        ``oversize`` within 10-20 %.
    lengths_fitting_mm : tuple of float
        Catalog lengths that fit the stent length (all if it was not given).
    static : dict
        ``StaticCriteria.to_dict()`` at the proximal section.
    static_all_fit : bool
        Every static criterion fits.
    proximal : SectionRun
        Dynamic run in the proximal section.
    distal : SectionRun or None
        Dynamic run in the distal section, if one was given.
    """

    rank: int
    device: Device
    nominal_diameter_mm: float
    oversize: float
    in_oversizing_window: bool
    lengths_fitting_mm: tuple[float, ...]
    static: dict
    static_all_fit: bool
    proximal: SectionRun
    distal: SectionRun | None = None

    @property
    def label(self) -> str:
        """The device label, e.g. ``"Medtronic Endurant II (...) 28 mm"``."""
        return self.device.label

    @property
    def runs(self) -> tuple[SectionRun, ...]:
        """The runs made: proximal, then distal if any."""
        return (self.proximal,) if self.distal is None else (self.proximal, self.distal)

    @property
    def risk(self) -> float | None:
        """The ranking risk: the largest risk over the runs; None if any run failed."""
        vals = [r.risk for r in self.runs]
        return None if any(v is None for v in vals) else max(vals)

    @property
    def status(self) -> str:
        """``"sealed"`` if every run sealed; else the first non-sealed status."""
        for r in self.runs:
            if r.status != "sealed":
                return r.status
        return "sealed"

    @property
    def wall_time_s(self) -> float:
        """Total wall time of the runs, s."""
        return float(sum(r.wall_time_s for r in self.runs))

    def to_dict(self) -> dict:
        """JSON-safe dict."""
        return {
            "rank": self.rank,
            "label": self.label,
            "device": self.device.to_dict(),
            "nominal_diameter_mm": self.nominal_diameter_mm,
            "stent_circumference_mm": math.pi * self.nominal_diameter_mm,
            "oversize": self.oversize,
            "oversize_pct": 100.0 * self.oversize,
            "in_oversizing_window": self.in_oversizing_window,
            "lengths_fitting_mm": list(self.lengths_fitting_mm),
            "risk": _f(self.risk),
            "status": self.status,
            "wall_time_s": self.wall_time_s,
            "static": self.static,
            "static_all_fit": self.static_all_fit,
            "proximal": self.proximal.to_dict(),
            "distal": None if self.distal is None else self.distal.to_dict(),
        }


@dataclass(frozen=True, eq=False)
class SelectionResult:
    """Outcome of :func:`select_devices`; :meth:`to_dict` is ``selection.json``.

    Attributes
    ----------
    proximal_metrics : SectionMetrics
        Metrics of the proximal section.
    distal_metrics : SectionMetrics or None
        Metrics of the distal section, if given.
    neck_measure : str
        Key of :data:`NECK_MEASURES` used as the neck diameter.
    neck_diameter_mm : float
        The proximal diameter compared with the IFU bands.
    selection : Selection
        The catalog filter (indicated devices and reasons).
    candidates : tuple of CandidateResult
        Ranked, best first; empty when no device is indicated.
    engine, quality : str
        Simulation settings.
    jobs : int
        Worker processes used.
    n_stent_nodes, n_wall_nodes : int
        Ring discretisation of the runs.
    wall_time_s : float
        Total wall time of :func:`select_devices`, s.
    proximal_polygon_mm, distal_polygon_mm : numpy.ndarray
        The section polygons (CCW, mm).
    extra : dict
        Free-form provenance (input files, arc lengths), merged into ``to_dict``.
    """

    proximal_metrics: SectionMetrics
    distal_metrics: SectionMetrics | None
    neck_measure: str
    neck_diameter_mm: float
    selection: Selection
    candidates: tuple[CandidateResult, ...]
    engine: str
    quality: str
    jobs: int
    n_stent_nodes: int
    n_wall_nodes: int
    wall_time_s: float
    proximal_polygon_mm: np.ndarray
    distal_polygon_mm: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    @property
    def indicated(self) -> bool:
        """At least one catalog device is indicated for the neck."""
        return self.selection.indicated

    @property
    def reasons(self) -> tuple[str, ...]:
        """The catalog's reasons (why nothing is indicated, or what was filtered out)."""
        return self.selection.reasons

    @property
    def best(self) -> CandidateResult | None:
        """The lowest-risk candidate whose runs all finished, or None."""
        for c in self.candidates:
            if c.risk is not None:
                return c
        return None

    def to_dict(self) -> dict:
        """JSON-safe dict (schema ``stent_pymunk.selection``, version 1)."""
        d = {
            "schema": SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "indicated": self.indicated,
            "reasons": list(self.reasons),
            "neck_measure": self.neck_measure,
            "neck_diameter_mm": self.neck_diameter_mm,
            "proximal": {
                "metrics": self.proximal_metrics.to_dict(),
                "polygon_mm": _xy(self.proximal_polygon_mm),
            },
            "distal": None
            if self.distal_metrics is None
            else {
                "metrics": self.distal_metrics.to_dict(),
                "polygon_mm": _xy(self.distal_polygon_mm),
            },
            "catalog_selection": self.selection.to_dict(),
            "ranking_rule": "risk = max over the simulated sections of RiskScore.value; "
            "ascending; ties: smaller oversize first; failed runs last",
            "candidates": [c.to_dict() for c in self.candidates],
            "engine": self.engine,
            "quality": self.quality,
            "jobs": self.jobs,
            "n_stent_nodes": self.n_stent_nodes,
            "n_wall_nodes": self.n_wall_nodes,
            "wall_time_s": self.wall_time_s,
        }
        d.update(self.extra)
        return d


# --------------------------------------------------------------------------------------------
# the worker (top level, plain data in: spawn-safe)
# --------------------------------------------------------------------------------------------


def _write_points_csv(path: Path, polygon: Sequence[Sequence[float]]) -> None:
    lines = ["x_mm,y_mm"] + [f"{float(x)!r},{float(y)!r}" for x, y in polygon]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _run_section_task(task: dict) -> dict:
    """Simulate one stent in one section polygon; plain dict in, picklable dict out.

    ``task`` keys: ``index``, ``section``, ``polygon`` (list of [x, y], mm),
    ``circumference_mm``, ``center_mm``, ``n_stent_nodes``, ``n_wall_nodes``, ``engine``,
    ``quality``. The aorta scene reads the polygon from a CSV in a private temporary folder
    (scenes take walls from files only).
    """
    from .scenario import scene_from_dict
    from .simulation import simulate

    t0 = time.perf_counter()
    out: dict[str, Any] = {"index": task["index"], "section": task["section"]}
    try:
        with tempfile.TemporaryDirectory(prefix="stent_select_") as tmp:
            csv = Path(tmp) / f"{task['section']}.csv"
            _write_points_csv(csv, task["polygon"])
            scene = scene_from_dict(
                {
                    "name": f"select-{task['index']}-{task['section']}",
                    "aorta": {
                        "shape": "points",
                        "points_file": str(csv),
                        "n_nodes": task["n_wall_nodes"],
                        "resample": True,
                    },
                    "stent": {
                        "circumference_mm": task["circumference_mm"],
                        "n_nodes": task["n_stent_nodes"],
                        "center_mm": list(task["center_mm"]),
                    },
                    "simulation": {"engine": task["engine"], "quality": task["quality"]},
                }
            )
            res = simulate(scene, engine=task["engine"])
    except SimulationUnstable as exc:
        out.update(status="unstable", message=str(exc))
    except InputError as exc:
        out.update(status="error", message=str(exc))
    else:
        sealed = res.seal is not None and bool(res.seal.sealed)
        out.update(
            status="sealed" if sealed else "not sealed",
            run_status=res.raw.status,
            risk=None if res.risk is None else float(res.risk.value),
            seal=None if res.seal is None else res.seal.to_dict(),
            risk_detail=None if res.risk is None else res.risk.to_dict(),
            seal_result=res.seal,
            steps=int(res.raw.steps),
            stent_xy=np.array(res.stent_xy, dtype=float),
            aorta_xy=np.array(res.aorta_xy, dtype=float),
            aorta_initial_xy=np.array(res.model.aorta.init_xy, dtype=float),
            flags=tuple(res.flags),
        )
    out["wall_time_s"] = time.perf_counter() - t0
    return out


def _section_run(d: dict) -> SectionRun:
    keys = {
        "status",
        "run_status",
        "risk",
        "seal",
        "risk_detail",
        "seal_result",
        "wall_time_s",
        "steps",
        "stent_xy",
        "aorta_xy",
        "aorta_initial_xy",
        "flags",
        "message",
    }
    return SectionRun(section=d["section"], **{k: v for k, v in d.items() if k in keys})


# --------------------------------------------------------------------------------------------
# selection
# --------------------------------------------------------------------------------------------


def _check_choice(name: str, value, allowed) -> None:
    if value not in allowed:
        raise InputError(f"{name} = {value!r}: must be one of {', '.join(map(str, allowed))}")


def _check_int(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise InputError(f"{name} = {value!r}: must be an integer >= {minimum}")
    return value


def _polygon(poly, name: str) -> np.ndarray:
    try:
        p = section_from_points(poly)
    except InputError as exc:
        raise InputError(f"{name}: {exc}") from None
    return np.asarray(p, dtype=float)


def _fmt_run(r: SectionRun) -> str:
    if r.ok:
        return f"{r.status}, risk {r.risk:.2f}"
    return f"{r.status} ({r.message.split(';')[0][:80]})"


def select_devices(
    proximal_polygon_mm,
    *,
    distal_polygon_mm=None,
    landing_length_mm: float | None = None,
    stent_length_mm: float | None = None,
    catalog: Catalog | str | Path | None = None,
    engine: str = "reference",
    jobs: int = 1,
    progress: ProgressFn | None = None,
    quality: str = "fast",
    n_stent_nodes: int = 10,
    n_wall_nodes: int = 40,
    families: Sequence[str] | None = None,
    confidence: Sequence[str] = ("V", "V-peer", "D"),
    neck_measure: str = "area",
    extra: dict | None = None,
) -> SelectionResult:
    """Filter the catalog for a landing zone, simulate every candidate and rank by risk.

    Parameters
    ----------
    proximal_polygon_mm : array_like or str or Path
        Proximal cross-section, (N, 2) mm in its plane (either orientation), or a CSV path
        ``x_mm,y_mm``.
    distal_polygon_mm : array_like or str or Path, optional
        Distal cross-section; each candidate is simulated there too.
    landing_length_mm : float, optional
        Proximal seal-zone length, mm, compared with the IFU minimum neck length.
    stent_length_mm : float, optional
        Distance between the proximal and distal planes, mm; devices are kept only if one
        catalog length is <= it.
    catalog : Catalog or path, optional
        Device catalog (default: the packaged one).
    engine : str
        ``"reference"`` or ``"pymunk"``.
    jobs : int
        Worker processes; 1 runs in this process. Results do not depend on it.
    progress : callable, optional
        ``progress(done, total, candidate_result)`` after each finished candidate (all its
        sections), in this process, in completion order; ``candidate_result.rank`` is 0 there
        (not ranked yet).
    quality : str
        ``"fast"``, ``"balanced"`` or ``"accurate"`` (time-step fraction of the runs).
    n_stent_nodes, n_wall_nodes : int
        Ring discretisation of the runs (the wall polygon is resampled to ``n_wall_nodes``).
    families : sequence of str, optional
        Restrict the catalog to these family keys.
    confidence : sequence of str
        Catalog confidence tags accepted (see :func:`stent_pymunk.catalog.candidates`).
    neck_measure : str
        Which section diameter is the neck: a key of :data:`NECK_MEASURES` (default the
        area-equivalent diameter).
    extra : dict, optional
        Provenance stored in the result (JSON-safe values).

    Returns
    -------
    SelectionResult
        Ranked candidates; ``indicated`` False with ``reasons`` when the catalog has no
        device for the neck (then nothing is simulated).

    Raises
    ------
    InputError
        Bad polygon, catalog, family, engine, quality, node count or job count.
    """
    t_start = time.perf_counter()
    _check_choice("engine", engine, ("reference", "pymunk"))
    _check_choice("quality", quality, ("fast", "balanced", "accurate"))
    _check_choice("neck_measure", neck_measure, tuple(NECK_MEASURES))
    jobs = _check_int("jobs", jobs, 1)
    n_stent_nodes = _check_int("n_stent_nodes", n_stent_nodes, 3)
    n_wall_nodes = _check_int("n_wall_nodes", n_wall_nodes, 3)
    prox = _polygon(proximal_polygon_mm, "proximal section")
    dist = None if distal_polygon_mm is None else _polygon(distal_polygon_mm, "distal section")
    m_prox = section_metrics(prox)
    m_dist = None if dist is None else section_metrics(dist)
    if not isinstance(catalog, Catalog):
        catalog = load_catalog(catalog)
    neck = float(getattr(m_prox, NECK_MEASURES[neck_measure]))
    sel = candidates(
        catalog,
        neck,
        landing_length_mm,
        stent_length_mm=stent_length_mm,
        confidence=tuple(confidence),
        families=None if families is None else tuple(families),
    )

    from .sizing.criteria import static_criteria

    statics = []
    tasks = []
    sections = [("proximal", prox, m_prox)] + ([] if dist is None else [("distal", dist, m_dist)])
    for i, cand in enumerate(sel.candidates):
        circ = math.pi * cand.device.proximal_diameter_mm
        statics.append(
            static_criteria(
                aorta_circumference_mm=m_prox.perimeter_mm,
                aorta_area_mm2=m_prox.area_mm2,
                stent_circumference_mm=circ,
            )
        )
        for name, poly, m in sections:
            tasks.append(
                {
                    "index": i,
                    "section": name,
                    "polygon": poly.tolist(),
                    "circumference_mm": circ,
                    "center_mm": [float(m.centroid_mm[0]), float(m.centroid_mm[1])],
                    "n_stent_nodes": n_stent_nodes,
                    "n_wall_nodes": n_wall_nodes,
                    "engine": engine,
                    "quality": quality,
                }
            )

    runs: dict[int, dict[str, SectionRun]] = {i: {} for i in range(len(sel.candidates))}
    n_sections = len(sections)
    total = len(sel.candidates)
    done = 0

    def _collect(d: dict) -> None:
        nonlocal done
        i = d["index"]
        runs[i][d["section"]] = _section_run(d)
        if len(runs[i]) == n_sections:
            done += 1
            if progress is not None:
                progress(done, total, _candidate(i, rank=0))

    def _candidate(i: int, rank: int) -> CandidateResult:
        cand = sel.candidates[i]
        st = statics[i]
        return CandidateResult(
            rank=rank,
            device=cand.device,
            nominal_diameter_mm=cand.device.proximal_diameter_mm,
            oversize=cand.oversizing,
            in_oversizing_window=cand.in_oversizing_window,
            lengths_fitting_mm=cand.lengths_fitting_mm,
            static=st.to_dict(),
            static_all_fit=bool(st.circumference.fits and st.oversizing.fits),
            proximal=runs[i]["proximal"],
            distal=runs[i].get("distal"),
        )

    used_jobs = min(jobs, max(1, len(tasks)))
    if used_jobs <= 1 or len(tasks) <= 1:
        used_jobs = 1
        for t in tasks:
            _collect(_run_section_task(t))
    else:
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=used_jobs, mp_context=ctx) as pool:
            futures = [pool.submit(_run_section_task, t) for t in tasks]
            for fut in as_completed(futures):
                _collect(fut.result())

    unranked = [_candidate(i, 0) for i in range(total)]

    def key(i: int):
        c = unranked[i]
        r = c.risk
        return (r is None, math.inf if r is None else r, abs(c.oversize), c.label)

    order = sorted(range(total), key=key)
    ranked = tuple(_candidate(i, k) for k, i in enumerate(order, start=1))
    return SelectionResult(
        proximal_metrics=m_prox,
        distal_metrics=m_dist,
        neck_measure=neck_measure,
        neck_diameter_mm=neck,
        selection=sel,
        candidates=ranked,
        engine=engine,
        quality=quality,
        jobs=used_jobs,
        n_stent_nodes=n_stent_nodes,
        n_wall_nodes=n_wall_nodes,
        wall_time_s=time.perf_counter() - t_start,
        proximal_polygon_mm=prox,
        distal_polygon_mm=dist,
        extra=dict(extra or {}),
    )


# --------------------------------------------------------------------------------------------
# output
# --------------------------------------------------------------------------------------------


def format_selection_table(result: SelectionResult) -> str:
    """Plain-text summary: the section, then one row per ranked candidate (or the reasons).

    Parameters
    ----------
    result : SelectionResult
        From :func:`select_devices`.

    Returns
    -------
    str
        Lines without a trailing newline.
    """
    m = result.proximal_metrics
    lines = [
        f"proximal section: perimeter {m.perimeter_mm:.1f} mm, area {m.area_mm2:.0f} mm^2, "
        f"D_area {m.diameter_area_eq_mm:.1f} mm, D_perim {m.diameter_perimeter_eq_mm:.1f} mm, "
        f"caliper {m.caliper_min_mm:.1f}/{m.caliper_max_mm:.1f} mm",
    ]
    if result.distal_metrics is not None:
        d = result.distal_metrics
        lines.append(
            f"distal section:   perimeter {d.perimeter_mm:.1f} mm, area {d.area_mm2:.0f} mm^2, "
            f"D_area {d.diameter_area_eq_mm:.1f} mm, D_perim {d.diameter_perimeter_eq_mm:.1f} mm"
        )
    lines.append(
        f"neck diameter ({result.neck_measure}): {result.neck_diameter_mm:.2f} mm "
        f"(matched as {result.selection.neck_matched_mm:g} mm)"
    )
    if not result.indicated:
        lines.append("no device of the catalog is indicated:")
        lines += [f"  - {r}" for r in result.reasons]
        return "\n".join(lines)
    has_distal = result.distal_metrics is not None
    head = ["rank", "device", "D mm", "oversize", "static", "proximal"]
    if has_distal:
        head.append("distal")
    head += ["risk", "time s"]
    rows = []
    for c in result.candidates:
        row = [
            str(c.rank),
            c.label,
            f"{c.nominal_diameter_mm:g}",
            f"{100 * c.oversize:+.1f} %",
            "fits" if c.static_all_fit else "fails",
            _fmt_run(c.proximal),
        ]
        if has_distal:
            row.append(_fmt_run(c.distal))
        row += ["-" if c.risk is None else f"{c.risk:.3f}", f"{c.wall_time_s:.1f}"]
        rows.append(row)
    widths = [max(len(h), *(len(r[j]) for r in rows)) for j, h in enumerate(head)]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    lines.append(fmt.format(*head))
    lines.append("-" * (sum(widths) + 2 * (len(widths) - 1)))
    lines += [fmt.format(*r) for r in rows]
    best = result.best
    if best is not None:
        lines.append(f"lowest risk: {best.label} (risk {best.risk:.3f})")
    else:
        lines.append("no candidate run finished; see the statuses")
    if result.reasons:
        lines.append("filtered out:")
        lines += [f"  - {r}" for r in result.reasons]
    return "\n".join(lines)


def _short_label(c: CandidateResult) -> str:
    d = c.device
    return f"#{c.rank} {d.family.split(' (')[0]} {d.proximal_diameter_mm:g} mm"


def write_selection_outputs(result: SelectionResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``selection.json`` and ``candidates.png`` (poses side by side) into ``out_dir``.

    Parameters
    ----------
    result : SelectionResult
        From :func:`select_devices`.
    out_dir : str or Path
        Output folder (created).

    Returns
    -------
    dict[str, Path]
        ``"selection"`` and, when at least one run finished, ``"candidates"``.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {str(out_dir)!r}: cannot create the folder ({exc})") from None
    paths: dict[str, Path] = {}
    text = json.dumps(result.to_dict(), indent=1, allow_nan=False)
    p = out / "selection.json"
    p.write_text(text + "\n", encoding="utf-8")
    paths["selection"] = p
    cases = []
    has_distal = result.distal_metrics is not None
    for c in result.candidates:
        for r in c.runs:
            if not r.ok:
                continue
            label = _short_label(c) + (f" ({r.section})" if has_distal else "")
            label += f"\nrisk {r.risk:.2f}, oversize {100 * c.oversize:+.0f} %"
            cases.append(
                {
                    "wall_xy": r.aorta_xy,
                    "stent_xy": r.stent_xy,
                    "seal": r.seal_result,
                    "label": label,
                    "wall_initial_xy": r.aorta_initial_xy,
                }
            )
    if cases:
        from . import render

        ncols = 2 if has_distal else min(len(cases), 4)
        paths["candidates"] = render.plot_poses_side_by_side(
            out / "candidates.png",
            cases,
            ncols=ncols,
            title=f"candidates, ranked by risk ({result.engine} engine, {result.quality})",
        )
    return paths


# --------------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------------


def add_select_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of ``stent-pymunk select`` to ``parser``; returns it."""
    g = parser.add_argument_group("landing zone from a mesh")
    g.add_argument("--mesh", help="lumen surface (.vtp or .stl), mm")
    g.add_argument("--centerline", help="centerline (.vtp polyline or .csv x_mm,y_mm,z_mm)")
    g.add_argument("--proximal", type=float, help="arc length of the proximal plane, mm")
    g.add_argument("--distal", type=float, help="arc length of the distal plane, mm")
    g.add_argument(
        "--reverse-centerline", action="store_true", help="arc length 0 at the other end"
    )
    f = parser.add_argument_group("landing zone from section files")
    f.add_argument("--section", help="proximal section CSV (x_mm,y_mm)")
    f.add_argument("--distal-section", help="distal section CSV (x_mm,y_mm)")
    parser.add_argument("--catalog", help="device catalog TOML (default: the packaged one)")
    parser.add_argument(
        "--family",
        action="append",
        help="restrict to this device family key (repeatable)",
    )
    parser.add_argument(
        "--landing-length", type=float, help="proximal seal-zone length, mm (IFU minimum)"
    )
    parser.add_argument(
        "--stent-length",
        type=float,
        help="distance between the stent planes, mm (default with --distal: along the centerline)",
    )
    parser.add_argument(
        "--neck-measure",
        choices=list(NECK_MEASURES),
        default="area",
        help="section diameter compared with the IFU bands (default: area)",
    )
    parser.add_argument("--engine", choices=["reference", "pymunk"], default="reference")
    parser.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="parallel candidate runs (0 = all cores; default 1)",
    )
    parser.add_argument("--out", default=str(Path("out") / "select"), help="output folder")
    parser.add_argument("--quality", choices=["fast", "balanced", "accurate"], default="fast")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    return parser


def _require_file(flag: str, value: str) -> Path:
    p = Path(value)
    if not p.is_file():
        raise InputError(f"{flag} {value!r}: no such file")
    return p


def _progress_printer(stream) -> ProgressFn:
    def show(done: int, total: int, c: CandidateResult) -> None:
        runs = "; ".join(
            (f"{r.section} " if c.distal is not None else "") + _fmt_run(r) for r in c.runs
        )
        print(f"[{done}/{total}] {c.label}: {runs} ({c.wall_time_s:.1f} s)", file=stream)
        stream.flush()

    return show


def run_select_command(args: argparse.Namespace) -> int:
    """Handler of ``stent-pymunk select``: select, print the table, write the outputs.

    Returns
    -------
    int
        0 (also when no device is indicated: that is an answer, printed with its reasons).

    Raises
    ------
    InputError
        Missing or conflicting inputs, unreadable files, a plane beyond the centerline, a plane
        that misses the mesh or meets no closed loop, bad options.
    """
    mesh_mode = any(getattr(args, k) is not None for k in ("mesh", "centerline", "proximal"))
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
    jobs = args.jobs
    if jobs is None or jobs < 0:
        raise InputError(f"--jobs {jobs}: must be >= 0 (0 = all cores)")
    if jobs == 0:
        jobs = os.cpu_count() or 1
    out = Path(args.out)
    stent_length = args.stent_length
    extra: dict[str, Any] = {}
    sections = {}
    mesh = cl = None
    if mesh_mode:
        missing = [k for k in ("mesh", "centerline", "proximal") if getattr(args, k) is None]
        if missing:
            raise InputError(
                "select: mesh input needs " + ", ".join(f"--{k}" for k in missing) + " as well"
            )
        if args.distal_section is not None:
            raise InputError("select: --distal-section goes with --section; use --distal S_MM")
        from .anatomy import read_centerline, read_surface, section_at

        mesh = read_surface(_require_file("--mesh", args.mesh))
        cl = read_centerline(
            _require_file("--centerline", args.centerline), reverse=args.reverse_centerline
        )
        marks = {"proximal": args.proximal}
        if args.distal is not None:
            marks["distal"] = args.distal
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
        prox_poly = sections["proximal"].polygon_mm
        dist_poly = sections["distal"].polygon_mm if "distal" in sections else None
        if dist_poly is not None and stent_length is None:
            stent_length = abs(args.distal - args.proximal)
        extra["input"] = {
            "mesh": str(args.mesh),
            "centerline": str(args.centerline),
            "centerline_length_mm": cl.length_mm,
            "reverse_centerline": bool(args.reverse_centerline),
            "proximal_s_mm": args.proximal,
            "distal_s_mm": args.distal,
            "planes": {k: v.plane.to_dict() for k, v in sections.items()},
        }
    else:
        if args.section is None:
            raise InputError("select: --distal-section needs --section (the proximal one)")
        if args.distal is not None:
            raise InputError("select: --distal S_MM goes with --mesh; use --distal-section")
        prox_poly = section_from_points(_require_file("--section", args.section))
        dist_poly = None
        if args.distal_section is not None:
            dist_poly = section_from_points(_require_file("--distal-section", args.distal_section))
        extra["input"] = {"section": str(args.section), "distal_section": args.distal_section}
    extra["input"]["landing_length_mm"] = args.landing_length
    extra["input"]["stent_length_mm"] = stent_length
    result = select_devices(
        prox_poly,
        distal_polygon_mm=dist_poly,
        landing_length_mm=args.landing_length,
        stent_length_mm=stent_length,
        catalog=args.catalog,
        engine=args.engine,
        jobs=jobs,
        progress=None if args.quiet else _progress_printer(sys.stderr),
        quality=args.quality,
        families=args.family,
        neck_measure=args.neck_measure,
        extra=extra,
    )
    paths = write_selection_outputs(result, out)
    if mesh_mode:
        from .anatomy import plots

        paths["anatomy"] = plots.save_centerline_png(
            out / "anatomy.png", cl, list(sections.values()), mesh=mesh
        )
        for name, sec in sections.items():
            paths[f"section_{name}"] = plots.save_section_png(out / f"section_{name}.png", sec)
    print(format_selection_table(result))
    for key, path in paths.items():
        print(f"{key}: {path}")
    return 0
