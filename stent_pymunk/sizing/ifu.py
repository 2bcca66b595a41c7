"""IFU-first sizing: IFU gate, size under uncertainty, traffic lights and ranking.

The IFU gate per family, the size at D - sigma, D, D + sigma, one traffic light per
criterion and the lexicographic ranking (``docs/criteria.md``, "Traffic lights").

Pure functions of a :class:`~stent_pymunk.catalog.Catalog` and a
:class:`~stent_pymunk.sizing.inputs.PatientAnatomy`; no simulation here. Thresholds marked
``[D, judgement]`` are this project's judgement, not literature values. Not for clinical use.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import overload

from ..catalog import (
    ACCEPTED_CONFIDENCE,
    BAND_HALF_WIDTH_MM,
    CONFIDENCE_TAGS,
    Catalog,
    Device,
    sizes_for,
)
from ..errors import InputError
from ..laws.stent import default_stent_law
from ..units import mmhg_to_pa
from .criteria import DEFAULT_PULSE_PRESSURE_PA, contact_margin, round_tube_criterion
from .formulas import DEFAULT_AORTA_EP_PA
from .inputs import PatientAnatomy
from .lights import (
    access_light,
    angle_light,
    calcification_light,
    conicity_light,
    ellipticity_light,
    grey,
    hostile_neck,
    iliac_light,
    in_convention,
    max_infrarenal_angle,
    neck_diameter_light,
    neck_length_light,
    region_light,
    thrombus_light,
)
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
    "assess_device",
]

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
    sizes_mm: dict[str, tuple[float, ...]]
    oversize: dict[str, float | None]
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


@overload
def _oversize(graft: float, d: float) -> float: ...
@overload
def _oversize(graft: float, d: float | None) -> float | None: ...
def _oversize(graft: float, d: float | None) -> float | None:
    return None if d is None else graft / d - 1.0


def _assess(
    anat: PatientAnatomy, fam: tuple[Device, ...], dev: Device | None, index: int
) -> DeviceAssessment:
    """One assessment of one family (``dev`` the size at D, or None)."""
    ref = dev if dev is not None else fam[0]
    conv = ref.measurement_convention
    d = in_convention(anat, conv, anat.neck_diameter_mm)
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
        lights["ifu"] = grey(
            "ifu",
            "cannot size: outer-to-outer IFU bands need --wall-thickness or the outer "
            "diameter; never sized on the lumen",
            conv_src,
        )
    elif d is None:
        status = "cannot size"
        lights["ifu"] = grey("ifu", "cannot size: no neck diameter", conv_src)
    elif dev is None:
        reasons.append(
            f"neck {d:.1f} mm ({conv}) outside the treated range {fam_lo:g}-{fam_hi:g} mm"
        )
    graft = None if dev is None else dev.proximal_diameter_mm
    oversize: dict[str, float | None] = {
        "d_min": None,
        "d_area": None,
        "d_max": None,
        "d_minus": None,
        "d_plus": None,
    }
    if graft is not None and d is not None:
        oversize = {
            "d_min": _oversize(graft, in_convention(anat, conv, anat.neck_d_min_mm)),
            "d_area": _oversize(graft, d),
            "d_max": _oversize(graft, in_convention(anat, conv, anat.neck_d_max_mm)),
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
        limit = max_infrarenal_angle(anat, ref)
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
    lights["iliac"], why = iliac_light(anat, ref)
    reasons += why
    lights["access"], why = access_light(anat, dev if dev is not None else ref)
    reasons += why if dev is not None else []
    lights["region"], why = region_light(anat, ref)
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
        colour, ov_why = oversize_light(_oversize(graft, d))  # = oversize["d_area"]
        rng = [v for k in ("d_min", "d_max") if (v := oversize[k]) is not None]
        extra = f"; D_min..D_max {max(rng):+.0%}..{min(rng):+.0%}" if len(rng) == 2 else ""
        lights["oversizing"] = Light(
            "oversizing",
            colour,
            f"{graft:g} mm on D_area {d:.1f} mm ({conv}): {ov_why}{extra}; "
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
        lights["oversizing"] = grey("oversizing", "not assessed: no size at D")
        lights["robustness"] = grey("robustness", "not assessed: no size at D")
    lights["neck_length"] = neck_length_light(anat, ref)
    lights["infrarenal_angle"] = angle_light(anat, ref)
    lights["neck_diameter"] = neck_diameter_light(anat, None if d is None else fam_hi)
    lights["conicity"] = conicity_light(anat)
    lights["thrombus"] = thrombus_light(anat)
    lights["calcification"] = calcification_light(anat)
    lights["ellipticity"] = ellipticity_light(anat)
    if graft is not None and d is not None:
        pp = (
            DEFAULT_PULSE_PRESSURE_PA
            if anat.pulse_pressure_mmhg is None
            else mmhg_to_pa(anat.pulse_pressure_mmhg)
        )
        ep = None if anat.ep_kpa is None else anat.ep_kpa * 1e3
        m = contact_margin(_oversize(graft, d), pulse_pressure_pa=pp, aorta_ep_pa=ep)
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
    confidence: Sequence[str] = ACCEPTED_CONFIDENCE,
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
        d = in_convention(anatomy, conv, anatomy.neck_diameter_mm)
        hits = sizes_for(fam, d)
        if hits:
            out += [_assess(anatomy, fam, dev, index[id(dev)]) for dev in hits]
        else:
            out.append(_assess(anatomy, fam, None, index[id(fam[0])]))
    return rank(out), tuple(excluded)


def assess_device(
    catalog: Catalog,
    anatomy: PatientAnatomy,
    family: str,
    diameter_mm: float,
    *,
    confidence: Sequence[str] = ACCEPTED_CONFIDENCE,
) -> tuple[DeviceAssessment, bool]:
    """One size of one family on one patient, whether or not the IFU prescribes it here.

    For studies that look at neighbour sizes too (``stent-pymunk sweep``): the same gate and
    lights as :func:`assess_catalog`, unranked.

    Returns
    -------
    tuple
        (the assessment, whether this size is the family's IFU size at the neck diameter).

    Raises
    ------
    InputError
        An unknown family, or no accepted size of that diameter.
    """
    if family not in catalog.families:
        raise InputError(f"family = {family!r}: unknown; known: {', '.join(catalog.families)}")
    fam = tuple(d for d in catalog.family(family) if d.confidence in confidence)
    dev = next((d for d in fam if d.proximal_diameter_mm == diameter_mm), None)
    if dev is None:
        raise InputError(f"diameter_mm = {diameter_mm:g}: no accepted {family} size of it")
    index = next(i for i, d in enumerate(catalog.devices) if d is dev)
    d = in_convention(anatomy, dev.measurement_convention, anatomy.neck_diameter_mm)
    return _assess(anatomy, fam, dev, index), dev in sizes_for(fam, d)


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
    confidence: Sequence[str] = ACCEPTED_CONFIDENCE,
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
