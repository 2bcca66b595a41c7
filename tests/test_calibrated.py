"""The calibrated parameter set (issue 12 items 1 and 5; ``docs/calibration.md``).

The round-tube check: a round neck in the calibrated set, simulated, dilates as the closed-form
equilibrium of the same wall and stent laws (``laws.round_tube``) within 5 % (relative), for Ep
40, 140, 313 kPa and oversizing 10, 20, 30 %. The ellipse check: a 0.77 ellipse at 15 %
oversizing keeps a final D_min/D_max ratio between 0.77 and 1 that falls as the tissue support
stiffens across its sourced range.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from stent_pymunk import geometry as geo
from stent_pymunk.calibration import (
    ellipse_final_ratio,
    ellipse_scene,
    round_tube_check,
    round_tube_scene,
)
from stent_pymunk.catalog import load_catalog
from stent_pymunk.engines.model import build_model
from stent_pymunk.errors import InputError
from stent_pymunk.laws.ring import hoop_edge_stiffness_from_ep, ring_equilibrium_strain
from stent_pymunk.laws.round_tube import round_tube_equilibrium
from stent_pymunk.laws.stent import default_stent_law
from stent_pymunk.laws.support import (
    DEFAULT_TISSUE_SUPPORT_PA_PER_M,
    EP_RANGE_PA,
    TISSUE_SUPPORT_RANGE_PA_PER_M,
    tissue_node_stiffness,
)
from stent_pymunk.params import (
    CALIBRATED_LUMEN_PRESSURE_MMHG,
    ModelParams,
    parameter_set,
)
from stent_pymunk.sizing.lights import simulation_light
from stent_pymunk.units import mmhg_to_pa

D0 = 22.0  # neck diameter of the checks, mm (perimeter-equivalent)


def _closed_form(ep_pa, oversize):
    return round_tube_equilibrium(
        D0,
        default_stent_law(D0 * (1 + oversize)),
        ep_pa,
        tissue_support_pa_per_m=DEFAULT_TISSUE_SUPPORT_PA_PER_M,
        lumen_pressure_pa=mmhg_to_pa(CALIBRATED_LUMEN_PRESSURE_MMHG),
    )


# -- the closed form ----------------------------------------------------------------------


def test_closed_form_without_stent_is_the_ring_law():
    """A stent too small to touch: the wall strains as ``laws.ring.ring_equilibrium_strain``
    of the pressure on the stiffness Ep + k_s R0."""
    p = mmhg_to_pa(40.0)
    eq = round_tube_equilibrium(D0, default_stent_law(15.0), 140e3, lumen_pressure_pa=p)
    assert not eq.contact and eq.contact_pressure_pa == 0.0
    assert eq.dilation == pytest.approx(ring_equilibrium_strain(p, 140e3), rel=1e-12)
    ks = 1e6
    eq = round_tube_equilibrium(
        D0, default_stent_law(15.0), 140e3, tissue_support_pa_per_m=ks, lumen_pressure_pa=p
    )
    assert eq.dilation == pytest.approx(ring_equilibrium_strain(p, 140e3 + ks * D0 / 2e3))
    assert eq.gap_mm == pytest.approx((eq.wall_diameter_mm - 15.0) / 2)


def test_closed_form_balances_and_is_monotone():
    """In contact: (Ep + k_s R0)(D - D0)/D = P_s(D) + P_L; stiffer walls dilate less and
    press harder; more oversizing dilates more."""
    law = default_stent_law(D0 * 1.2)
    p = mmhg_to_pa(40.0)
    dil = []
    for ep in (40e3, 140e3, 313e3):
        eq = round_tube_equilibrium(D0, law, ep, tissue_support_pa_per_m=1e6, lumen_pressure_pa=p)
        assert eq.contact
        d = eq.wall_diameter_mm
        lhs = (ep + 1e6 * D0 / 2e3) * (d - D0) / d
        assert lhs == pytest.approx(eq.contact_pressure_pa + p, rel=1e-9)
        assert eq.stent_dilation > 0
        dil.append(eq.dilation)
    assert dil[0] > dil[1] > dil[2]
    over = [
        round_tube_equilibrium(D0, default_stent_law(D0 * (1 + o)), 140e3).dilation
        for o in (0.1, 0.2, 0.3)
    ]
    assert over[0] < over[1] < over[2]


def test_closed_form_refuses_what_the_wall_cannot_hold():
    with pytest.raises(InputError, match="lumen_pressure_pa"):
        round_tube_equilibrium(D0, default_stent_law(25.0), 1e3, lumen_pressure_pa=2e3)
    with pytest.raises(InputError, match="ep_pa"):
        round_tube_equilibrium(D0, default_stent_law(25.0), -1.0)


# -- the parameter sets -------------------------------------------------------------------


def test_report_set_is_table_5_1():
    """The 'report' set is today's defaults, so the golden runs and figures 5.3/5.4 keep it."""
    assert parameter_set("report") == ModelParams()
    assert ModelParams().to_dict() == parameter_set("report").to_dict()
    assert "parameter_set" not in ModelParams().to_dict()
    with pytest.raises(InputError, match="belong to 'calibrated'"):
        parameter_set("report", ep_pa=40e3)
    with pytest.raises(InputError, match="parameter_set = 'tuned'"):
        parameter_set("tuned")


