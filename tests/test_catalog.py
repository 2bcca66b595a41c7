"""Tests of stent_pymunk.catalog: the packaged catalog, validation and selection."""

from __future__ import annotations

import json

import pytest

from stent_pymunk.catalog import (
    CONFIDENCE_TAGS,
    CONVENTIONS,
    candidates,
    load_catalog,
    oversizing,
)
from stent_pymunk.errors import InputError


@pytest.fixture(scope="module")
def catalog():
    return load_catalog()


def test_default_catalog_loads(catalog):
    assert set(catalog.families) >= {
        "endurant-ii",
        "excluder-c3",
        "excluder-conformable",
        "zenith-alpha",
        "zenith-flex",
    }
    for d in catalog.devices:
        assert d.neck_min_mm <= d.neck_max_mm < d.proximal_diameter_mm
        assert d.confidence in CONFIDENCE_TAGS
        assert d.measurement_convention in CONVENTIONS
        assert d.source
    e28 = next(d for d in catalog.family("endurant-ii") if d.proximal_diameter_mm == 28)
    assert (e28.neck_min_mm, e28.neck_max_mm) == (23.0, 25.0)
    assert e28.measurement_convention == "inner"
    assert e28.confidence == "V-peer"
    assert e28.lengths_mm == (124.0, 145.0, 166.0)
    assert e28.sheath_fr is None  # 18 vs 20 Fr conflict
    # Zenith Flex: verified envelope, recalled size table
    assert {d.confidence for d in catalog.family("zenith-flex")} == {"R"}
    assert all(d.min_neck_length_mm == 15.0 for d in catalog.family("zenith-flex"))


def test_neck_inside_range_is_candidate(catalog):
    sel = candidates(catalog, 24.0)
    assert sel.indicated
    labels = {(c.device.family_key, c.device.proximal_diameter_mm) for c in sel.candidates}
    assert ("endurant-ii", 28.0) in labels
    assert ("zenith-alpha", 28.0) in labels
    assert ("excluder-c3", 28.5) in labels
    c = next(c for c in sel.candidates if c.device.family_key == "endurant-ii")
    assert c.oversizing == pytest.approx(28.0 / 24.0 - 1.0)
    assert c.in_oversizing_window
    # recalled rows are not recommended by default
    assert all(c.device.confidence != "R" for c in sel.candidates)
    # sorted by distance from 15 % oversizing
    gaps = [abs(c.oversizing - 0.15) for c in sel.candidates]
    assert gaps == sorted(gaps)
    assert json.loads(json.dumps(sel.to_dict()))["indicated"] is True


def test_neck_above_every_range(catalog):
    sel = candidates(catalog, 35.0)
    assert not sel.indicated
    assert sel.reasons[0] == "neck 35.0 mm is above the largest treated range 32 mm of any device"


def test_neck_below_every_range(catalog):
    sel = candidates(catalog, 14.0)
    assert not sel.indicated
    assert "below the smallest treated range 16 mm" in sel.reasons[0]


def test_neck_rounding_to_whole_mm(catalog):
    # Endurant bands 19-20 -> 23 mm and 21-22 -> 25 mm
    def endurant(neck, **kw):
        sel = candidates(catalog, neck, families=["endurant-ii"], **kw)
        return [c.device.proximal_diameter_mm for c in sel.candidates]

    assert endurant(20.4) == [23.0]
    assert endurant(20.6) == [25.0]
    assert endurant(20.5, neck_resolution_mm=None) == []
    sel = candidates(catalog, 20.5, families=["endurant-ii"], neck_resolution_mm=None)
    assert "falls in no device's treated range" in sel.reasons[0]


def test_landing_length_filter(catalog):
    sel = candidates(catalog, 24.0, 8.0, families=["endurant-ii", "zenith-alpha"])
    fams = {c.device.family_key for c in sel.candidates}
    assert fams == {"zenith-alpha"}  # Endurant needs >= 10 mm; Alpha has no minimum listed
    assert sel.candidates[0].neck_length_ok is None
    assert any("below its IFU minimum neck length 10 mm" in r for r in sel.reasons)
    sel = candidates(catalog, 24.0, 12.0, families=["endurant-ii"])
    assert sel.candidates[0].neck_length_ok is True
    none = candidates(catalog, 24.0, 5.0, families=["endurant-ii"])
    assert not none.indicated
    assert "length criteria exclude all" in none.reasons[0]


def test_stent_length_filter(catalog):
    sel = candidates(catalog, 24.0, stent_length_mm=150.0, families=["endurant-ii"])
    assert sel.candidates[0].lengths_fitting_mm == (124.0, 145.0)
    sel = candidates(catalog, 24.0, stent_length_mm=100.0, families=["endurant-ii"])
    assert not sel.indicated


