"""One run request: :class:`RunOptions` (validated once) and its :class:`SimTask` s.

``select``, ``sizes``, the seal zone, the probes and the cohort sweep build their simulations
from one :class:`RunOptions` (engine, quality, solver, node counts, parameter set, Ep, pulse
pressure, jobs, probes) through :meth:`RunOptions.tasks`; each :class:`SimTask` is frozen plain
data that :func:`.pipeline.task_scene` turns into a scene and :func:`.pipeline.run_tasks` runs
(in this process, a process pool or a Dask client). Importable without numpy.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..engines.names import QUALITIES, SOLVERS
from ..errors import InputError

__all__ = ["ENGINES", "QUALITIES", "NECK_MEASURES", "RunOptions", "SimTask"]

#: Engines ``select`` can use ("none": no simulation, lights only).
ENGINES: tuple[str, ...] = ("pymunk", "reference", "none")
#: Which section diameter is the neck diameter -> SectionMetrics attribute.
NECK_MEASURES: dict[str, str] = {
    "area": "diameter_area_eq_mm",
    "perimeter": "diameter_perimeter_eq_mm",
    "caliper_min": "caliper_min_mm",
    "caliper_max": "caliper_max_mm",
}


def _parameter_sets() -> tuple[str, ...]:
    from ..params import PARAMETER_SETS

    return PARAMETER_SETS


def _one_of(allowed: Callable[[], tuple], optional: bool = False) -> Callable[[Any], str]:
    def check(v) -> str:
        ok = (optional and v is None) or v in allowed()
        return "" if ok else f"must be one of {', '.join(map(str, allowed()))}"

    return check


def _integer(lo: int, hi: int | None = None) -> Callable[[Any], str]:
    def check(v) -> str:
        ok = not isinstance(v, bool) and isinstance(v, int) and lo <= v <= (hi or v)
        return "" if ok else f"must be an integer >= {lo}" + (f" and <= {hi}" if hi else "")

    return check


def _positive_or_none(v) -> str:
    number = isinstance(v, int | float) and not isinstance(v, bool)
    ok = v is None or (number and math.isfinite(v) and v > 0)
    return "" if ok else "must be a finite number > 0"


def _boolean(v) -> str:
    return "" if isinstance(v, bool) else "must be True or False"


#: field -> check of :class:`RunOptions` (an empty string: fine), in message order.
_CHECKS: dict[str, Callable[[Any], str]] = {
    "engine": _one_of(lambda: ENGINES),
    "quality": _one_of(lambda: QUALITIES),
    "solver": _one_of(lambda: SOLVERS, optional=True),
    "n_stent_nodes": _integer(3),
    "n_wall_nodes": _integer(3),
    "parameter_set": _one_of(_parameter_sets),
    "ep_kpa": _positive_or_none,
    "pulse_pressure_mmhg": _positive_or_none,
    "jobs": _integer(1),
    "probes": _integer(0, 3),
    "warm_start": _boolean,
}


@dataclass(frozen=True)
class SimTask:
    """One simulation: a stent diameter in a section under one parameter set (picklable).

    ``polygon`` is the validated section, mm; ``center_mm`` the crimped stent's centre (the
    section's area centroid); ``start`` a uniqueness probe's ``(turn deg, dx mm, dy mm)``;
    ``params`` the :class:`~stent_pymunk.params.ModelParams` of the run (None: the defaults,
    the report set); ``ep_kpa`` and ``stent_law`` label the run; ``warm``: the run starts from
    the final pose of the task before it in its list (:func:`.pipeline.run_tasks`), when that
    one ran (a quasi-static continuation, :func:`~stent_pymunk.engines.model.continued`).
    """

    section: str
    polygon: tuple[tuple[float, float], ...]
    center_mm: tuple[float, float]
    diameter: float
    engine: str
    quality: str
    solver: str
    n_stent_nodes: int
    n_wall_nodes: int
    parameter_set: str
    params: Any = None
    ep_kpa: float | None = None
    stent_law: str = "generic"
    start: tuple[float, float, float] | None = None
    t_max_s: float | None = None
    tissue: Any = None  # a label-map slice's AortaSpec tissue fields (SectionTissue)
    warm: bool = False

    @property
    def self_contact(self) -> bool:
        """Whether the run has the stent's self-contact: calibrated-set quasi-static runs.

        At high oversizing such a run can fold, and a folded ring without it passes through
        itself (``docs/infolding.md``, "Sizing runs"); the pose is bit for bit unchanged when
        the ring does not touch itself. The report set and physical-time runs keep it off.
        """
        return self.parameter_set == "calibrated" and self.solver == "quasi_static"


@dataclass(frozen=True)
class RunOptions:
    """How the simulations of one command run; every field checked once, here.

    - ``engine, quality``: :data:`ENGINES` (``"none"``: no simulation) and :data:`QUALITIES`.
    - ``solver``: ``"dynamic"`` or ``"quasi_static"``; None: quasi-static for the calibrated set,
      physical time for the report set.
    - ``n_stent_nodes, n_wall_nodes``: Ring discretisation (>= 3).
    - ``parameter_set``: ``"calibrated"`` (``docs/calibration.md``) or ``"report"`` (Table 5.1
      tuning; no Ep).
    - ``ep_kpa, pulse_pressure_mmhg``: The patient's Ep (None: each run at both ends of
      ``laws.support.EP_RANGE_PA``) and pulse pressure (None:
      ``params.CALIBRATED_LUMEN_PRESSURE_MMHG``); calibrated set only.
    - ``jobs``: Largest number of worker processes (results do not depend on it).
    - ``probes``: Uniqueness probes per run, 0-3 (:mod:`.probes`).
    - ``warm_start``: A quasi-static diameter's later Ep ends continue from its first end's
      equilibrium where the wall holds it all round (:func:`.pipeline.run_chain`); False:
      every run starts crimped.
    """

    engine: str = "pymunk"
    quality: str = "fast"
    solver: str | None = None
    n_stent_nodes: int = 10
    n_wall_nodes: int = 40
    parameter_set: str = "calibrated"
    ep_kpa: float | None = None
    pulse_pressure_mmhg: float | None = None
    jobs: int = 1
    probes: int = 0
    warm_start: bool = True

    def __post_init__(self) -> None:
        bad = [(k, getattr(self, k), check(getattr(self, k))) for k, check in _CHECKS.items()]
        errors = [f"{k} = {v!r}: {msg}" for k, v, msg in bad if msg]
        if not errors and self.parameter_set == "report" and self.ep_kpa is not None:
            errors.append(
                f"ep_kpa = {self.ep_kpa!r}: the report parameter set has no Ep (Table 5.1 "
                "tuning); use the calibrated set"
            )
        if errors:
            raise InputError("; ".join(errors))

    @classmethod
    def of(cls, options: RunOptions | None = None, **fields) -> RunOptions:
        """``options`` (default: the defaults) with ``fields`` changed, checked once."""
        return dataclasses.replace(options or cls(), **fields)

    def simulating(self) -> RunOptions:
        """These options, refused when the engine is ``"none"`` (a command that must run)."""
        if self.engine == "none":
            raise InputError("engine = 'none': must be pymunk or reference")
        return self

    @property
    def run_solver(self) -> str:
        """The solver of every run (:attr:`solver`, else the parameter set's)."""
        if self.solver is not None:
            return self.solver
        return "quasi_static" if self.parameter_set == "calibrated" else "dynamic"

    @property
    def ep_list_kpa(self) -> tuple[float | None, ...]:
        """The Ep of each run per diameter, kPa: (None,) for the report set."""
        if self.parameter_set == "report":
            return (None,)
        if self.ep_kpa is not None:
            return (float(self.ep_kpa),)
        from ..laws.support import EP_RANGE_PA

        return (EP_RANGE_PA[0] / 1e3, EP_RANGE_PA[1] / 1e3)

    @property
    def pulse_pressure(self) -> float:
        """The pulse pressure of the calibrated runs, mmHg."""
        from ..params import CALIBRATED_LUMEN_PRESSURE_MMHG

        p = self.pulse_pressure_mmhg
        return CALIBRATED_LUMEN_PRESSURE_MMHG if p is None else float(p)

    def for_anatomy(self, anatomy) -> RunOptions:
        """The patient's Ep and pulse pressure of ``anatomy`` where these options give none."""
        if self.parameter_set == "report" or anatomy is None:
            return self
        ep, pp = self.ep_kpa, self.pulse_pressure_mmhg
        ep = anatomy.ep_kpa if ep is None else ep
        pp = anatomy.pulse_pressure_mmhg if pp is None else pp
        return RunOptions.of(self, ep_kpa=ep, pulse_pressure_mmhg=pp)

    def params(self, ep_kpa: float | None, stent_law_points=None):
        """The :class:`~stent_pymunk.params.ModelParams` of a calibrated run at ``ep_kpa``."""
        if ep_kpa is None:
            return None
        from ..params import parameter_set

        return parameter_set(
            "calibrated",
            ep_pa=1e3 * ep_kpa,
            lumen_pressure_mmHg=self.pulse_pressure,
            stent_law_points=stent_law_points,
        )

    def task(self, polygon, center_mm, diameter: float, ep_kpa=None, **fields) -> SimTask:
        """One :class:`SimTask` of these options (``fields``: section, stent_law, start, ...)."""
        fields.setdefault("section", "proximal")
        if "params" not in fields:
            fields["params"] = self.params(ep_kpa, fields.pop("stent_law_points", None))
        fields.pop("stent_law_points", None)
        return SimTask(
            polygon=polygon,
            center_mm=center_mm,
            diameter=float(diameter),
            engine=self.engine,
            quality=self.quality,
            solver=self.run_solver,
            n_stent_nodes=self.n_stent_nodes,
            n_wall_nodes=self.n_wall_nodes,
            parameter_set=self.parameter_set,
            ep_kpa=ep_kpa,
            **fields,
        )

    def tasks(self, at, diameters, **fields) -> list[SimTask]:
        """The runs of each diameter in ``at`` (a :func:`.pipeline.section_input`): by Ep.

        A quasi-static diameter's later Ep ends start from its first end's equilibrium when
        the wall holds it all round (``warm``, :func:`.pipeline.run_chain`; about a fifth of a
        crimped start's steps, ``docs/performance.md``).
        """
        if getattr(at, "tissue", None) and fields.get("tissue") is None:  # a file's column:
            # calcium held; thrombus as plain wall on the lumen (a lumen file gives no layer
            # thickness and no modulus has a source: the label map's proximal run does the same)
            labels = ["wall" if t == "thrombus" else t for t in at.tissue]
            fields["tissue"] = {"tissue": labels} if "calcium" in labels else None
        warm = self.warm_start and self.run_solver == "quasi_static"
        return [
            self.task(at[0], at[1], d, ep, warm=warm and k > 0, **fields)
            for d in diameters
            for k, ep in enumerate(self.ep_list_kpa)
        ]