def test_calibrated_set_values_and_sources():
    p = parameter_set("calibrated")
    assert p.parameter_set == "calibrated"
    assert p.aorta_ep_pa == pytest.approx(140e3)
    assert p.lumen_pressure_mmHg == CALIBRATED_LUMEN_PRESSURE_MMHG
    assert p.tissue_support_Pa_per_m == DEFAULT_TISSUE_SUPPORT_PA_PER_M
    lo, hi = TISSUE_SUPPORT_RANGE_PA_PER_M
    assert lo < p.tissue_support_Pa_per_m < hi  # the log centre of the sourced range
    assert p.tissue_support_Pa_per_m * (D0 / 2e3) < EP_RANGE_PA[0]  # below the smallest Ep
    assert p.stent_law == "report" and p.damping == "critical"
    q = parameter_set(
        "calibrated", ep_pa=40e3, stent_law_points=((0.5, 9e3), (1.0, 0.0), (1.02, -2e4))
    )
    assert q.stent_law == "points" and q.aorta_ep_pa == pytest.approx(40e3)
    # round-trips through its dict (scene files)
    assert ModelParams(**q.to_dict()) == q
    with pytest.raises(InputError, match="stent_law_points"):
        parameter_set("calibrated", stent_law_points=((0.5, 1.0), (1.0, 2.0)))
    with pytest.raises(InputError, match="tissue_support_Pa_per_m"):
        ModelParams(tissue_support_Pa_per_m=-1.0)
    with pytest.raises(InputError, match="damping = 'none'"):
        ModelParams(damping="none")


def test_calibrated_rings_are_built_from_the_physical_values():
    scene = round_tube_scene(140e3, 0.2)
    m = build_model(scene)
    a = m.aorta
    r0 = geo.perimeter(a.rest_xy) / (2 * math.pi)
    assert a.k_edge[0] == pytest.approx(hoop_edge_stiffness_from_ep(140e3, r0, a.n, 10.0))
    seg = geo.perimeter(a.rest_xy) / a.n
    kt = tissue_node_stiffness(DEFAULT_TISSUE_SUPPORT_PA_PER_M, seg, 10.0)
    assert np.allclose(a.k_tissue, kt)
    k_r = 4 * a.k_edge * math.sin(math.pi / a.n) ** 2 + a.k_tissue
    assert np.allclose(a.b_tissue, 2 * np.sqrt(k_r * a.mass))  # critical breathing mode
    assert a.pressure_line_load > 0
    assert m.stent.edge_law is not None
    assert any("tissue support" in f for f in m.flags)
    assert any(f.startswith("uncalibrated device") for f in m.flags)


