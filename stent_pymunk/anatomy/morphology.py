"""Neck morphology from a lumen surface and its centerline: diameters, length, angles, shape.

Arc length ``s`` runs along the centerline from its first point; **distal is increasing s**
(a centerline from the heart towards the iliac arteries). Sections are cut normal to the
centerline (:func:`stent_pymunk.anatomy.section_at`) every ``step_mm`` from the proximal
landmark (the lowest renal artery for an infrarenal neck). Definitions, with their sources in
``docs/references.md`` (``## Anatomy``), are in ``docs/anatomy.md`` ("Neck morphology"):

* per section: ``D_min`` / ``D_max`` (minimum / maximum caliper), ``D_area`` (circle of equal
  area); the neck diameter is ``D_area`` at the proximal plane;
* **neck length**: from the proximal plane to where ``D_area`` first exceeds 1.1 x the neck
  diameter (found on the section grid, then refined by bisection to 0.1 mm), or to
  ``distal_s_mm`` when that landmark is given [NeckLength10pct];
* **infrarenal angle**: angle between the neck axis (chord of the centerline from the proximal
  plane to the neck end) and the sac axis (a 40 mm chord starting one neck diameter below the
  neck end, shortened where the centerline ends; at least 10 mm) [ZenithFlexIFU]
  [PMID20939714];
* **suprarenal angle**: angle between the suprarenal axis (chord over the 20 mm above the
  proximal plane, at least 10 mm) and the neck axis; ``None`` when the centerline does not
  extend 10 mm above the proximal plane or no neck end was found [ZenithFlexIFU];
* **conicity**: change of the robust linear trend (Theil-Sen) of ``D_area`` over the first
  15 mm of the neck (10 mm if the neck is shorter than 15 mm; not assessed below 10 mm), in
  percent of the neck diameter; positive = widening distally [KPACSneo] [Dillavou];
* **focal bulge**: largest excess of ``D_area`` over its robust linear trend (Theil-Sen) along
  the neck's sections, mm [Dillavou].

The axis lengths (40 mm sac, 20 mm suprarenal, 10 mm minimum), the sac-axis offset (one neck
diameter) and the 0.1 mm refinement are
judgements of this module, not literature values. Not for clinical use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from stent_pymunk.anatomy.frames import _check_s, _check_step
from stent_pymunk.anatomy.mesh_io import Centerline, SurfaceMesh
from stent_pymunk.anatomy.sections import section_at
from stent_pymunk.errors import InputError

__all__ = [
    "NeckSectionRow",
    "NeckMorphology",
    "neck_morphology",
    "diameter_profile",
    "axis_spans",
    "ANATOMY_FIELDS",
]

NECK_END_RATIO = 1.10  # D_area > 1.1 x neck diameter ends the neck [NeckLength10pct]
SAC_AXIS_MM = 40.0  # judgement: centerline length that defines the sac axis
SUPRARENAL_AXIS_MM = 20.0  # judgement: centerline length above the proximal plane
MIN_AXIS_MM = 10.0  # judgement: shortest chord accepted for an axis
CONICITY_WINDOW_MM = (15.0, 10.0)  # "the first 10-15 mm" below the proximal plane
REFINE_MM = 0.1  # bisection tolerance of the neck end

ANATOMY_FIELDS = (
    "neck_diameter_mm",
    "neck_d_min_mm",
    "neck_d_max_mm",
    "neck_length_mm",
    "infrarenal_angle_deg",
    "suprarenal_angle_deg",
    "conicity_pct",
    "focal_bulge_mm",
)


@dataclass(frozen=True)
class NeckSectionRow:
    """Diameters of one section normal to the centerline, mm.

    Attributes
    ----------
    s_mm : float
        Arc length of the section along the centerline.
    d_min_mm, d_max_mm : float
        Minimum and maximum caliper (Feret) diameters.
    d_area_mm : float
        Diameter of the circle of equal area.
    """

    s_mm: float
    d_min_mm: float
    d_max_mm: float
    d_area_mm: float

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {
            "s_mm": self.s_mm,
            "d_min_mm": self.d_min_mm,
            "d_max_mm": self.d_max_mm,
            "d_area_mm": self.d_area_mm,
        }


@dataclass(frozen=True)
class NeckMorphology:
    """Morphology of the proximal neck (definitions in the module docstring).

    Every scalar is ``float | None``; ``None`` means "cannot be computed here" and ``notes``
    says why.

    Attributes
    ----------
    proximal_s_mm : float
        Arc length of the proximal plane.
    step_mm : float
        Spacing of the section rows.
    rows : tuple of NeckSectionRow
        Sections from the proximal plane distally, every ``step_mm``.
    neck_end_s_mm : float or None
        Arc length of the neck end (10 % rule or the given distal landmark).
    neck_diameter_mm, neck_d_min_mm, neck_d_max_mm : float
        ``D_area``, ``D_min``, ``D_max`` at the proximal plane.
    neck_length_mm : float or None
        ``neck_end_s_mm - proximal_s_mm``.
    infrarenal_angle_deg, suprarenal_angle_deg : float or None
        Angles between centerline axes, degrees.
    conicity_pct : float or None
        Change of ``D_area`` over the conicity window, % of the neck diameter.
    conicity_window_mm : float or None
        Window used for the conicity (15 or 10 mm).
    focal_bulge_mm : float or None
        Largest ``D_area`` excess over the linear trend of the neck, mm.
    notes : tuple of str
        Why a value is ``None``, and where the cutting stopped.
    """

    proximal_s_mm: float
    step_mm: float
    rows: tuple[NeckSectionRow, ...]
    neck_end_s_mm: float | None
    neck_diameter_mm: float
    neck_d_min_mm: float
    neck_d_max_mm: float
    neck_length_mm: float | None
    infrarenal_angle_deg: float | None
    suprarenal_angle_deg: float | None
    conicity_pct: float | None
    conicity_window_mm: float | None
    focal_bulge_mm: float | None
    notes: tuple[str, ...] = field(default=())

    def as_anatomy_fields(self) -> dict[str, float | None]:
        """The patient-input fields shared with sizing (``OWNERSHIP.md`` interface).

        Returns
        -------
        dict
            Exactly the keys of :data:`ANATOMY_FIELDS`.
        """
        return {k: getattr(self, k) for k in ANATOMY_FIELDS}

    def to_dict(self) -> dict:
        """JSON-ready dict: the fields, the rows and the notes."""
        d: dict = {"proximal_s_mm": self.proximal_s_mm, "step_mm": self.step_mm}
        d.update(self.as_anatomy_fields())
        d["neck_end_s_mm"] = self.neck_end_s_mm
        d["conicity_window_mm"] = self.conicity_window_mm
        d["rows"] = [r.to_dict() for r in self.rows]
        d["notes"] = list(self.notes)
        return d


def _row(mesh: SurfaceMesh, centerline: Centerline, s: float) -> NeckSectionRow:
    m = section_at(mesh, centerline, s).metrics
    return NeckSectionRow(float(s), m.caliper_min_mm, m.caliper_max_mm, m.diameter_area_eq_mm)


def _point(centerline: Centerline, s: float) -> np.ndarray:
    arc = centerline.arc_length_mm
    return np.array([np.interp(s, arc, centerline.points[:, k]) for k in range(3)])


def _axis(centerline: Centerline, s_a: float, s_b: float) -> np.ndarray:
    d = _point(centerline, s_b) - _point(centerline, s_a)
    return d / np.linalg.norm(d)


def _angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    return math.degrees(math.acos(float(np.clip(u @ v, -1.0, 1.0))))


def _theil_sen(s: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Robust linear trend at ``s``: median of pairwise slopes, median intercept [TheilSen].

    Four lines of numpy rather than a scipy dependency (``scipy.stats.theilslopes`` computes the
    same slope); robust so that one bulging section does not tilt the trend it is measured from.
    """
    i, j = np.triu_indices(len(s), k=1)
    slope = float(np.median((d[j] - d[i]) / (s[j] - s[i])))
    intercept = float(np.median(d - slope * s))
    return intercept + slope * s


