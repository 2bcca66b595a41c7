"""IFU-first sizing: IFU gate, size under uncertainty, traffic lights and ranking.

The IFU gate per family, the size at D - sigma, D, D + sigma, one traffic light per
criterion and the lexicographic ranking (``docs/criteria.md``, "Traffic lights").

Pure functions of a :class:`~stent_pymunk.catalog.Catalog` and a
:class:`~stent_pymunk.sizing.inputs.PatientAnatomy`; no simulation here. Thresholds marked
``[D, judgement]`` are the review's judgement, not literature values. Not for clinical use.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from ..catalog import CONFIDENCE_TAGS, Catalog, Device
from ..errors import InputError
from ..laws.stent import default_stent_law
from ..units import mmhg_to_pa
from .criteria import DEFAULT_PULSE_PRESSURE_PA, contact_margin, round_tube_criterion
from .formulas import DEFAULT_AORTA_EP_PA
from .inputs import PatientAnatomy
from .verdicts import Light, oversize_light

__all__ = [
    "BAND_HALF_WIDTH_MM",
    "LIGHT_ORDER",
    "RANKED_LIGHTS",
    "HOSTILE_FEATURES",
    "DeviceAssessment",
    "SizingResult",
    "sizes_for",
    "hostile_neck",
    "assess_catalog",
]

#: IFU bands are printed in whole mm (19-20, 21-22, ...): a measured diameter D belongs to
#: the band ``[lo - 0.5, hi + 0.5)``, so bands tile the line with no gap. The cliff between
#: two bands is shown by the "band edge: re-measure" light, not hidden by rounding.
BAND_HALF_WIDTH_MM: float = 0.5
#: Column order of the per-device lights (advisories last).
LIGHT_ORDER: tuple[str, ...] = (
    "ifu",
    "oversizing",
    "robustness",
    "neck_length",
    "infrarenal_angle",
    "neck_diameter",
    "conicity",
    "thrombus",
    "calcification",
    "ellipticity",
    "iliac",
    "access",
    "region",
    "contact_margin",
    "acute_dilation",
)
#: Device-specific lights counted by the ranking (patient-level lights are equal for every
#: device and do not rank; advisories never rank).
RANKED_LIGHTS: tuple[str, ...] = (
    "ifu",
    "oversizing",
    "robustness",
    "neck_length",
    "infrarenal_angle",
    "iliac",
    "access",
    "region",
)
#: The five patient-level hostile-neck features shown once above the list.
HOSTILE_FEATURES: tuple[str, ...] = (
    "infrarenal_angle",
    "neck_diameter",
    "conicity",
    "thrombus",
    "calcification",
)

_SRC_LENGTH = "[Zenith-AU] endoleak 57 % in necks <= 10 mm; [PMID19939708] pull-out -40-49 %"
_SRC_ANGLE = "[EUROSTAR-angle] > 60 deg: early type I OR 2.32; [Zuidema2022] OR 4.27"
_SRC_DIAM = "[Stather2012] Leicester HNA; [Zuidema2022] OR 3.32; [LargeNeck-MA] HR 6.69"
_SRC_SIGMA = "[PMID10637142] observers differ by > 2 mm; [Cayne2004]"


@dataclass(frozen=True)
class DeviceAssessment:
    """One family, or one size of a family, assessed on one patient.

    Attributes
    ----------
    family_key, family_label : str
        Family key and "Manufacturer Name".
    device : Device or None
        The IFU size at D; None when the family cannot be sized or has no size at D.
    convention : str
        The family's measurement convention.
    diameter_mm : float or None
        The neck D in the family's convention (None: cannot size).
    sizes_mm : dict
        ``{"d_minus": [...], "d": [...], "d_plus": [...]}``: graft diameters at D - sigma, D,
        D + sigma (several when bands overlap, empty outside the family's range).
    oversize : dict
        Oversizing of this size at ``d_min``, ``d_area`` and ``d_max`` (device convention), and
        ``d_minus`` / ``d_plus`` at D -/+ sigma; None where not measured.
    ifu_status : str
        ``"inside"``, ``"not fully assessed"``, ``"cannot size"`` or ``"outside"``.
    ifu_reasons : tuple of str
        Why outside (or what was not assessed).
    lights : tuple of Light
        In :data:`LIGHT_ORDER` (plus advisories added by the caller).
    rank : int
        1 = best; equal keys share a rank.
    tied : bool
        Another assessment has the same rank ("equivalent on the available criteria").
    catalog_index : int
        Position in the catalog (the display order inside a tie; never alphabetical).
    """

    family_key: str
    family_label: str
    device: Device | None
    convention: str
    diameter_mm: float | None
    sizes_mm: dict
    oversize: dict
    ifu_status: str
    ifu_reasons: tuple[str, ...]
    lights: tuple[Light, ...]
    rank: int = 0
    tied: bool = False
    catalog_index: int = 0

    @property
    def label(self) -> str:
        """E.g. ``"Medtronic Endurant II (...) 25 mm"`` or ``"... (no size)"``."""
        if self.device is not None:
            return self.device.label
        return f"{self.family_label} (no size)"

    def light(self, criterion: str) -> Light | None:
        """The light of one criterion, or None."""
        for x in self.lights:
            if x.criterion == criterion:
                return x
        return None

    @property
    def counts(self) -> tuple[int, int]:
        """(red, amber) among :data:`RANKED_LIGHTS`."""
        ranked = [x for x in self.lights if x.criterion in RANKED_LIGHTS and not x.advisory]
        return (
            sum(x.colour == "red" for x in ranked),
            sum(x.colour == "amber" for x in ranked),
        )

    @property
    def group(self) -> int:
        """0 inside or not fully assessed, 1 cannot size, 2 outside IFU."""
        return {"outside": 2, "cannot size": 1}.get(self.ifu_status, 0)

    @property
    def sort_key(self) -> tuple[int, int, int]:
        """The lexicographic ranking key: (group, red, amber)."""
        return (self.group, *self.counts)

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {
            "rank": self.rank,
            "tied": self.tied,
            "label": self.label,
            "family_key": self.family_key,
            "device": None if self.device is None else self.device.to_dict(),
            "convention": self.convention,
            "diameter_mm": self.diameter_mm,
            "sizes_mm": {k: list(v) for k, v in self.sizes_mm.items()},
            "oversize": dict(self.oversize),
            "ifu_status": self.ifu_status,
            "ifu_reasons": list(self.ifu_reasons),
            "red": self.counts[0],
            "amber": self.counts[1],
            "lights": [x.to_dict() for x in self.lights],
        }


@dataclass(frozen=True)
class SizingResult:
    """Every assessment, ranked, with the patient-level hostile-neck summary.

    Attributes
    ----------
    anatomy : PatientAnatomy
        The inputs.
    assessments : tuple of DeviceAssessment
        Ranked (ties share a rank, in catalog order).
    hostile : tuple of Light
        The five patient-level features (:data:`HOSTILE_FEATURES`).
    excluded : tuple of str
        Families left out (confidence filter), with why.
    stability : str
        Whether the rank-1 devices stay rank 1 when every diameter is D - sigma or D + sigma
        ("choice sensitive to measurement" when not).
    """

    anatomy: PatientAnatomy
    assessments: tuple[DeviceAssessment, ...]
    hostile: tuple[Light, ...]
    excluded: tuple[str, ...] = field(default_factory=tuple)
    stability: str = ""

    @property
    def hostile_summary(self) -> str:
        """``"hostile neck: N of 5 features (M not assessed)"``."""
        n = sum(x.colour in ("red", "amber") for x in self.hostile)
        grey = sum(x.colour == "grey" for x in self.hostile)
        tail = f" ({grey} not assessed)" if grey else ""
        return f"hostile neck: {n} of {len(self.hostile)} features{tail}"

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {
            "anatomy": self.anatomy.to_dict(),
            "hostile_neck": {
                "summary": self.hostile_summary,
                "features": [x.to_dict() for x in self.hostile],
            },
            "ranking_rule": "lexicographic: inside IFU (or not fully assessed) before cannot "
            "size before outside IFU; then fewer red, then fewer amber device-specific lights "
            f"({', '.join(RANKED_LIGHTS)}); equal keys share a rank ('equivalent on the "
            "available criteria'), shown in catalog order; advisories never rank",
            "assessments": [a.to_dict() for a in self.assessments],
            "excluded": list(self.excluded),
            "stability": self.stability,
        }


def sizes_for(devices: Sequence[Device], d_mm: float | None) -> tuple[Device, ...]:
    """The sizes of a family whose band ``[lo - 0.5, hi + 0.5)`` holds ``d_mm``.

    Parameters
    ----------
    devices : sequence of Device
        The sizes of one family.
    d_mm : float or None
        Diameter in the family's convention.

    Returns
    -------
    tuple of Device
        Empty outside the family's range (or when ``d_mm`` is None); several where the IFU
        bands overlap.

    Examples
    --------
    >>> from stent_pymunk.catalog import load_catalog
    >>> [d.proximal_diameter_mm for d in sizes_for(load_catalog().family("endurant-ii"), 22.4)]
    [25.0]
    """
    if d_mm is None:
        return ()
    h = BAND_HALF_WIDTH_MM
    return tuple(d for d in devices if d.neck_min_mm - h <= d_mm < d.neck_max_mm + h)


def _in_convention(anat: PatientAnatomy, conv: str, lumen: float | None) -> float | None:
    return anat.outer(lumen) if conv == "outer" else lumen


def _grey(criterion: str, reason: str, source: str = "") -> Light:
    return Light(criterion, "grey", reason, source)


def _neck_length_light(anat: PatientAnatomy, dev: Device) -> Light:
    length = anat.neck_length_mm
    dmin = dev.min_neck_length_mm
    if length is None:
        return _grey("neck_length", "not assessed: neck length not given", _SRC_LENGTH)
    own = f"IFU min {dmin:g} mm" if dmin is not None else "IFU min not in catalog"
    if length < 10.0 or (dmin is not None and length < dmin):
        return Light("neck_length", "red", f"{length:.0f} mm: < 10 mm or < {own}", _SRC_LENGTH)
    if length < 15.0:
        return Light(
            "neck_length",
            "amber",
            f"{length:.0f} mm: >= {own}, < 15 mm; bench pull-out 40-49 % lower at 10 than at "
            "15 mm seal (Endurant/Excluder)",
            _SRC_LENGTH,
        )
    return Light("neck_length", "green", f"{length:.0f} mm: >= 15 mm ({own})", _SRC_LENGTH)


def _max_angle(anat: PatientAnatomy, dev: Device) -> float | None:
    """The device's infrarenal angle limit, with the angle-conditional long-neck rule."""
    limit = dev.max_infrarenal_angle_deg
    if (
        dev.long_neck_length_mm is not None
        and anat.neck_length_mm is not None
        and anat.neck_length_mm >= dev.long_neck_length_mm
    ):
        limit = dev.long_neck_max_infrarenal_angle_deg
    return limit


def _angle_light(anat: PatientAnatomy, dev: Device | None) -> Light:
    a = anat.infrarenal_angle_deg
    if a is None:
        return _grey("infrarenal_angle", "not assessed: infrarenal angle not given", _SRC_ANGLE)
    limit = None if dev is None else _max_angle(anat, dev)
    own = f"; IFU max {limit:g} deg" if limit is not None else ""
    if a > 60.0 or (limit is not None and a > limit):
        return Light("infrarenal_angle", "red", f"{a:.0f} deg: > 60 deg{own}", _SRC_ANGLE)
    if a > 45.0:
        return Light("infrarenal_angle", "amber", f"{a:.0f} deg: 45-60 deg{own}", _SRC_ANGLE)
    return Light(
        "infrarenal_angle", "green", f"{a:.0f} deg: <= 45 deg [D, judgement]{own}", _SRC_ANGLE
    )


def _neck_diameter_light(anat: PatientAnatomy, family_max: float | None) -> Light:
    d = anat.neck_diameter_mm
    if d is None:
        return _grey("neck_diameter", "not assessed: neck diameter not given", _SRC_DIAM)
    if family_max is not None and d >= family_max + BAND_HALF_WIDTH_MM:
        return Light(
            "neck_diameter", "red", f"{d:.1f} mm: above the family's {family_max:g} mm", _SRC_DIAM
        )
    if d > 28.0:
        return Light("neck_diameter", "amber", f"{d:.1f} mm: > 28 mm (large neck)", _SRC_DIAM)
    return Light("neck_diameter", "green", f"{d:.1f} mm: <= 28 mm", _SRC_DIAM)


def _conicity_light(anat: PatientAnatomy) -> Light:
    src = "[Dillavou]; neck shape not associated with type Ia in [Zuidema2022]: amber only"
    c, bulge, d = anat.conicity_pct, anat.focal_bulge_mm, anat.neck_diameter_mm
    if c is None and bulge is None:
        return _grey("conicity", "not assessed: conicity and focal bulge not given", src)
    notes = []
    amber = False
    if c is not None:
        if d is None:
            notes.append(f"conicity {c:+.0f} % (no neck diameter for mm)")
        else:
            dd = abs(c) / 100.0 * d
            kind = "reverse taper" if c > 0 else "taper"
            notes.append(f"{kind} {dd:.1f} mm over 10-15 mm")
            amber = amber or dd >= 2.0
    else:
        notes.append("conicity not given")
    if bulge is not None:
        notes.append(f"focal bulge {bulge:.1f} mm")
        amber = amber or bulge > 3.0
    else:
        notes.append("focal bulge not given")
    rule = " (>= 2 mm or bulge > 3 mm)" if amber else " (< 2 mm, bulge <= 3 mm)"
    return Light("conicity", "amber" if amber else "green", "; ".join(notes) + rule, src)


def _thrombus_light(anat: PatientAnatomy) -> Light:
    t = anat.thrombus_pct
    src = "[Dillavou]; < 25 % [D, judgement]"
    if t is None:
        return _grey("thrombus", "not assessed: thrombus extent not given", src)
    if t >= 50.0:
        return Light("thrombus", "red", f"{t:.0f} % of the circumference: >= 50 %", src)
    if t >= 25.0:
        return Light("thrombus", "amber", f"{t:.0f} % of the circumference: 25-50 %", src)
    return Light("thrombus", "green", f"{t:.0f} % of the circumference: < 25 %", src)


def _calcification_light(anat: PatientAnatomy) -> Light:
    c = anat.calcification
    src = "[Delphi2019]; [ODonnell2018] extensive calcification OR 9.9"
    if c is None:
        return _grey("calcification", "not assessed: calcification not given", src)
    colour = {"none": "green", "minimal": "green", "partial": "amber"}.get(c, "red")
    return Light("calcification", colour, f"{c}", src)


def _ellipticity_light(anat: PatientAnatomy) -> Light:
    lo, hi = anat.neck_d_min_mm, anat.neck_d_max_mm
    src = "[Kyriakou2020]; 0.9 [D, judgement]"
    if lo is None or hi is None:
        return _grey("ellipticity", "not assessed: D_min / D_max not given", src)
    r = lo / hi
    if r < 0.9:
        return Light(
            "ellipticity",
            "amber",
            f"D_min/D_max {r:.2f} < 0.9: oversizing depends on the diameter definition",
            src,
        )
    return Light("ellipticity", "green", f"D_min/D_max {r:.2f} >= 0.9", src)


def _iliac_light(anat: PatientAnatomy, dev: Device) -> tuple[Light, list[str]]:
    d_lumen = anat.iliac_diameter_mm
    src = dev.iliac_source or "no iliac source in the catalog"
    if d_lumen is None:
        return _grey("iliac", "not assessed: iliac diameter not given", src), []
    if dev.iliac_min_mm is None or dev.iliac_max_mm is None:
        return _grey("iliac", "not assessed: no iliac envelope in the catalog", src), []
    d = _in_convention(anat, dev.measurement_convention, d_lumen)
    if d is None:
        return _grey("iliac", "cannot size: outer-wall iliac envelope, no wall input", src), []
    reasons = []
    if not dev.iliac_min_mm <= d <= dev.iliac_max_mm:
        reasons.append(f"iliac {d:.1f} mm outside {dev.iliac_min_mm:g}-{dev.iliac_max_mm:g} mm")
    seal = anat.iliac_seal_length_mm
    if seal is not None and dev.min_iliac_seal_length_mm is not None:
        if seal < dev.min_iliac_seal_length_mm:
            reasons.append(f"iliac seal {seal:.0f} mm < {dev.min_iliac_seal_length_mm:g} mm")
    if reasons:
        return Light("iliac", "red", "; ".join(reasons), src), reasons
    limb = [x for x in dev.limbs if x.vessel_min_mm - 0.5 <= d < x.vessel_max_mm + 0.5]
    limb_txt = (
        f"; limb {limb[0].limb_diameter_mm:g} mm ({limb[0].vessel_min_mm:g}-"
        f"{limb[0].vessel_max_mm:g} mm band)"
        if limb
        else "; no limb table in the catalog"
    )
    seal_txt = "" if seal is not None else "; seal length not assessed"
    return Light(
        "iliac", "green", f"iliac {d:.1f} mm inside the envelope{limb_txt}{seal_txt}", src
    ), []


def _access_light(anat: PatientAnatomy, dev: Device) -> tuple[Light, list[str]]:
    a = anat.access_diameter_mm
    src = "sheath French / 3 = minimum vessel mm ([Kagamin-IFU] byFrenchSize) [V-peer]"
    if a is None:
        return _grey("access", "not assessed: access-vessel diameter not given", src), []
    if dev.sheath_fr is None:
        return _grey("access", "not assessed: sheath size not in the catalog", src), []
    need = dev.sheath_fr / 3.0
    if a < need:
        why = f"access {a:.1f} mm < {need:.2f} mm for {dev.sheath_fr:g} Fr"
        return Light("access", "red", why, src), [why]
    return Light(
        "access", "green", f"access {a:.1f} mm >= {need:.2f} mm ({dev.sheath_fr:g} Fr)", src
    ), []


def _region_light(anat: PatientAnatomy, dev: Device) -> tuple[Light, list[str]]:
    if anat.region is None:
        return _grey("region", f"not assessed: region not stated (device: {dev.region})"), []
    if anat.region != dev.region:
        why = f"wrong region: {dev.region} device, {anat.region} section"
        return Light("region", "red", why, "catalog region"), [why]
    return Light("region", "green", f"{dev.region}", "catalog region"), []


def hostile_neck(anat: PatientAnatomy) -> tuple[Light, ...]:
    """The five patient-level hostile-neck features (device limits not applied).

    Parameters
    ----------
    anat : PatientAnatomy
        The inputs.

    Returns
    -------
    tuple of Light
        Angle, neck diameter, conicity, thrombus, calcification.
    """
    return (
        _angle_light(anat, None),
        _neck_diameter_light(anat, None),
        _conicity_light(anat),
        _thrombus_light(anat),
        _calcification_light(anat),
    )


def _oversize(graft: float, d: float | None) -> float | None:
    return None if d is None else graft / d - 1.0


def _assess(
    anat: PatientAnatomy, fam: tuple[Device, ...], dev: Device | None, index: int
) -> DeviceAssessment:
    """One assessment of one family (``dev`` the size at D, or None)."""
    ref = dev if dev is not None else fam[0]
    conv = ref.measurement_convention
    d = _in_convention(anat, conv, anat.neck_diameter_mm)
    sig = anat.sigma_mm
    at = {
        "d_minus": sizes_for(fam, None if d is None else d - sig),
        "d": sizes_for(fam, d),
        "d_plus": sizes_for(fam, None if d is None else d + sig),
    }
    sizes = {k: tuple(x.proximal_diameter_mm for x in v) for k, v in at.items()}
    fam_lo = min(x.neck_min_mm for x in fam)
    fam_hi = max(x.neck_max_mm for x in fam)
    conv_src = f"convention {conv}: {ref.source}"
    reasons: list[str] = []
    lights: dict[str, Light] = {}
    status = "inside"
    if d is None and anat.neck_diameter_mm is not None and conv == "outer":
        status = "cannot size"
        lights["ifu"] = _grey(
            "ifu",
            "cannot size: outer-to-outer IFU bands need --wall-thickness or the outer "
            "diameter; never sized on the lumen",
            conv_src,
        )
    elif d is None:
        status = "cannot size"
        lights["ifu"] = _grey("ifu", "cannot size: no neck diameter", conv_src)
    elif dev is None:
        reasons.append(
            f"neck {d:.1f} mm ({conv}) outside the treated range {fam_lo:g}-{fam_hi:g} mm"
        )
    graft = None if dev is None else dev.proximal_diameter_mm
    oversize = {"d_min": None, "d_area": None, "d_max": None, "d_minus": None, "d_plus": None}
    if graft is not None and d is not None:
        oversize = {
            "d_min": _oversize(graft, _in_convention(anat, conv, anat.neck_d_min_mm)),
            "d_area": _oversize(graft, d),
            "d_max": _oversize(graft, _in_convention(anat, conv, anat.neck_d_max_mm)),
            "d_minus": _oversize(graft, d - sig),
            "d_plus": _oversize(graft, d + sig),
        }
    # device-specific gate checks
    if d is not None:
        if anat.neck_length_mm is not None and ref.min_neck_length_mm is not None:
            if anat.neck_length_mm < ref.min_neck_length_mm:
                reasons.append(
                    f"neck length {anat.neck_length_mm:.0f} mm < IFU {ref.min_neck_length_mm:g} mm"
                )
        limit = _max_angle(anat, ref)
        if anat.infrarenal_angle_deg is not None and limit is not None:
            if anat.infrarenal_angle_deg > limit:
                reasons.append(
                    f"infrarenal angle {anat.infrarenal_angle_deg:.0f} deg > IFU {limit:g} deg"
                )
        sup = ref.max_suprarenal_angle_deg
        if anat.suprarenal_angle_deg is not None and sup is not None:
            if anat.suprarenal_angle_deg > sup:
                reasons.append(
                    f"suprarenal angle {anat.suprarenal_angle_deg:.0f} deg > IFU {sup:g} deg"
                )
    lights["iliac"], why = _iliac_light(anat, ref)
    reasons += why
    lights["access"], why = _access_light(anat, dev if dev is not None else ref)
    reasons += why if dev is not None else []
    lights["region"], why = _region_light(anat, ref)
    reasons += why
    missing = []
    if anat.neck_length_mm is None:
        missing.append("neck length")
    if anat.infrarenal_angle_deg is None:
        missing.append("infrarenal angle")
    if reasons:  # a gate failure wins over "cannot size" (e.g. the wrong region)
        head = "OUTSIDE IFU: " + "; ".join(reasons)
        if status == "cannot size":
            head += "; " + lights["ifu"].reason
        status = "outside"
        lights["ifu"] = Light("ifu", "red", head, conv_src)
    elif status != "cannot size":
        notes = []
        colour = "green"
        if conv == "unknown":
            colour = "amber"
            notes.append("convention unverified (inner or outer wall?)")
        if ref.confidence == "R":
            colour = "amber"
            notes.append("unverified (R) catalog row")
        if missing:
            status = "not fully assessed"
            colour = "grey" if colour == "green" else colour
            notes.append("not assessed: " + ", ".join(missing))
        head = "inside the IFU bands" if notes else "inside IFU on the given inputs"
        lights["ifu"] = Light("ifu", colour, "; ".join([head, *notes]), conv_src)
    if graft is not None and d is not None:
        colour, why = oversize_light(oversize["d_area"])
        rng = [oversize[k] for k in ("d_min", "d_max") if oversize[k] is not None]
        extra = f"; D_min..D_max {max(rng):+.0%}..{min(rng):+.0%}" if len(rng) == 2 else ""
        lights["oversizing"] = Light(
            "oversizing",
            colour,
            f"{graft:g} mm on D_area {d:.1f} mm ({conv}): {why}{extra}; "
            f"D +/- {sig:g} mm: {oversize['d_plus']:+.0%}..{oversize['d_minus']:+.0%}",
            "[vanPrehn2009]; [Sternbergh2004]; [SherTadros2017]",
        )
        same = sizes["d_minus"] == sizes["d"] == sizes["d_plus"]
        txt = "/".join(",".join(f"{x:g}" for x in v) or "none" for v in sizes.values())
        lights["robustness"] = Light(
            "robustness",
            "green" if same else "amber",
            (f"same size across D +/- {sig:g} mm" if same else "band edge: re-measure")
            + f" (sizes {txt} mm at D-{sig:g}/D/D+{sig:g})",
            _SRC_SIGMA,
        )
    else:
        lights["oversizing"] = _grey("oversizing", "not assessed: no size at D")
        lights["robustness"] = _grey("robustness", "not assessed: no size at D")
    lights["neck_length"] = _neck_length_light(anat, ref)
    lights["infrarenal_angle"] = _angle_light(anat, ref)
    lights["neck_diameter"] = _neck_diameter_light(anat, None if d is None else fam_hi)
    lights["conicity"] = _conicity_light(anat)
    lights["thrombus"] = _thrombus_light(anat)
    lights["calcification"] = _calcification_light(anat)
    lights["ellipticity"] = _ellipticity_light(anat)
    if graft is not None and d is not None:
        pp = (
            DEFAULT_PULSE_PRESSURE_PA
            if anat.pulse_pressure_mmhg is None
            else mmhg_to_pa(anat.pulse_pressure_mmhg)
        )
        ep = None if anat.ep_kpa is None else anat.ep_kpa * 1e3
        m = contact_margin(oversize["d_area"], pulse_pressure_pa=pp, aorta_ep_pa=ep)
        lo, hi = m.ep_range_pa
        lights["contact_margin"] = Light(
            "contact_margin",
            m.light,
            f"uncalibrated physics: oversize - PP/Ep = {m.margin_worst:+.1%} (worst, Ep "
            f"{lo / 1e3:.0f} kPa) to {m.margin_best:+.1%} (Ep {hi / 1e3:.0f} kPa)",
            "docs/criteria.md, systolic contact margin [D]",
            advisory=True,
        )
        rt = round_tube_criterion(d, default_stent_law(graft), ep or DEFAULT_AORTA_EP_PA)
        lights["acute_dilation"] = Light(
            "acute_dilation",
            "info",
            f"uncalibrated physics, report stent law (not this device): neck +"
            f"{rt.aorta_strain:.1%}, contact {rt.contact_pressure_mmhg:.0f} mmHg",
            "report section 3.1 (round tubes)",
            advisory=True,
        )
    else:
        lights["contact_margin"] = Light(
            "contact_margin", "grey", "not assessed: no size at D", advisory=True
        )
        lights["acute_dilation"] = Light(
            "acute_dilation", "grey", "not assessed: no size at D", advisory=True
        )
    return DeviceAssessment(
        family_key=ref.family_key,
        family_label=f"{ref.manufacturer} {ref.family}",
        device=dev,
        convention=conv,
        diameter_mm=d,
        sizes_mm=sizes,
        oversize=oversize,
        ifu_status=status,
        ifu_reasons=tuple(reasons),
        lights=tuple(lights[k] for k in LIGHT_ORDER),
        catalog_index=index,
    )


def rank(assessments: Sequence[DeviceAssessment]) -> tuple[DeviceAssessment, ...]:
    """Lexicographic ranking; equal keys share a rank and are flagged ``tied``.

    Parameters
    ----------
    assessments : sequence of DeviceAssessment
        Unranked.

    Returns
    -------
    tuple of DeviceAssessment
        Sorted by ``sort_key``, then catalog order (never alphabetical, never by oversizing).
    """
    import dataclasses

    order = sorted(assessments, key=lambda a: (a.sort_key, a.catalog_index))
    keys = [a.sort_key for a in order]
    out = []
    r = 0
    for i, a in enumerate(order):
        if i == 0 or keys[i] != keys[i - 1]:
            r = i + 1
        tied = keys.count(keys[i]) > 1
        out.append(dataclasses.replace(a, rank=r, tied=tied))
    return tuple(out)


def _assess_all(
    catalog: Catalog,
    anatomy: PatientAnatomy,
    *,
    confidence: Sequence[str] = ("V", "V-peer", "D"),
    families: Sequence[str] | None = None,
) -> tuple[tuple[DeviceAssessment, ...], tuple[str, ...]]:
    """The ranked assessments and the excluded families, without the stability check."""
    if not isinstance(anatomy, PatientAnatomy):
        raise InputError(f"anatomy = {type(anatomy).__name__}: must be a PatientAnatomy")
    bad = [c for c in confidence if c not in CONFIDENCE_TAGS]
    if bad:
        raise InputError(f"confidence = {bad!r}: each must be one of {', '.join(CONFIDENCE_TAGS)}")
    keys = catalog.families if families is None else tuple(families)
    unknown = [k for k in keys if k not in catalog.families]
    if unknown:
        raise InputError(f"families = {unknown!r}: unknown; known: {', '.join(catalog.families)}")
    out: list[DeviceAssessment] = []
    excluded: list[str] = []
    index = {id(d): i for i, d in enumerate(catalog.devices)}
    for key in keys:
        fam = tuple(d for d in catalog.family(key) if d.confidence in confidence)
        if not fam:
            tags = sorted({d.confidence for d in catalog.family(key)})
            excluded.append(f"{key}: rows of confidence {', '.join(tags)} not accepted")
            continue
        conv = fam[0].measurement_convention
        d = _in_convention(anatomy, conv, anatomy.neck_diameter_mm)
        hits = sizes_for(fam, d)
        if hits:
            out += [_assess(anatomy, fam, dev, index[id(dev)]) for dev in hits]
        else:
            out.append(_assess(anatomy, fam, None, index[id(fam[0])]))
    return rank(out), tuple(excluded)


def _top(ranked: Sequence[DeviceAssessment]) -> tuple[str, ...]:
    return tuple(a.label for a in ranked if a.rank == 1 and a.device is not None and a.group == 0)


def _shifted(anat: PatientAnatomy, delta: float) -> PatientAnatomy | None:
    """Every measured neck diameter moved by ``delta`` (None if one would become <= 0)."""
    import dataclasses

    names = ("neck_diameter_mm", "neck_d_min_mm", "neck_d_max_mm", "outer_diameter_mm")
    new = {n: getattr(anat, n) + delta for n in names if getattr(anat, n) is not None}
    if any(v <= 0 for v in new.values()):
        return None
    return dataclasses.replace(anat, **new)


def assess_catalog(
    catalog: Catalog,
    anatomy: PatientAnatomy,
    *,
    confidence: Sequence[str] = ("V", "V-peer", "D"),
    families: Sequence[str] | None = None,
) -> SizingResult:
    """Assess every family of the catalog on one patient and rank them.

    Also ranks at D - sigma and D + sigma and says whether the rank-1 devices stay rank 1
    (``SizingResult.stability``).

    Parameters
    ----------
    catalog : Catalog
        From :func:`stent_pymunk.catalog.load_catalog`.
    anatomy : PatientAnatomy
        The inputs (``neck_diameter_mm`` is the lumen D_area).
    confidence : sequence of str
        Accepted catalog confidence tags (recalled "R" rows are left out by default).
    families : sequence of str, optional
        Restrict to these family keys.

    Returns
    -------
    SizingResult
        Every family (outside-IFU ones listed, not hidden), ranked.
    """
    ranked, excluded = _assess_all(catalog, anatomy, confidence=confidence, families=families)
    top = _top(ranked)
    stability = ""
    if top:
        sig = anatomy.sigma_mm
        moved = []
        for tag, delta in ((f"D-{sig:g}", -sig), (f"D+{sig:g}", sig)):
            other = _shifted(anatomy, delta)
            alt = (
                ()
                if other is None
                else _top(_assess_all(catalog, other, confidence=confidence, families=families)[0])
            )
            if alt != top:
                moved.append(f"at {tag} mm: {', '.join(alt) or 'none inside IFU'}")
        stability = (
            f"top choice stable across D +/- {sig:g} mm"
            if not moved
            else "choice sensitive to measurement: " + "; ".join(moved)
        )
    return SizingResult(anatomy, ranked, hostile_neck(anatomy), excluded, stability)