def test_recalled_rows_on_request(catalog):
    sel = candidates(catalog, 24.0, families=["zenith-flex"])
    assert not sel.indicated
    assert any("excluded confidence (R)" in r for r in sel.reasons)
    sel = candidates(catalog, 24.0, families=["zenith-flex"], confidence=CONFIDENCE_TAGS)
    assert [c.device.proximal_diameter_mm for c in sel.candidates] == [28.0]


def test_oversizing_formula():
    assert oversizing(26.0, 24.0) == pytest.approx(0.0833, abs=1e-4)  # EVARSIZING's test value
    with pytest.raises(InputError, match="neck_diameter_mm = 0"):
        oversizing(26.0, 0)


def test_bad_arguments(catalog):
    with pytest.raises(InputError, match="neck_diameter_mm = -3"):
        candidates(catalog, -3)
    with pytest.raises(InputError, match="families = \\['nope'\\]: unknown"):
        candidates(catalog, 24.0, families=["nope"])
    with pytest.raises(InputError, match="confidence"):
        candidates(catalog, 24.0, confidence=["maybe"])


BAD = """
schema_version = 1

[[family]]
key = "x"
manufacturer = "Acme"
name = "Bad"
measurement_convention = "middle"
source = "test"
confidence = "sure"
colour = "red"

  [[family.size]]
  proximal_diameter_mm = 28.0
  neck_min_mm = 26.0
  neck_max_mm = 23.0

  [[family.size]]
  proximal_diameter_mm = "big"
  neck_min_mm = 20.0
  neck_max_mm = 22.0
  lengths_mm = [100, -5]

[[family]]
key = "y"
name = "No maker"
measurement_convention = "inner"
source = "test"
confidence = "V"
"""


def test_bad_catalog_lists_every_field(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(BAD)
    with pytest.raises(InputError) as exc:
        load_catalog(f)
    msg = str(exc.value)
    assert "\n" not in msg
    for part in [
        "family[0] (x).measurement_convention = 'middle': must be one of inner, outer, unknown",
        "family[0] (x).confidence = 'sure': must be one of V, V-peer, R, D",
        "family[0] (x).colour: unknown key",
        "family[0] (x).size[0].neck_min_mm = 26.0: must be <= neck_max_mm = 23.0",
        "family[0] (x).size[1].proximal_diameter_mm = 'big': must be a number > 0",
        "family[0] (x).size[1].lengths_mm = [100, -5]: must be a list of numbers > 0",
        "family[1] (y).manufacturer: missing (required)",
        "family[1] (y).size: must be a non-empty list",
    ]:
        assert part in msg
    assert "8 bad field(s)" in msg


def test_unreadable_catalogs(tmp_path):
    with pytest.raises(InputError, match="cannot be read"):
        load_catalog(tmp_path / "missing.toml")
    f = tmp_path / "broken.toml"
    f.write_text("[[family]\nkey = ")
    with pytest.raises(InputError, match="not valid TOML"):
        load_catalog(f)


BAD_LIMITS = """
schema_version = 1
[[family]]
key = "z"
manufacturer = "M"
name = "N"
measurement_convention = "inner"
source = "test"
confidence = "V"
region = "cerebral"
max_infrarenal_angle_deg = -5
long_neck_length_mm = 15.0
  [[family.limb]]
  limb_diameter_mm = 10.0
  vessel_min_mm = 12.0
  vessel_max_mm = 9.0
  [[family.size]]
  proximal_diameter_mm = 23.0
  neck_min_mm = 19.0
  neck_max_mm = 20.0
"""


def test_limits_regions_and_limbs_validated(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(BAD_LIMITS)
    with pytest.raises(InputError) as exc:
        load_catalog(f)
    msg = str(exc.value)
    for part in [
        "region = 'cerebral': must be one of abdominal, thoracic",
        "max_infrarenal_angle_deg = -5: must be a number > 0",
        "long_neck_length_mm and long_neck_max_infrarenal_angle_deg go together",
        "limb[0] = ",
    ]:
        assert part in msg


def test_packaged_limits_have_sources(catalog):
    """Every encoded limit comes with its source; families without one say so."""
    for key in catalog.families:
        d = catalog.family(key)[0]
        assert d.region == "abdominal"  # no thoracic family: no citable source (references.md)
        assert d.limits_source
        if d.iliac_min_mm is not None or d.limbs:
            assert d.iliac_source
    end = catalog.family("endurant-ii")[0]
    assert (end.long_neck_length_mm, end.long_neck_max_infrarenal_angle_deg) == (15.0, 75.0)
    assert [x.limb_diameter_mm for x in end.limbs] == [10.0, 13.0, 16.0, 20.0, 24.0, 28.0]
    assert catalog.family("treo")[0].max_infrarenal_angle_deg is None  # [R] value not coded