def neck_morphology(
    mesh: SurfaceMesh,
    centerline: Centerline,
    proximal_s_mm: float,
    *,
    step_mm: float = 5.0,
    distal_s_mm: float | None = None,
) -> NeckMorphology:
    """Sections through the neck and its morphology (see the module docstring).

    Parameters
    ----------
    mesh : SurfaceMesh
        Lumen surface, mm.
    centerline : Centerline
        Its centerline, proximal end first (distal = increasing arc length).
    proximal_s_mm : float
        Arc length of the proximal landmark (lowest renal artery), mm.
    step_mm : float
        Spacing of the sections, mm (> 0, default 5).
    distal_s_mm : float, optional
        Arc length of the distal end of the neck; when given it defines the neck length
        instead of the 10 % rule, and the sections stop there.

    Returns
    -------
    NeckMorphology

    Raises
    ------
    InputError
        If ``step_mm`` is not > 0, a landmark lies outside the centerline, ``distal_s_mm`` is
        not greater than ``proximal_s_mm``, the proximal section cannot be cut, or the
        infrarenal angle cannot be computed (the neck is shorter than the refinement, or the
        centerline ends less than 10 mm below the neck end).
    """
    step = _check_step(step_mm)
    s0 = _check_s(centerline, proximal_s_mm, "proximal_s_mm")
    s_stop = centerline.length_mm
    if distal_s_mm is not None:
        s_stop = _check_s(centerline, distal_s_mm, "distal_s_mm")
        if s_stop <= s0:
            raise InputError(
                f"distal_s_mm = {s_stop:.6g}: must be greater than proximal_s_mm = {s0:.6g} "
                "(distal is increasing arc length)"
            )
    notes: list[str] = []
    try:
        first = _row(mesh, centerline, s0)
    except InputError as exc:
        raise InputError(f"proximal_s_mm = {s0:.6g}: the proximal section fails: {exc}") from None
    rows = [first]
    d0 = first.d_area_mm
    threshold = NECK_END_RATIO * d0
    neck_end: float | None = s_stop if distal_s_mm is not None else None
    k = 1
    while True:
        s = s0 + k * step
        if s > s_stop + 1e-9:
            break
        try:
            row = _row(mesh, centerline, min(s, s_stop))
        except InputError as exc:
            notes.append(f"sections stop at s_mm = {s:.6g}: {exc}")
            break
        if distal_s_mm is None and row.d_area_mm > threshold:
            neck_end = _refine(mesh, centerline, rows[-1].s_mm, row.s_mm, threshold, notes)
            rows.append(row)
            break
        rows.append(row)
        k += 1
    if distal_s_mm is not None and rows[-1].s_mm < s_stop - 1e-9 and not notes:
        try:
            rows.append(_row(mesh, centerline, s_stop))
        except InputError as exc:
            notes.append(f"no section at distal_s_mm = {s_stop:.6g}: {exc}")
    if neck_end is None:
        notes.append(
            f"neck length not assessed: D_area stayed <= {threshold:.1f} mm "
            f"(1.1 x {d0:.1f} mm) down to s_mm = {rows[-1].s_mm:.6g}"
        )
    length = None if neck_end is None else neck_end - s0
    infra = _infrarenal_angle(centerline, s0, neck_end, d0, notes)
    supra = _suprarenal_angle(centerline, s0, neck_end, notes)
    conicity, window = _conicity(mesh, centerline, rows, s0, neck_end, notes)
    bulge = _focal_bulge(rows, neck_end, notes)
    return NeckMorphology(
        proximal_s_mm=s0,
        step_mm=step,
        rows=tuple(rows),
        neck_end_s_mm=neck_end,
        neck_diameter_mm=d0,
        neck_d_min_mm=first.d_min_mm,
        neck_d_max_mm=first.d_max_mm,
        neck_length_mm=length,
        infrarenal_angle_deg=infra,
        suprarenal_angle_deg=supra,
        conicity_pct=conicity,
        conicity_window_mm=window,
        focal_bulge_mm=bulge,
        notes=tuple(notes),
    )


