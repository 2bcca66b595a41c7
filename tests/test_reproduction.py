"""docs/reproduction.md is generated from code and its numbers are checked by hand."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MMHG = 101325.0 / 760.0


@pytest.fixture(scope="module")
def gen():
    spec = importlib.util.spec_from_file_location(
        "make_reproduction", ROOT / "docs" / "make_reproduction.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def num(gen):
    return gen.reproduction_numbers()


def test_page_is_up_to_date(gen):
    committed = (ROOT / "docs" / "reproduction.md").read_text(encoding="utf-8")
    assert gen.reproduction_markdown() == committed, (
        "docs/reproduction.md is stale: run PYTHONPATH=. .venv/bin/python docs/make_reproduction.py"
    )


def test_presets_wave_speeds(num):
    for name, ep in [
        ("normal_30y", 4e4),
        ("elderly", 1.4e5),
        ("atherosclerotic", 1.6e5),
        ("aneurysmal", 3.13e5),
    ]:
        p = num["presets"][name]
        assert p["ep_pa"] == pytest.approx(ep)
        assert p["c_m_s"] == pytest.approx(math.sqrt(ep / 2100.0), rel=1e-12)
        assert 4.0 <= p["c_m_s"] <= 12.5
        assert p["c_printed_rho_m_s"] == pytest.approx(math.sqrt(ep / 2.1), rel=1e-12)


def test_table21_by_hand(num):
    r1, r2, r3 = num["table21"]
    # eq. 2.3 as printed, r_v = tube radius: 2F/(l D_t/2) / eps
    assert r1["ep"]["tube_2F"] == pytest.approx(2 * 2.0 / (0.12 * 0.0207) / 0.1 / 1e4)
    assert r2["ep"]["tube_2F"] == pytest.approx(2 * 6.0 / (0.12 * 0.0161) / 0.3 / 1e4)
    assert r3["ep"]["tube_2F"] == pytest.approx(2 * 7.5 / (0.12 * 0.00805) / 0.65 / 1e4)
    # r_v = initial radius: 2F/(l 0.023)/eps; 4F variant
    assert r1["ep"]["initial_2F"] == pytest.approx(2 * 2.0 / (0.12 * 0.023) / 0.1 / 1e4)
    assert r2["ep"]["initial_4F"] == pytest.approx(4 * 6.0 / (0.12 * 0.023) / 0.3 / 1e4)
    # free-body F/(l D_t)
    assert r3["ep"]["freebody_total"] == pytest.approx(7.5 / (0.12 * 0.0161) / 0.65 / 1e4)
    assert r1["ep"]["tube_2F"] == pytest.approx(1.6103, abs=1e-4)
    assert r2["ep"]["initial_4F"] == pytest.approx(2.8986, abs=1e-4)
    assert r3["ep"]["tube_2F"] == pytest.approx(2.3889, abs=1e-4)
    # which rows follow from which reading
    assert r1["matches"] == []
    assert r2["matches"] == ["initial_4F"]
    assert r3["matches"] == ["tube_2F"]
    assert [r["tube_diameter_mm"] for r in (r1, r2, r3)] == pytest.approx([41.4, 32.2, 16.1])


def test_example31_by_hand(num):
    e = num["example31"]
    ln25 = math.log(2.5)
    assert e["a0_diameter_mm"] == pytest.approx(2e3 * math.sqrt(1e-4 / math.pi))
    assert e["a_diameter_mm"] == pytest.approx(17.8412, abs=1e-4)
    assert e["p_printed_rho_mmhg"] == pytest.approx(1.05 * 625 * ln25 / MMHG, rel=1e-12)
    assert e["p_printed_rho_mmhg"] == pytest.approx(4.5102, abs=1e-4)
    assert e["p_si_rho_mmhg"] == pytest.approx(4510.24, abs=1e-2)
    assert e["p_si_rho_kpa"] == pytest.approx(601.316, abs=1e-3)
    assert e["rho_c2_needed_pa"] == pytest.approx(5.8 * MMHG / ln25)
    assert e["rho_needed_at_c25"] == pytest.approx(1.3503, abs=1e-4)
    assert e["ep_implied_by_c25_pa"] == pytest.approx(2 * 1050 * 625)
    assert e["linear_d_printed_rho_mmhg"] == pytest.approx(
        2 * 1.05 * 625 * (math.sqrt(2.5) - 1) / MMHG
    )
    # neither density reproduces 5.8 mmHg
    assert abs(e["p_printed_rho_mmhg"] - 5.8) > 1.0
    assert abs(e["p_si_rho_mmhg"] - 5.8) > 1000.0


def test_fig31_curve(num):
    for row in num["fig31"]:
        a = math.pi * (row["d_mm"] * 1e-3) ** 2 / 4
        assert row["p_printed_rho_mmhg"] == pytest.approx(1.05 * 625 * math.log(a / 1e-4) / MMHG)
        assert row["p_si_rho_mmhg"] == pytest.approx(1000 * row["p_printed_rho_mmhg"])


def test_law_points(num):
    d = [r["d_mm"] for r in num["law"]]
    p = [r["p_pa"] for r in num["law"]]
    assert d[1:5] == pytest.approx([16.1, 32.2, 41.4, 46.0])
    assert p[1:5] == pytest.approx([15600.0, 8700.0, 2100.0, 0.0])
    assert num["law_nominal_mm"] == pytest.approx(46.0, abs=1e-9)


def test_ring_stiffness(num):
    k = num["ring"]["elderly"]
    assert k == pytest.approx(1.4e5 * 0.012 * 0.010 / (0.024 * math.sin(math.pi / 32)))