def test_device_curve_drives_the_stent():
    pts = ((0.5, 9e3), (1.0, 0.0), (1.02, -2e4))
    scene = round_tube_scene(140e3, 0.2).replace(
        params=parameter_set("calibrated", stent_law_points=pts)
    )
    law = build_model(scene).stent.edge_law.law
    d_nom = D0 * 1.2
    assert law.nominal_diameter_mm == pytest.approx(d_nom)
    assert law.pressure_pa(0.5 * d_nom) == pytest.approx(9e3)


# -- catalog radial force -----------------------------------------------------------------


def _catalog_with(tmp_path, radial_force: str):
    text = load_catalog().path
    src = open(text, encoding="utf-8").read()
    first = src.index("radial_force = {")
    end = src.index("\n", first)
    out = tmp_path / "cat.toml"
    out.write_text(src[:first] + radial_force + src[end:], encoding="utf-8")
    return out


def test_catalog_points_law_parses_and_bad_ones_are_refused(tmp_path):
    good = (
        'radial_force = { law = "points", diameter_ratio = [0.5, 1.0, 1.02], '
        'pressure_kpa = [9.0, 0.0, -20.0], source = "test bench curve" }'
    )
    cat = load_catalog(_catalog_with(tmp_path, good))
    dev = cat.devices[0]
    assert dev.radial_force.calibrated
    assert dev.radial_force.stent_law_points() == ((0.5, 9e3), (1.0, 0.0), (1.02, -2e4))
    bad = (
        'radial_force = { law = "points", diameter_ratio = [0.5, 1.0], '
        'pressure_kpa = [1.0, 2.0], source = "x" }'
    )
    with pytest.raises(InputError, match="radial_force"):
        load_catalog(_catalog_with(tmp_path, bad))
    with pytest.raises(InputError, match="radial_force.source"):
        load_catalog(_catalog_with(tmp_path, 'radial_force = { law = "generic" }'))


# -- the advisory light -------------------------------------------------------------------


def _run(ep, sealed, app=1.0, gap=0.0, pset="calibrated"):
    seal = {"sealed": sealed, "apposition": app, "gap_area_mm2": gap}
    return SimpleNamespace(status="sealed", seal=seal, ep_kpa=ep, parameter_set=pset)


def test_simulation_light_reports_both_ep_ends_and_never_ranks():
    agree = simulation_light((_run(40, True), _run(313, True)))
    assert agree.colour == "grey" and agree.advisory
    assert "Ep 40 kPa: no gap" in agree.reason and "Ep 313 kPa: no gap" in agree.reason
    assert "uncalibrated device" in agree.reason and "not a pass" in agree.reason
    assert "depends on Ep" not in agree.reason
    split = simulation_light((_run(40, False, 0.8, 3.2), _run(313, True)), device_calibrated=True)
    assert split.colour == "amber" and split.advisory
    assert "verdict depends on Ep (40-313 kPa)" in split.reason
    assert "gap 3.2 mm^2" in split.reason and "uncalibrated device" not in split.reason
    report = simulation_light((_run(None, True, pset="report"),))
    assert "report parameter set" in report.reason and report.colour == "grey"
    failed = simulation_light(
        (SimpleNamespace(status="error", seal=None, ep_kpa=40, parameter_set="calibrated"),)
    )
    assert failed.colour == "grey" and failed.reason.startswith("not assessed")


# -- the simulated checks -----------------------------------------------------------------


@pytest.mark.parametrize("ep_kpa", [40, 140, 313])
@pytest.mark.parametrize("oversize", [0.1, 0.2, 0.3])
def test_round_tube_matches_closed_form_reference(ep_kpa, oversize):
    """Issue 12's grid, reference engine, quasi-static solve: within 5 % (relative). At 40 kPa
    and 10 % the systolic wall outgrows the free stent (no contact): the pressure alone."""
    chk = round_tube_check(round_tube_scene(ep_kpa * 1e3, oversize))
    # the pose is what is checked; the residual convergence is the solver's (tests/engines),
    # and a run that stops at its step limit is listed as such in docs/calibration.md
    assert chk.status in ("settled", "time_limit")
    assert chk.closed_form.dilation == pytest.approx(_closed_form(ep_kpa * 1e3, oversize).dilation)
    assert abs(chk.relative_error) < 0.05