def _refine(mesh, centerline, lo: float, hi: float, threshold: float, notes: list[str]) -> float:
    """Bisection of the first ``D_area > threshold`` between two sections, to REFINE_MM."""
    while hi - lo > REFINE_MM:
        mid = 0.5 * (lo + hi)
        try:
            d = _row(mesh, centerline, mid).d_area_mm
        except InputError as exc:
            notes.append(f"neck end refined only to [{lo:.6g}, {hi:.6g}] mm: {exc}")
            break
        if d > threshold:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def sac_axis_span(centerline: Centerline, neck_end: float, neck_d_mm: float) -> tuple[float, float]:
    """Arc-length span of the sac axis: from one neck diameter below the neck end, 40 mm long.

    Near a bend the sections normal to the centerline cut obliquely into the sac and end the
    neck a few millimetres early (measured on the generated 70 deg neck: 7 mm); a chord that
    started at the neck end would then include neck and read the angle low (59 deg for 70). The
    offset of one neck diameter skips that transition (judgement); where the centerline is too
    short for it, the chord starts as far down as still leaves ``MIN_AXIS_MM``.
    """
    length = centerline.length_mm
    start = min(neck_end + neck_d_mm, max(neck_end, length - SAC_AXIS_MM))
    return start, min(start + SAC_AXIS_MM, length)


def _infrarenal_angle(
    centerline, s0: float, neck_end: float | None, neck_d_mm: float, notes: list[str]
):
    if neck_end is None:
        notes.append("infrarenal angle not assessed: no neck end (no sac below the neck)")
        return None
    if neck_end - s0 < REFINE_MM:
        raise InputError(
            f"infrarenal_angle_deg: the neck is {neck_end - s0:.3g} mm long; the neck axis "
            f"needs at least {REFINE_MM} mm of centerline"
        )
    s_start, s_end = sac_axis_span(centerline, neck_end, neck_d_mm)
    if s_end - s_start < MIN_AXIS_MM:
        raise InputError(
            f"infrarenal_angle_deg: the centerline ends {s_end - neck_end:.3g} mm below the neck "
            f"end (s_mm = {neck_end:.6g}); the sac axis needs at least {MIN_AXIS_MM:g} mm"
        )
    neck_axis = _axis(centerline, s0, neck_end)
    return _angle_deg(neck_axis, _axis(centerline, s_start, s_end))


