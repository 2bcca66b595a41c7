"""Result records of ``select``: one simulation run, one candidate, the whole selection."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..anatomy.metrics import SectionMetrics
from ..sizing.ifu import DeviceAssessment, SizingResult
from ..sizing.lights import simulation_light
from ..sizing.verdicts import Light
from .options import NECK_MEASURES

__all__ = ["NECK_MEASURES", "SCHEMA", "SCHEMA_VERSION", "SimRun", "Candidate", "SelectionResult"]

SCHEMA = "stent_pymunk.selection"
#: 2: IFU-first lights and lexicographic ranking (version 1 had the risk score); see
#: ``docs/selection.md``.
SCHEMA_VERSION = 2


def _xy(a) -> list[list[float]]:
    return [[float(x), float(y)] for x, y in np.asarray(a, dtype=float)]


def _section(metrics: SectionMetrics | None, polygon) -> dict | None:
    return None if metrics is None else {"metrics": metrics.to_dict(), "polygon_mm": _xy(polygon)}


@dataclass(frozen=True, eq=False)
class SimRun:
    """One simulation of one stent diameter in one section (shared by the devices using it).

    ``stent_diameter_mm``: the free diameter, with the device's radial-force law
    (``stent_law``) or the generic one (the report's, scaled); ``status``: ``"sealed"``,
    ``"not sealed"``, ``"unstable"`` or ``"error"`` (``message`` says why); ``run_status``: the
    engine's end state (None: it did not run); ``seal``: ``SealResult.to_dict()`` and
    ``seal_result`` the object (for the figure); ``wall_time_s``: build + run + analysis;
    ``stent_xy``, ``aorta_xy``, ``aorta_initial_xy``: the poses, mm; ``ep_kpa``: the wall's Ep
    of a calibrated-set run (None: the report set, ``parameter_set``); ``probe``: the
    start-spread (:mod:`.probes`) when the probes ran; ``start``: ``"crimped"``, or the
    equilibrium the run continued from (``SimTask.warm``).
    """

    section: str
    stent_diameter_mm: float
    status: str
    run_status: str | None = None
    seal: dict[str, Any] | None = None
    seal_result: Any = None
    wall_time_s: float = 0.0
    steps: int = 0
    stent_xy: np.ndarray | None = None
    aorta_xy: np.ndarray | None = None
    aorta_initial_xy: np.ndarray | None = None
    flags: tuple[str, ...] = ()
    message: str = ""
    ep_kpa: float | None = None
    parameter_set: str = "report"
    stent_law: str = "generic"
    probe: Any = None
    contact_n_per_m: float | None = None  # stent-on-wall force per length (fixation)
    start: str = "crimped"

    @property
    def ok(self) -> bool:
        """The run finished and was analysed."""
        return self.seal is not None

    def light(self) -> Light:
        """The simulation advisory of this run alone (``sizing.lights.simulation_light``)."""
        return simulation_light((self,))

    def to_dict(self) -> dict:
        """JSON-safe dict (final poses included)."""
        return {
            "section": self.section,
            "stent_diameter_mm": self.stent_diameter_mm,
            "status": self.status,
            "run_status": self.run_status,
            "seal": self.seal,
            "wall_time_s": float(self.wall_time_s),
            "steps": int(self.steps),
            "stent_final_mm": None if self.stent_xy is None else _xy(self.stent_xy),
            "aorta_final_mm": None if self.aorta_xy is None else _xy(self.aorta_xy),
            "flags": list(self.flags),
            "message": self.message,
            "ep_kpa": self.ep_kpa,
            "parameter_set": self.parameter_set,
            "stent_law": self.stent_law,
            "start_spread": None if self.probe is None else self.probe.to_dict(),
            "start": self.start,
        }


@dataclass(frozen=True, eq=False)
class Candidate:
    """One assessed device (or family without a size) and its shared simulation, if any.

    ``sim``: its diameter's run in the proximal section (None: not simulated); ``sims``: all
    its runs (calibrated set without the patient's Ep: one per end of the Ep range; empty: just
    ``sim``); ``seal_zone``: its run along the seal zone (``select --seal-zone``).
    """

    assessment: DeviceAssessment
    sim: SimRun | None = None
    seal_zone: Any = None
    sims: tuple[SimRun, ...] = ()

    @property
    def label(self) -> str:
        """The device label."""
        return self.assessment.label

    @property
    def rank(self) -> int:
        """1 = best; ties share a rank."""
        return self.assessment.rank

    @property
    def lights(self) -> tuple[Light, ...]:
        """The assessment's lights and the simulation advisory."""
        runs = self.sims or (() if self.sim is None else (self.sim,))
        dev = self.assessment.device
        cal = dev is not None and dev.radial_force.calibrated
        extra = (simulation_light(runs, device_calibrated=cal),) if runs else ()
        probes = [r.probe for r in runs if r.probe is not None]
        if probes:  # one start-spread light: a run whose verdict depends on the start, if any
            extra = (*extra, next((p for p in probes if not p.agree), probes[0]).light())
        if self.seal_zone is not None:
            extra = (*extra, self.seal_zone.light())
        return (*self.assessment.lights, *extra)

    def to_dict(self) -> dict:
        """JSON-safe dict."""
        d = self.assessment.to_dict()
        d["lights"] = [x.to_dict() for x in self.lights]
        d["simulation"] = None if self.sim is None else self.sim.to_dict()
        if len(self.sims) > 1:
            d["simulations_ep_range"] = [r.to_dict() for r in self.sims]
        return d


@dataclass(frozen=True, eq=False)
class SelectionResult:
    """Outcome of :func:`~stent_pymunk.selection.pipeline.select_devices` (``selection.json``).

    The section metrics and polygons (CCW, mm; distal None when not given), the
    ``neck_measure`` (:data:`NECK_MEASURES`) used as the neck diameter, the IFU-first
    ``sizing``, the ``candidates`` in rank order, the distinct simulations ``runs`` (one per
    stent diameter and law; calibrated set without the patient's Ep: one per end of its range),
    the simulation settings, and ``extra`` (provenance and inputs, merged into ``to_dict``).
    In a notebook it shows as the device table (``_repr_html_``); ``to_dataframe()``.
    """

    proximal_metrics: SectionMetrics
    distal_metrics: SectionMetrics | None
    neck_measure: str
    sizing: SizingResult
    candidates: tuple[Candidate, ...]
    runs: tuple[SimRun, ...]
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
    def inside(self) -> tuple[Candidate, ...]:
        """Candidates with a size that are not outside IFU (and can be sized)."""
        return tuple(
            c
            for c in self.candidates
            if c.assessment.device is not None and c.assessment.group == 0
        )

    def __repr__(self) -> str:  # the dataclass' repr was a 60 kB dump in a notebook
        n, runs = len(self.candidates), len(self.runs)
        return f"<SelectionResult: {self.sizing.headline}; {n} candidates, {runs} simulations>"

    def _repr_html_(self) -> str:
        """The device table with its lights, legend and references (Jupyter)."""
        from .html import notebook_html

        return notebook_html(self)

    def to_dataframe(self):
        """One row per candidate (``report.selection_rows``) as a :class:`pandas.DataFrame`."""
        from ..sweep.table import pandas
        from .report import selection_rows

        return pandas().DataFrame(selection_rows(self))

    def to_dict(self) -> dict:
        """JSON-safe dict (schema ``stent_pymunk.selection``, version 2)."""
        d = {
            "schema": SCHEMA,
            "schema_version": SCHEMA_VERSION,
            "note": "not for clinical use; lights are planning aids (docs/selection.md)",
            "neck_measure": self.neck_measure,
            "proximal": _section(self.proximal_metrics, self.proximal_polygon_mm),
            "distal": _section(self.distal_metrics, self.distal_polygon_mm),
            **self.sizing.to_dict(),
            "candidates": [c.to_dict() for c in self.candidates],
            "simulations": len(self.runs),
            "engine": self.engine,
            "quality": self.quality,
            "jobs": self.jobs,
            "n_stent_nodes": self.n_stent_nodes,
            "n_wall_nodes": self.n_wall_nodes,
            "wall_time_s": self.wall_time_s,
        }
        d.pop("assessments", None)
        d.update(self.extra)
        return d