_GRID = [(ep, o) for ep in (40, 140, 313) for o in (0.1, 0.2, 0.3)]


@pytest.mark.parametrize(
    "ep_kpa,oversize",
    [p if p == (140, 0.2) else pytest.param(*p, marks=pytest.mark.slow) for p in _GRID],
)
def test_round_tube_matches_closed_form_pymunk(ep_kpa, oversize):
    """The same grid in the pymunk engine, quasi-static solve (one case in the fast tier)."""
    chk = round_tube_check(round_tube_scene(ep_kpa * 1e3, oversize, engine="pymunk"))
    assert chk.status in ("settled", "time_limit")
    assert abs(chk.relative_error) < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("ep_kpa,oversize", [(140, 0.2), (313, 0.3)])
@pytest.mark.parametrize("engine", ["reference", "pymunk"])
def test_round_tube_matches_closed_form_physical_time(engine, ep_kpa, oversize):
    """Physical time reaches the same pose (critical damping of the calibrated set; 10-40 s a
    run)."""
    scene = round_tube_scene(ep_kpa * 1e3, oversize, engine=engine, solver="dynamic")
    assert abs(round_tube_check(scene).relative_error) < 0.05


@pytest.mark.slow
def test_ellipse_ratio_falls_as_support_stiffens():
    """0.77 ellipse, 15 %: the final ratio lies in (0.77, 1) and falls across the range
    (reference engine, physical time: about 20 s a run)."""
    lo, hi = TISSUE_SUPPORT_RANGE_PA_PER_M
    ratios = []
    for k_s in (lo, DEFAULT_TISSUE_SUPPORT_PA_PER_M, hi):
        r0, r, status, seal = ellipse_final_ratio(ellipse_scene(k_s))
        assert status == "settled" and seal["apposition"] == 1.0
        assert r0 == pytest.approx(0.77, abs=0.005)
        assert r0 < r < 1.0
        ratios.append(r)
    assert ratios[0] > ratios[1] > ratios[2]


# -- select in the calibrated set ---------------------------------------------------------


def _neck(d_mm: float = D0) -> np.ndarray:
    return geo.make("round", math.pi * d_mm, 64)


@pytest.mark.slow
def test_select_calibrated_runs_both_ep_ends_without_the_patients_ep():
    import json

    from stent_pymunk.selection.pipeline import select_devices
    from stent_pymunk.sizing.inputs import PatientAnatomy

    res = select_devices(
        _neck(),
        engine="reference",
        solver="quasi_static",
        parameter_set="calibrated",
        families=["treo"],  # a generic-law family
    )
    assert [r.ep_kpa for r in res.runs] == [40.0, 313.0]
    assert all(r.parameter_set == "calibrated" and r.stent_law == "generic" for r in res.runs)
    cand = next(c for c in res.candidates if c.sim is not None)
    assert len(cand.sims) == 2
    light = next(x for x in cand.lights if x.criterion == "simulation")
    assert light.advisory and light.colour in ("grey", "amber")
    assert "Ep 40 kPa" in light.reason and "Ep 313 kPa" in light.reason
    assert "uncalibrated device" in light.reason
    d = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert d["parameter_set"] == "calibrated"
    assert d["calibration"]["ep_kpa"] == [40.0, 313.0]
    assert d["calibration"]["lumen_pressure_mmHg"] == CALIBRATED_LUMEN_PRESSURE_MMHG
    assert len(d["candidates"][0]["simulations_ep_range"]) == 2
    own = select_devices(
        _neck(),
        anatomy=PatientAnatomy(ep_kpa=140.0, pulse_pressure_mmhg=50.0),
        engine="reference",
        solver="quasi_static",
        parameter_set="calibrated",
        families=["endurant-ii"],
    )
    assert [r.ep_kpa for r in own.runs] == [140.0]
    assert own.to_dict()["calibration"]["lumen_pressure_mmHg"] == 50.0