def _suprarenal_angle(centerline, s0: float, neck_end: float | None, notes: list[str]):
    s_top = max(0.0, s0 - SUPRARENAL_AXIS_MM)
    if s0 - s_top < MIN_AXIS_MM:
        notes.append(
            f"suprarenal angle not assessed: the centerline extends {s0 - s_top:.3g} mm above the "
            f"proximal plane; {MIN_AXIS_MM:g} mm are needed"
        )
        return None
    if neck_end is None or neck_end - s0 < REFINE_MM:
        notes.append("suprarenal angle not assessed: no neck axis (no neck end)")
        return None
    return _angle_deg(_axis(centerline, s_top, s0), _axis(centerline, s0, neck_end))


def _conicity(mesh, centerline, rows, s0: float, neck_end: float | None, notes: list[str]):
    """Trend change of ``D_area`` over the first 15 (or 10) mm of the neck, % of ``D_area(s0)``."""
    reach = (neck_end if neck_end is not None else rows[-1].s_mm) - s0
    for window in CONICITY_WINDOW_MM:
        if reach < window - 1e-9:
            continue
        use = [r for r in rows if r.s_mm - s0 <= window + 1e-9]
        if use[-1].s_mm - s0 < window - 1e-9:
            try:
                use.append(_row(mesh, centerline, s0 + window))
            except InputError as exc:
                notes.append(f"conicity not assessed: {exc}")
                return None, None
        s = np.array([r.s_mm for r in use])
        d = np.array([r.d_area_mm for r in use])
        trend = _theil_sen(s, d)
        return float(100.0 * (trend[-1] - trend[0]) / rows[0].d_area_mm), window
    notes.append(
        f"conicity not assessed: the neck reaches {reach:.3g} mm below the proximal plane; "
        f"the conicity window needs {CONICITY_WINDOW_MM[-1]:g} mm"
    )
    return None, None


def _focal_bulge(rows, neck_end: float | None, notes: list[str]):
    limit = math.inf if neck_end is None else neck_end + 1e-9
    neck = [r for r in rows if r.s_mm <= limit]
    if len(neck) < 3:
        notes.append(f"focal bulge not assessed: {len(neck)} section(s) in the neck; 3 are needed")
        return None
    s = np.array([r.s_mm for r in neck])
    d = np.array([r.d_area_mm for r in neck])
    return float(max(0.0, np.max(d - _theil_sen(s, d))))


def diameter_profile(
    mesh: SurfaceMesh,
    centerline: Centerline,
    step_mm: float = 5.0,
) -> tuple[NeckSectionRow, ...]:
    """Diameters every ``step_mm`` along the whole centerline (the "stretched view").

    Sections that cannot be cut (an open end, a plane past the surface) are left out.

    Parameters
    ----------
    mesh : SurfaceMesh
        Lumen surface, mm.
    centerline : Centerline
        Its centerline.
    step_mm : float
        Spacing, mm (> 0).

    Returns
    -------
    tuple of NeckSectionRow
        In increasing arc length.
    """
    step = _check_step(step_mm)
    rows = []
    for s in np.arange(0.0, centerline.length_mm + 1e-9, step):
        try:
            rows.append(_row(mesh, centerline, float(s)))
        except InputError:
            continue
    return tuple(rows)


def axis_spans(
    morphology: NeckMorphology, centerline: Centerline
) -> dict[str, tuple[float, float]]:
    """Arc-length spans of the centerline chords behind the angles (for pictures).

    Parameters
    ----------
    morphology : NeckMorphology
        A result of :func:`neck_morphology` on ``centerline``.
    centerline : Centerline
        The same centerline.

    Returns
    -------
    dict
        ``"suprarenal axis"``, ``"neck axis"``, ``"sac axis"`` -> ``(s_start, s_end)``, mm; only
        the axes whose angle was computed.
    """
    s0, se = morphology.proximal_s_mm, morphology.neck_end_s_mm
    out: dict[str, tuple[float, float]] = {}
    if morphology.suprarenal_angle_deg is not None:
        out["suprarenal axis"] = (max(0.0, s0 - SUPRARENAL_AXIS_MM), s0)
    if se is not None and (
        morphology.infrarenal_angle_deg is not None or morphology.suprarenal_angle_deg is not None
    ):
        out["neck axis"] = (s0, se)
    if morphology.infrarenal_angle_deg is not None and se is not None:
        out["sac axis"] = sac_axis_span(centerline, se, morphology.neck_diameter_mm)
    return out
