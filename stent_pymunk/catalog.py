"""Device catalog of EVAR main bodies and selection by the IFU neck-diameter ranges.

The default catalog is ``stent_pymunk/data/devices.toml`` (schema in ``docs/catalog.md``). Its
numbers come from the sources of ``docs/references.md``; each entry carries the ``source`` and
the ``confidence`` tag of that note (``V``, ``V-peer``, ``R``, ``D``). They are planning aids,
not IFU: check every row against the current IFU before any clinical use.

Selection follows report section 5.5.2 (a stent is chosen from the circumference at the
landing planes and the distance between them) with the clinical rule of IFU sizing tables:
a device size is indicated when the measured neck diameter falls in its treated range.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from stent_pymunk._input import parse_toml, read_text
from stent_pymunk.errors import InputError
from stent_pymunk.limits import MAX_COORD_MM
from stent_pymunk.sizing.verdicts import OVERSIZE_GREEN

__all__ = [
    "CONFIDENCE_TAGS",
    "ACCEPTED_CONFIDENCE",
    "DEFAULT_CATALOG_PATH",
    "CONVENTIONS",
    "OVERSIZING_WINDOW",
    "REGIONS",
    "BAND_HALF_WIDTH_MM",
    "sizes_for",
    "Limb",
    "RadialForce",
    "GENERIC_RADIAL_FORCE_SOURCE",
    "Device",
    "Catalog",
    "Candidate",
    "Selection",
    "load_catalog",
    "candidates",
    "oversizing",
]

#: The packaged default catalog.
DEFAULT_CATALOG_PATH: Path = Path(__file__).resolve().parent / "data" / "devices.toml"
#: Status tags (``docs/references.md``): verified, verified in peer code, recalled, derived.
CONFIDENCE_TAGS: tuple[str, ...] = ("V", "V-peer", "R", "D")
#: The tags a recommendation accepts by default: recalled ("R") rows are left out.
ACCEPTED_CONFIDENCE: tuple[str, ...] = ("V", "V-peer", "D")
#: Where the IFU measures the vessel diameter.
CONVENTIONS: tuple[str, ...] = ("inner", "outer", "unknown")
#: The green band of the oversizing light (its one home: :mod:`stent_pymunk.sizing.verdicts`).
OVERSIZING_WINDOW: tuple[float, float] = OVERSIZE_GREEN

_FAMILY_REQUIRED = ("key", "manufacturer", "name", "measurement_convention", "source", "confidence")
_FAMILY_OPTIONAL = (
    "min_neck_length_mm",
    "notes",
    "size",
    "region",
    "max_infrarenal_angle_deg",
    "max_suprarenal_angle_deg",
    "long_neck_length_mm",
    "long_neck_max_infrarenal_angle_deg",
    "limits_source",
    "iliac_min_mm",
    "iliac_max_mm",
    "min_iliac_seal_length_mm",
    "iliac_source",
    "limb",
    "radial_force",
)
_FAMILY_NUMBERS = (
    "min_neck_length_mm",
    "max_infrarenal_angle_deg",
    "max_suprarenal_angle_deg",
    "long_neck_length_mm",
    "long_neck_max_infrarenal_angle_deg",
    "iliac_min_mm",
    "iliac_max_mm",
    "min_iliac_seal_length_mm",
)
#: Anatomical regions a family is made for.
REGIONS: tuple[str, ...] = ("abdominal", "thoracic")
_SIZE_REQUIRED = ("proximal_diameter_mm", "neck_min_mm", "neck_max_mm")
_SIZE_OPTIONAL = (
    "lengths_mm",
    "sheath_fr",
    "catalogue_code",
    "source",
    "confidence",
    "notes",
    "min_neck_length_mm",
)


@dataclass(frozen=True)
class Limb:
    """One iliac limb size of a family: treated iliac diameter band -> limb diameter.

    Attributes
    ----------
    limb_diameter_mm : float
        Distal limb diameter.
    vessel_min_mm, vessel_max_mm : float
        Treated iliac diameter band, inclusive, whole mm as printed.
    """

    limb_diameter_mm: float
    vessel_min_mm: float
    vessel_max_mm: float


#: What an uncalibrated device is simulated with (``docs/calibration.md``).
GENERIC_RADIAL_FORCE_SOURCE: str = (
    "generic: the report's stent law (Table 2.1 + figure 2.2 shape) scaled to the device's "
    "nominal diameter; not this device (uncalibrated)"
)
_RADIAL_FORCE_KEYS = ("law", "diameter_ratio", "pressure_kpa", "source")


@dataclass(frozen=True)
class RadialForce:
    """A device's radial force: its pressure-diameter (chronic outward force) curve.

    Attributes
    ----------
    law : str
        ``"generic"`` (no device data: the report's law scaled to the nominal diameter, an
        uncalibrated device) or ``"points"`` (the device's own curve, below).
    diameter_ratio : tuple of float
        ``D / D_nominal`` of the curve's points, increasing (``"points"`` only).
    pressure_kpa : tuple of float
        Outward pressure at those diameters, kPa, decreasing through 0 (``"points"`` only).
    source : str
        Where the curve comes from (for ``"generic"``: why there is none).
    """

    law: str = "generic"
    diameter_ratio: tuple[float, ...] = ()
    pressure_kpa: tuple[float, ...] = ()
    source: str = GENERIC_RADIAL_FORCE_SOURCE

    @property
    def calibrated(self) -> bool:
        """True when the device has its own curve; False: simulated with the generic law."""
        return self.law == "points"

    def stent_law_points(self) -> tuple[tuple[float, float], ...] | None:
        """``(D / D_nominal, P Pa)`` pairs for ``ModelParams.stent_law_points``; None: generic."""
        if not self.calibrated:
            return None
        pairs = zip(self.diameter_ratio, self.pressure_kpa, strict=True)
        return tuple((x, 1e3 * p) for x, p in pairs)


def _radial_force(where: str, v: object, errors: list[str]) -> RadialForce:
    """Parse and check a family's ``radial_force`` table (appends messages to ``errors``)."""
    if not isinstance(v, dict):
        errors.append(f"{where}.radial_force = {v!r}: must be a table")
        return RadialForce()
    bad = sorted(set(v) - set(_RADIAL_FORCE_KEYS))
    if bad:
        errors.append(f"{where}.radial_force.{bad[0]}: unknown key; allowed {_RADIAL_FORCE_KEYS}")
    law = v.get("law", "generic")
    src = v.get("source")
    if not (isinstance(src, str) and src.strip()):
        errors.append(f"{where}.radial_force.source = {src!r}: must be a non-empty string")
        src = ""
    if law == "generic":
        if "diameter_ratio" in v or "pressure_kpa" in v:
            errors.append(f"{where}.radial_force: law 'generic' takes no points")
        return RadialForce("generic", source=f"{GENERIC_RADIAL_FORCE_SOURCE}; {src}")
    if law != "points":
        errors.append(f"{where}.radial_force.law = {law!r}: must be 'generic' or 'points'")
        return RadialForce()
    xs, ps = v.get("diameter_ratio"), v.get("pressure_kpa")
    if not (
        isinstance(xs, list)
        and isinstance(ps, list)
        and len(xs) == len(ps) >= 2
        and all(_is_num(a) for a in (*xs, *ps))
    ):
        errors.append(
            f"{where}.radial_force: 'points' needs diameter_ratio and pressure_kpa, two lists "
            "of >= 2 numbers of equal length"
        )
        return RadialForce()
    from stent_pymunk.laws.stent import StentPressureLaw

    try:
        StentPressureLaw(tuple(xs), tuple(1e3 * p for p in ps))
    except InputError as exc:
        errors.append(f"{where}.radial_force: {exc}")
        return RadialForce()
    return RadialForce("points", tuple(map(float, xs)), tuple(map(float, ps)), src)


@dataclass(frozen=True)
class Device:
    """One size of one device family (a row of an IFU sizing table).

    Attributes
    ----------
    family_key : str
        Short identifier of the family, e.g. ``"endurant-ii"``.
    manufacturer, family : str
        Manufacturer and family name.
    proximal_diameter_mm : float
        Nominal proximal graft diameter.
    neck_min_mm, neck_max_mm : float
        Treated neck (vessel) diameter range of the IFU table, inclusive, whole mm.
    measurement_convention : str
        ``"inner"``, ``"outer"`` (wall to wall) or ``"unknown"``.
    lengths_mm : tuple of float
        Available main-body lengths (empty if not known).
    sheath_fr : float or None
        Introducer sheath size, French, if known and unambiguous.
    min_neck_length_mm : float or None
        IFU minimum proximal neck (landing) length, if known.
    source : str
        Where the numbers come from.
    confidence : str
        One of :data:`CONFIDENCE_TAGS`.
    notes : str
        Caveats (conflicts between sources, assumptions).
    catalogue_code : str or None
        Manufacturer catalogue code, if known.
    region : str
        ``"abdominal"`` or ``"thoracic"``.
    max_infrarenal_angle_deg, max_suprarenal_angle_deg : float or None
        IFU angulation limits, if the source gives them.
    long_neck_length_mm, long_neck_max_infrarenal_angle_deg : float or None
        Angle-conditional rule: with a neck of at least ``long_neck_length_mm`` the IFU
        allows up to ``long_neck_max_infrarenal_angle_deg`` (Endurant: 15 mm, 75 deg).
    limits_source : str
        Source of the neck length / angle limits.
    iliac_min_mm, iliac_max_mm, min_iliac_seal_length_mm : float or None
        Iliac landing envelope, if the source gives it.
    limbs : tuple of Limb
        Iliac limb sizes, where a source lists them.
    iliac_source : str
        Source of the iliac envelope and limbs.
    radial_force : RadialForce
        The device's pressure-diameter curve; ``RadialForce()`` (generic, uncalibrated) when
        the catalog gives none.
    """

    family_key: str
    manufacturer: str
    family: str
    proximal_diameter_mm: float
    neck_min_mm: float
    neck_max_mm: float
    measurement_convention: str
    lengths_mm: tuple[float, ...] = ()
    sheath_fr: float | None = None
    min_neck_length_mm: float | None = None
    source: str = ""
    confidence: str = "R"
    notes: str = ""
    catalogue_code: str | None = None
    region: str = "abdominal"
    max_infrarenal_angle_deg: float | None = None
    max_suprarenal_angle_deg: float | None = None
    long_neck_length_mm: float | None = None
    long_neck_max_infrarenal_angle_deg: float | None = None
    limits_source: str = ""
    iliac_min_mm: float | None = None
    iliac_max_mm: float | None = None
    min_iliac_seal_length_mm: float | None = None
    limbs: tuple[Limb, ...] = ()
    iliac_source: str = ""
    radial_force: RadialForce = field(default_factory=RadialForce)

    @property
    def label(self) -> str:
        """Human-readable label, e.g. ``"Medtronic Endurant II 28 mm"``."""
        return f"{self.manufacturer} {self.family} {self.proximal_diameter_mm:g} mm"

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        d = asdict(self)
        d["lengths_mm"] = list(self.lengths_mm)
        d["limbs"] = [asdict(x) for x in self.limbs]
        return d


@dataclass(frozen=True)
class Catalog:
    """A validated device catalog.

    Attributes
    ----------
    devices : tuple of Device
        Every size of every family, in file order.
    path : str
        The file it was read from.
    schema_version : int
        The file's ``schema_version``.
    """

    devices: tuple[Device, ...]
    path: str = ""
    schema_version: int = 1

    @property
    def families(self) -> tuple[str, ...]:
        """Family keys in file order."""
        return tuple(dict.fromkeys(d.family_key for d in self.devices))

    def family(self, key: str) -> tuple[Device, ...]:
        """The sizes of one family."""
        out = tuple(d for d in self.devices if d.family_key == key)
        if not out:
            raise InputError(f"family = {key!r}: unknown; known: {', '.join(self.families)}")
        return out


def _is_num(v) -> bool:
    """A finite number within the catalog bound ``MAX_COORD_MM`` (``docs/limits.md``)."""
    return (
        isinstance(v, (int, float))
        and not isinstance(v, bool)
        and math.isfinite(v)
        and abs(v) <= MAX_COORD_MM
    )


def _validate_family(i: int, fam: object, errors: list[str]) -> list[dict[str, Any]]:
    """Check one ``[[family]]`` table; append messages to ``errors``; return merged sizes."""
    where = f"family[{i}]"
    if not isinstance(fam, dict):
        errors.append(f"{where}: must be a table")
        return []
    if isinstance(fam.get("key"), str):
        where = f"family[{i}] ({fam['key']})"
    for k in _FAMILY_REQUIRED:
        if k not in fam:
            errors.append(f"{where}.{k}: missing (required)")
    for k in fam:
        if k not in _FAMILY_REQUIRED + _FAMILY_OPTIONAL:
            allowed = ", ".join(_FAMILY_REQUIRED + _FAMILY_OPTIONAL)
            errors.append(f"{where}.{k}: unknown key; allowed {allowed}")
    for k in ("key", "manufacturer", "name", "source"):
        if k in fam and not (isinstance(fam[k], str) and fam[k].strip()):
            errors.append(f"{where}.{k} = {fam[k]!r}: must be a non-empty string")
    if "notes" in fam and not isinstance(fam["notes"], str):
        errors.append(f"{where}.notes = {fam['notes']!r}: must be a string")
    if "measurement_convention" in fam and fam["measurement_convention"] not in CONVENTIONS:
        errors.append(
            f"{where}.measurement_convention = {fam['measurement_convention']!r}: "
            f"must be one of {', '.join(CONVENTIONS)}"
        )
    if "confidence" in fam and fam["confidence"] not in CONFIDENCE_TAGS:
        errors.append(
            f"{where}.confidence = {fam['confidence']!r}: "
            f"must be one of {', '.join(CONFIDENCE_TAGS)}"
        )
    for k in _FAMILY_NUMBERS:
        if k in fam and not (_is_num(fam[k]) and fam[k] > 0):
            errors.append(f"{where}.{k} = {fam[k]!r}: must be a number > 0 and <= {MAX_COORD_MM:g}")
    if "region" in fam and fam["region"] not in REGIONS:
        errors.append(f"{where}.region = {fam['region']!r}: must be one of {', '.join(REGIONS)}")
    for k in ("limits_source", "iliac_source"):
        if k in fam and not isinstance(fam[k], str):
            errors.append(f"{where}.{k} = {fam[k]!r}: must be a string")
    if ("long_neck_length_mm" in fam) != ("long_neck_max_infrarenal_angle_deg" in fam):
        errors.append(
            f"{where}: long_neck_length_mm and long_neck_max_infrarenal_angle_deg go together"
        )
    limbs = fam.get("limb", [])
    if not isinstance(limbs, list):
        errors.append(f"{where}.limb: must be a list of [[family.limb]] tables")
    else:
        for j, lb in enumerate(limbs):
            keys = ("limb_diameter_mm", "vessel_min_mm", "vessel_max_mm")
            if not (
                isinstance(lb, dict)
                and set(lb) == set(keys)
                and all(_is_num(lb[k]) and lb[k] > 0 for k in keys)
                and lb["vessel_min_mm"] <= lb["vessel_max_mm"]
            ):
                errors.append(
                    f"{where}.limb[{j}] = {lb!r}: must hold numbers > 0 {', '.join(keys)} "
                    "with vessel_min_mm <= vessel_max_mm"
                )
    sizes = fam.get("size", [])
    if not isinstance(sizes, list) or not sizes:
        errors.append(f"{where}.size: must be a non-empty list of [[family.size]] tables")
        return []
    merged = []
    for j, size in enumerate(sizes):
        sw = f"{where}.size[{j}]"
        if not isinstance(size, dict):
            errors.append(f"{sw}: must be a table")
            continue
        n_before = len(errors)
        for k in _SIZE_REQUIRED:
            if k not in size:
                errors.append(f"{sw}.{k}: missing (required)")
        for k in size:
            if k not in _SIZE_REQUIRED + _SIZE_OPTIONAL:
                errors.append(
                    f"{sw}.{k}: unknown key; allowed {', '.join(_SIZE_REQUIRED + _SIZE_OPTIONAL)}"
                )
        for k in _SIZE_REQUIRED + ("sheath_fr", "min_neck_length_mm"):
            if k in size and not (_is_num(size[k]) and size[k] > 0):
                errors.append(
                    f"{sw}.{k} = {size[k]!r}: must be a number > 0 and <= {MAX_COORD_MM:g}"
                )
        if (
            _is_num(size.get("neck_min_mm"))
            and _is_num(size.get("neck_max_mm"))
            and size["neck_min_mm"] > size["neck_max_mm"]
        ):
            errors.append(
                f"{sw}.neck_min_mm = {size['neck_min_mm']!r}: must be <= "
                f"neck_max_mm = {size['neck_max_mm']!r}"
            )
        if "lengths_mm" in size:
            ls = size["lengths_mm"]
            if not (isinstance(ls, list) and all(_is_num(x) and x > 0 for x in ls)):
                errors.append(f"{sw}.lengths_mm = {ls!r}: must be a list of numbers > 0")
        if "confidence" in size and size["confidence"] not in CONFIDENCE_TAGS:
            errors.append(
                f"{sw}.confidence = {size['confidence']!r}: "
                f"must be one of {', '.join(CONFIDENCE_TAGS)}"
            )
        for k in ("source", "notes", "catalogue_code"):
            if k in size and not isinstance(size[k], str):
                errors.append(f"{sw}.{k} = {size[k]!r}: must be a string")
        if len(errors) == n_before:
            merged.append(size)
    return merged


def load_catalog(path: str | Path | None = None) -> Catalog:
    """Read and validate a device catalog TOML file.

    Parameters
    ----------
    path : str or Path, optional
        Catalog file; default the packaged ``stent_pymunk/data/devices.toml``.

    Returns
    -------
    Catalog

    Raises
    ------
    InputError
        If the file cannot be read or parsed, or any field is bad. Every bad field is listed
        in one message (``family[i] (key).size[j].field = value: what is allowed``).
    """
    if path is None:
        path = DEFAULT_CATALOG_PATH
    p = Path(path)
    where = str(p)
    doc = parse_toml(read_text(p, "catalog", encoding="utf-8-sig"), f"catalog {where}")
    errors: list[str] = []
    for k in doc:
        if k not in ("schema_version", "family", "lengths"):  # lengths: selection.planning
            errors.append(f"{k}: unknown top-level key; allowed schema_version, family")
    version = doc.get("schema_version", 1)
    if version != 1:
        errors.append(f"schema_version = {version!r}: must be 1")
    fams = doc.get("family")
    if not isinstance(fams, list) or not fams:
        errors.append("family: missing; the catalog needs at least one [[family]] table")
        fams = []
    devices: list[Device] = []
    seen: dict[str, int] = {}
    for i, fam in enumerate(fams):
        sizes = _validate_family(i, fam, errors)
        if not isinstance(fam, dict):
            continue
        rf = (
            _radial_force(f"family[{i}]", fam["radial_force"], errors)
            if "radial_force" in fam
            else RadialForce()
        )
        key = fam.get("key")
        if isinstance(key, str):
            if key in seen:
                errors.append(f"family[{i}].key = {key!r}: duplicate of family[{seen[key]}]")
            seen.setdefault(key, i)
        if any(k not in fam for k in _FAMILY_REQUIRED):
            continue
        for size in sizes:
            devices.append(
                Device(
                    family_key=fam["key"],
                    manufacturer=fam["manufacturer"],
                    family=fam["name"],
                    proximal_diameter_mm=float(size["proximal_diameter_mm"]),
                    neck_min_mm=float(size["neck_min_mm"]),
                    neck_max_mm=float(size["neck_max_mm"]),
                    measurement_convention=fam["measurement_convention"],
                    lengths_mm=tuple(float(x) for x in size.get("lengths_mm", ())),
                    sheath_fr=None if "sheath_fr" not in size else float(size["sheath_fr"]),
                    min_neck_length_mm=_opt_float(
                        size.get("min_neck_length_mm", fam.get("min_neck_length_mm"))
                    ),
                    source=size["source"] if "source" in size else fam["source"],
                    confidence=size["confidence"] if "confidence" in size else fam["confidence"],
                    notes="; ".join(x for x in (fam.get("notes", ""), size.get("notes", "")) if x),
                    catalogue_code=size.get("catalogue_code"),
                    region=fam.get("region", "abdominal"),
                    max_infrarenal_angle_deg=_opt_float(fam.get("max_infrarenal_angle_deg")),
                    max_suprarenal_angle_deg=_opt_float(fam.get("max_suprarenal_angle_deg")),
                    long_neck_length_mm=_opt_float(fam.get("long_neck_length_mm")),
                    long_neck_max_infrarenal_angle_deg=_opt_float(
                        fam.get("long_neck_max_infrarenal_angle_deg")
                    ),
                    limits_source=fam.get("limits_source", ""),
                    iliac_min_mm=_opt_float(fam.get("iliac_min_mm")),
                    iliac_max_mm=_opt_float(fam.get("iliac_max_mm")),
                    min_iliac_seal_length_mm=_opt_float(fam.get("min_iliac_seal_length_mm")),
                    limbs=tuple(
                        Limb(
                            float(x["limb_diameter_mm"]),
                            float(x["vessel_min_mm"]),
                            float(x["vessel_max_mm"]),
                        )
                        for x in fam.get("limb", ())
                    ),
                    iliac_source=fam.get("iliac_source", ""),
                    radial_force=rf,
                )
            )
    if errors:
        raise InputError(f"catalog {where}: {len(errors)} bad field(s): " + "; ".join(errors))
    return Catalog(tuple(devices), where, int(version))


#: IFU bands are printed in whole mm (19-20, 21-22, ...): a measured diameter D belongs to
#: the band ``[lo - 0.5, hi + 0.5)``, so bands tile the line with no gap. The cliff between
#: two bands is shown by the "band edge: re-measure" light, not hidden by rounding.
BAND_HALF_WIDTH_MM: float = 0.5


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
    >>> [d.proximal_diameter_mm for d in sizes_for(load_catalog().family("endurant-ii"), 22.4)]
    [25.0]
    """
    if d_mm is None:
        return ()
    h = BAND_HALF_WIDTH_MM
    return tuple(d for d in devices if d.neck_min_mm - h <= d_mm < d.neck_max_mm + h)


def _opt_float(v) -> float | None:
    return None if v is None else float(v)


def oversizing(proximal_diameter_mm: float, neck_diameter_mm: float) -> float:
    """Relative oversizing ``D_graft / D_neck - 1`` (0.15 = 15 %).

    Same formula as peer tools (``vaschax/EVARSIZING``: 26 mm on 24 mm -> 8.33 %).
    """
    if not (_is_num(neck_diameter_mm) and neck_diameter_mm > 0):
        raise InputError(f"neck_diameter_mm = {neck_diameter_mm!r}: must be a number > 0")
    return proximal_diameter_mm / neck_diameter_mm - 1.0


@dataclass(frozen=True)
class Candidate:
    """A device indicated for the measured neck.

    Attributes
    ----------
    device : Device
        The indicated size.
    oversizing : float
        ``device.proximal_diameter_mm / neck_diameter_mm - 1`` with the measured (unrounded)
        neck.
    in_oversizing_window : bool
        ``oversizing`` within :data:`OVERSIZING_WINDOW` (10-25 %).
    neck_length_ok : bool or None
        Landing length >= the IFU minimum neck length; None if either is unknown.
    lengths_fitting_mm : tuple of float
        Available lengths <= ``stent_length_mm`` (all lengths if it was not given).
    """

    device: Device
    oversizing: float
    in_oversizing_window: bool
    neck_length_ok: bool | None = None
    lengths_fitting_mm: tuple[float, ...] = ()

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {
            "device": self.device.to_dict(),
            "label": self.device.label,
            "oversizing": self.oversizing,
            "oversizing_pct": 100.0 * self.oversizing,
            "in_oversizing_window": self.in_oversizing_window,
            "neck_length_ok": self.neck_length_ok,
            "lengths_fitting_mm": list(self.lengths_fitting_mm),
        }


@dataclass(frozen=True)
class Selection:
    """Result of :func:`candidates`: the indicated devices and why others are not.

    Attributes
    ----------
    neck_diameter_mm : float
        Measured neck diameter.
    neck_matched_mm : float
        The value compared with the IFU bands (rounded to ``neck_resolution_mm``).
    landing_length_mm, stent_length_mm : float or None
        The lengths used for filtering, if given.
    candidates : tuple of Candidate
        Indicated devices, sorted by |oversizing - 15 %|.
    reasons : tuple of str
        When nothing is indicated: why (one overall sentence first); otherwise notes on
        families that were filtered out.
    """

    neck_diameter_mm: float
    neck_matched_mm: float
    landing_length_mm: float | None
    stent_length_mm: float | None
    candidates: tuple[Candidate, ...]
    reasons: tuple[str, ...] = field(default_factory=tuple)

    @property
    def indicated(self) -> bool:
        """True if at least one device is indicated."""
        return bool(self.candidates)

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return {
            "neck_diameter_mm": self.neck_diameter_mm,
            "neck_matched_mm": self.neck_matched_mm,
            "landing_length_mm": self.landing_length_mm,
            "stent_length_mm": self.stent_length_mm,
            "indicated": self.indicated,
            "candidates": [c.to_dict() for c in self.candidates],
            "reasons": list(self.reasons),
        }


def _round_to(x: float, res: float | None) -> float:
    if not res:
        return x
    return math.floor(x / res + 0.5) * res


def candidates(
    catalog: Catalog,
    neck_diameter_mm: float,
    landing_length_mm: float | None = None,
    *,
    stent_length_mm: float | None = None,
    neck_resolution_mm: float | None = 1.0,
    confidence: Sequence[str] = ACCEPTED_CONFIDENCE,
    families: Sequence[str] | None = None,
) -> Selection:
    """Devices whose IFU neck range contains the measured neck diameter.

    Parameters
    ----------
    catalog : Catalog
        From :func:`load_catalog`.
    neck_diameter_mm : float
        Measured neck diameter, mm, in the convention of the device (see
        ``Device.measurement_convention``; a lumen-surface section gives inner-wall sizes).
    landing_length_mm : float, optional
        Length of the proximal landing (seal) zone, mm. Devices whose IFU minimum neck
        length is larger are not indicated; devices with an unknown minimum are kept with
        ``neck_length_ok = None``.
    stent_length_mm : float, optional
        Distance between the top and bottom stent planes (report section 5.5.2), mm. A device
        with known lengths is indicated only if one of them is <= this distance.
    neck_resolution_mm : float or None
        IFU tables give whole-mm bands (19-20, 21-22, ...); the measured neck is rounded to
        this resolution before it is compared with them (20.4 -> 20, 20.5 -> 21). None
        compares the raw value (then 20.5 falls between the bands).
    confidence : sequence of str
        Confidence tags accepted; by default recalled ("R") rows are not recommended.
    families : sequence of str, optional
        Restrict to these family keys.

    Returns
    -------
    Selection
        Candidates with their oversizing, and reasons when none is indicated.

    Raises
    ------
    InputError
        If a diameter or length is not a positive number, or a tag/family is unknown.
    """
    if not (_is_num(neck_diameter_mm) and neck_diameter_mm > 0):
        raise InputError(f"neck_diameter_mm = {neck_diameter_mm!r}: must be a number > 0")
    for name, v in (("landing_length_mm", landing_length_mm), ("stent_length_mm", stent_length_mm)):
        if v is not None and not (_is_num(v) and v > 0):
            raise InputError(f"{name} = {v!r}: must be a number > 0 (or None)")
    bad = [c for c in confidence if c not in CONFIDENCE_TAGS]
    if bad:
        raise InputError(f"confidence = {bad!r}: each must be one of {', '.join(CONFIDENCE_TAGS)}")
    pool = catalog.devices
    if families is not None:
        unknown = [f for f in families if f not in catalog.families]
        if unknown:
            raise InputError(
                f"families = {unknown!r}: unknown; known: {', '.join(catalog.families)}"
            )
        pool = tuple(d for d in pool if d.family_key in families)
    neck = float(neck_diameter_mm)
    matched = _round_to(neck, neck_resolution_mm)
    shown = f"{neck:.1f} mm" + ("" if matched == neck else f" (matched as {matched:g} mm)")
    reasons: list[str] = []

    excluded_conf = [d for d in pool if d.confidence not in confidence]
    usable = [d for d in pool if d.confidence in confidence]
    in_range = [d for d in usable if d.neck_min_mm <= matched <= d.neck_max_mm]
    out: list[Candidate] = []
    for d in in_range:
        ok_len = None
        if landing_length_mm is not None and d.min_neck_length_mm is not None:
            ok_len = landing_length_mm >= d.min_neck_length_mm
            if not ok_len:
                reasons.append(
                    f"{d.label}: landing length {landing_length_mm:.1f} mm is below "
                    f"its IFU minimum neck length {d.min_neck_length_mm:g} mm"
                )
                continue
        fitting = d.lengths_mm
        if stent_length_mm is not None and d.lengths_mm:
            fitting = tuple(x for x in d.lengths_mm if x <= stent_length_mm)
            if not fitting:
                reasons.append(
                    f"{d.label}: shortest length {min(d.lengths_mm):g} mm exceeds "
                    f"the stent length {stent_length_mm:.1f} mm"
                )
                continue
        os_ = oversizing(d.proximal_diameter_mm, neck)
        lo, hi = OVERSIZING_WINDOW
        out.append(Candidate(d, os_, lo <= os_ <= hi, ok_len, tuple(fitting)))
    out.sort(key=lambda c: (abs(c.oversizing - 0.15), c.device.family_key))

    if not out:
        if not usable:
            reasons.insert(
                0, f"no device of the accepted confidence ({', '.join(confidence)}) in the catalog"
            )
        elif not in_range:
            top = max(d.neck_max_mm for d in usable)
            bottom = min(d.neck_min_mm for d in usable)
            if matched > top:
                head = f"neck {shown} is above the largest treated range {top:g} mm of any device"
            elif matched < bottom:
                head = (
                    f"neck {shown} is below the smallest treated range {bottom:g} mm of any device"
                )
            else:
                head = f"neck {shown} falls in no device's treated range"
            reasons.insert(0, head)
        else:
            reasons.insert(
                0,
                f"neck {shown} is in the treated range of "
                f"{len(in_range)} device(s) but the length criteria exclude all",
            )
        conf_hits = [d for d in excluded_conf if d.neck_min_mm <= matched <= d.neck_max_mm]
        if conf_hits:
            reasons.append(
                f"{len(conf_hits)} device(s) of excluded confidence "
                f"({', '.join(sorted({d.confidence for d in conf_hits}))}) would "
                "match: " + ", ".join(d.label for d in conf_hits)
            )
    return Selection(neck, matched, landing_length_mm, stent_length_mm, tuple(out), tuple(reasons))