def test_select_report_set_runs_as_before():
    """The report set: one run per diameter, no calibration labels (today's runs)."""
    from stent_pymunk.selection.pipeline import select_devices

    res = select_devices(_neck(), engine="none", families=["endurant-ii"], parameter_set="report")
    assert res.to_dict()["parameter_set"] == "report" and not res.runs
    with pytest.raises(InputError, match="parameter_set = 'tuned'"):
        select_devices(_neck(), engine="none", parameter_set="tuned")


#: A device curve for the tests: the report law's points relative to its 46 mm nominal.
_REPORT_SHAPED_CURVE = (
    'radial_force = { law = "points", diameter_ratio = [0.15, 0.35, 0.7, 0.9, 1.0, 1.03], '
    'pressure_kpa = [60.0, 15.6, 8.7, 2.1, 0.0, -21.3], source = "test curve" }'
)


def test_run_specs_share_runs_by_diameter_and_law(tmp_path):
    """Calibrated: one run per (diameter, law) and Ep end; report: one per diameter."""
    from stent_pymunk.selection.pipeline import RunOptions, device_tasks, section_input

    cat = load_catalog(_catalog_with(tmp_path, _REPORT_SHAPED_CURVE))
    fam = cat.devices[0].family_key
    devs = [d for d in cat.devices if d.proximal_diameter_mm == 28.0]
    assert any(d.family_key == fam for d in devs) and len(devs) > 1
    section = section_input(_neck())
    tasks = device_tasks(RunOptions(), section, devs)
    laws = {(t.stent_law, t.ep_kpa) for t in tasks}
    own = {f"{d.family_key}:{d.radial_force.law}" for d in devs if d.radial_force.calibrated}
    assert f"{fam}:points" in own and len(tasks) == 2 * (1 + len(own))
    assert laws == {(law, ep) for law in ("generic", *own) for ep in (40.0, 313.0)}
    (rep,) = device_tasks(RunOptions(parameter_set="report"), section, devs)
    assert (rep.diameter, rep.params, rep.ep_kpa) == (28.0, None, None)
    p = RunOptions(pulse_pressure_mmhg=50.0).params(140.0)
    assert p.parameter_set == "calibrated" and p.lumen_pressure_mmHg == 50.0
    assert p.aorta_ep_pa == pytest.approx(140e3)


@pytest.mark.slow
def test_select_device_with_its_own_curve_runs_it(tmp_path):
    """A family with a radial-force curve gets its own runs and no "uncalibrated" flag."""
    from stent_pymunk.selection.pipeline import select_devices

    cat = load_catalog(_catalog_with(tmp_path, _REPORT_SHAPED_CURVE))
    fam = cat.devices[0].family_key
    res = select_devices(
        _neck(),
        anatomy=None,
        catalog=cat,
        engine="reference",
        solver="quasi_static",
        parameter_set="calibrated",
        families=[fam],
    )
    assert {r.stent_law for r in res.runs} == {f"{fam}:points"}
    cand = next(c for c in res.candidates if c.sim is not None)
    light = next(x for x in cand.lights if x.criterion == "simulation")
    assert "uncalibrated device" not in light.reason
    report = select_devices(
        _neck(), catalog=cat, engine="none", families=[fam], parameter_set="report"
    )
    assert report.to_dict()["parameter_set"] == "report"


# -- contact by force (issue 25, item 1): the closed form's "no contact" is never sealed ----


