"""Tests of stent_pymunk.catalog: the packaged catalog, its validation and the band lookup."""

from __future__ import annotations

import pytest

from stent_pymunk.catalog import CONFIDENCE_TAGS, CONVENTIONS, load_catalog, sizes_for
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


#: Every printed band edge per family: (diameter, IFU sizes) just outside, at and inside each
#: end of the envelope and at the edges between bands (issue 23: never widen an envelope).
BAND_EDGES = {
    "endurant-ii": [
        (18.9, []),
        (19.0, [23]),
        (20.0, [23]),
        (20.49, [23]),
        (20.5, [25]),
        (21.0, [25]),
        (25.0, [28]),
        (26.0, [32]),
        (32.0, [36]),
        (32.1, []),
    ],
    "excluder-c3": [
        (18.9, []),
        (19.0, [23]),
        (21.0, [23]),
        (21.5, [26]),
        (26.0, [28.5]),
        (26.49, [28.5]),
        (26.5, [31]),
        (32.0, [35]),
        (32.01, []),
    ],
    "excluder-conformable": [
        (15.9, []),
        (16.0, [20]),
        (18.0, [20]),
        (18.24, [20]),
        (18.5, [23]),
        (30.0, [36]),
        (32.0, [36]),
        (32.1, []),
    ],
    "zenith-alpha": [
        (17.9, []),
        (18.0, [22]),
        (21.49, [24]),
        (21.5, [26]),
        (22.0, [26]),
        (22.5, [28]),
        (32.0, [36]),
        (32.1, []),
    ],
    "treo": [
        (16.9, []),
        (17.0, [20]),
        (17.5, [20]),
        (18.0, [20, 22]),
        (18.5, [22]),
        (19.0, [22, 24]),
        (30.0, [33, 36]),
        (32.0, [36]),
        (32.1, []),
    ],
}


BAND_EDGES["endurant-iis"] = BAND_EDGES["endurant-ii"]  # the same printed table
BAND_EDGES["zenith-flex"] = BAND_EDGES["zenith-alpha"]  # recalled (R) rows, as Alpha's


def test_band_edges_cover_every_family(catalog):
    assert set(BAND_EDGES) == set(catalog.families)


@pytest.mark.parametrize("family", sorted(BAND_EDGES))
def test_sizes_from_the_printed_bands_at_every_edge(catalog, family):
    fam = catalog.family(family)
    got = [[d.proximal_diameter_mm for d in sizes_for(fam, x)] for x, _ in BAND_EDGES[family]]
    assert got == [[float(s) for s in want] for _, want in BAND_EDGES[family]]
    assert sizes_for(fam, None) == ()


def test_top_level_lengths_table_is_accepted(tmp_path):
    """Another module reads ``[lengths.<family>]``; the catalog loader accepts it unchecked."""
    text = load_catalog().path
    f = tmp_path / "c.toml"
    body = open(text, encoding="utf-8").read()
    f.write_text(body + "\n[lengths.example-family]\nmain_body_mm = [124.0]\n", encoding="utf-8")
    assert len(load_catalog(f).devices) == len(load_catalog().devices)
    f.write_text(body + "\n[widths]\nx = 1\n", encoding="utf-8")
    with pytest.raises(InputError, match="widths: unknown top-level key"):
        load_catalog(f)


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
        ".limb = ",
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