def _neck_around(wall_mm: float, ep_kpa: float) -> float:
    """The rest diameter of a round calibrated wall that the lumen pressure alone widens to
    ``wall_mm`` (``laws.round_tube``: ``D_L = D_0 / (1 - P_L / (Ep + k_s R_0))``, fixed point)."""
    pl, ks, d0 = (
        mmhg_to_pa(CALIBRATED_LUMEN_PRESSURE_MMHG),
        DEFAULT_TISSUE_SUPPORT_PA_PER_M,
        wall_mm,
    )
    for _ in range(60):
        d0 = wall_mm * (1.0 - pl / (ep_kpa * 1e3 + ks * d0 * 0.5e-3))
    return d0


def _catalog_sizes():
    """Every distinct (diameter, radial-force law) of the packaged catalog, as select runs it."""
    from stent_pymunk.selection.pipeline import _law_key

    c = load_catalog()
    sizes = {(d.proximal_diameter_mm, _law_key(d)): d for f in c.families for d in c.family(f)}
    return [sizes[k] for k in sorted(sizes)]


def _round_tube_runs(device, side: float):
    """select's runs (both Ep ends) of ``device`` in round necks whose pressurised wall is
    ``1 + side`` times the free stent diameter, each with the closed form's contact state."""
    from stent_pymunk.selection import pipeline
    from stent_pymunk.selection.options import RunOptions

    opts, d = RunOptions.of(None), device.proximal_diameter_mm
    t = np.linspace(0.0, 2 * np.pi, 128, endpoint=False)
    out = []
    for ep in opts.ep_list_kpa:
        d0 = _neck_around((1.0 + side) * d, ep)
        cf = round_tube_equilibrium(
            d0,
            default_stent_law(d),
            ep * 1e3,
            tissue_support_pa_per_m=DEFAULT_TISSUE_SUPPORT_PA_PER_M,
            lumen_pressure_pa=mmhg_to_pa(CALIBRATED_LUMEN_PRESSURE_MMHG),
        )
        section = pipeline.section_input(0.5 * d0 * np.c_[np.cos(t), np.sin(t)], "proximal")
        law, pts = pipeline._law_key(device), device.radial_force.stent_law_points()
        task = opts.task(*section[:2], d, ep, stent_law=law, stent_law_points=pts)
        out.append((cf, pipeline.run_chain([task])[0]))
    return out


def _check_contact_by_force(device):
    from stent_pymunk.sizing.criteria import contact_margin

    for cf, run in _round_tube_runs(device, 0.02):  # the wall 2 % wider than the free stent
        assert not cf.contact and cf.gap_mm > 0.0
        assert run.status == "not sealed" and run.seal["rule"] == "no_contact_force", run.seal
        # the contact-margin light (PP / Ep at the softest Ep, no tissue support) is red too
        oversize = device.proximal_diameter_mm / cf.wall_diameter_mm - 1.0
        assert contact_margin(oversize).light == "red", oversize
        assert run.seal["apposition"] == 0.0 and run.contact_n_per_m == 0.0
        assert run.seal["crown_apposition"] == 0.0
    for cf, run in _round_tube_runs(device, -0.03):  # 3 % narrower: the stent presses
        assert cf.contact and cf.contact_pressure_pa > 0.0
        assert run.status == "sealed" and run.seal["contact_force_mN"] > 0.0, run.seal
        assert run.seal["crown_apposition"] == 1.0  # a round neck: every crown pressed


def test_a_stent_the_closed_form_leaves_free_is_not_sealed():
    """A 26 mm stent in round necks just wider / narrower than it under pressure (fast tier)."""
    dev = next(d for d in _catalog_sizes() if d.proximal_diameter_mm == 26.0)
    _check_contact_by_force(dev)


@pytest.mark.slow  # 26 sizes x 2 Ep x 2 necks, ~25 s
@pytest.mark.parametrize(
    "device", _catalog_sizes(), ids=lambda d: f"{d.proximal_diameter_mm:g}-{d.family_key}"
)
def test_every_catalog_size_is_sealed_exactly_where_the_closed_form_has_contact(device):
    _check_contact_by_force(device)
