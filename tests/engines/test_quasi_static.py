"""Issue 13's quasi-static solve in both engines: closed-form equilibria, the free ring's rest
polygon, determinism, the time-limit status of an unconverged solve, the built-in scenes'
verdicts (against the golden dynamic runs) and the tightly converged pose of issue 18.

Closed form (``docs/engines.md``, "Quasi-static solve"): a regular stent ring of N nodes in
a regular wall ring of N nodes, each stent node on a wall node. By symmetry both stay
regular with one radius; a node of a regular N-gon whose edges carry the tension ``T``
feels ``2 T sin(pi/N)`` toward the centre (the discrete Laplace law of a ring, report
eq. 2.1 / the hoop balance ``P = T / R``), so the contact force ``P`` per node satisfies

    P = -2 k_s (2 R_s s - L0_s) s = 2 k_w (2 R_w s - L0_w) s + k_t (R_w - R_w0),  s = sin(pi/N)

with ``R_s = R_w`` for the reference engine (zero thickness) and ``R_s = R_w - g / cos(pi/N)``
for the pymunk engine (the stent node's circle sits in the wall's corner, ``g = r_s + r_w``
from both edge lines). Bending is unloaded: both rings keep their rest turning angles.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import REPO

from stent_pymunk.engines import get_engine, quasistatic
from stent_pymunk.engines.model import build_model, offset_outward
from stent_pymunk.engines.pymunk import relax
from stent_pymunk.engines.quasistatic.newton import MAX_ITER, converged_pose
from stent_pymunk.scenario import load_scene, scene_from_dict
from stent_pymunk.simulation import simulate

GOLDEN = REPO / "tests" / "golden"
ENGINES = ("reference", "pymunk")
N = 10


def _scene(rigid: bool, k_t: float = 0.0, wall_c: float = 90.0, n_wall: int = N, **params):
    return scene_from_dict(
        {
            "aorta": {
                "shape": "round",
                "circumference_mm": wall_c,
                "n_nodes": n_wall,
                "rigid": rigid,
            },
            "stent": {"circumference_mm": 100.0, "n_nodes": N},
            "params": {
                "tissue": "custom",
                "k_tissue_N_per_m": k_t,
                "b_tissue_Ns_per_m": 0.0,
                "k_linear_aorta_N_per_m": 0.2,
                **params,
            },
            "simulation": {"solver": "quasi_static"},
        }
    )


def _radii(xy: np.ndarray) -> np.ndarray:
    return np.hypot(*(xy - xy.mean(axis=0)).T)


def _closed_form(model, gap: float) -> float:
    """Wall node radius of the symmetric equilibrium (module docstring)."""
    s = math.sin(math.pi / N)
    k_s, k_w = float(model.stent.k_edge[0]), float(model.aorta.k_edge[0])
    k_t = float(model.aorta.k_tissue[0])
    r_s0 = float(model.stent.rest_length[0]) / (2 * s)
    r_w0 = float(model.aorta.rest_length[0]) / (2 * s)
    off = gap / math.cos(math.pi / N)
    a, b = 4 * k_s * s * s, 4 * k_w * s * s + k_t
    if model.aorta.rigid:
        return r_w0
    return (a * (r_s0 + off) + b * r_w0) / (a + b)


def _gap(raw) -> float:
    return float(raw.contact_thickness_mm)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize(("rigid", "k_t"), [(True, 0.0), (False, 0.5), (False, 5.0)])
def test_round_equilibrium_matches_the_closed_form(engine, rigid, k_t):
    m = build_model(_scene(rigid, k_t))
    r = get_engine(engine).run(m)
    assert r.status == "settled" and r.diagnostics.solver == "quasi_static"
    assert r.diagnostics.residual_rel <= quasistatic.QS_TOL["balanced"]
    gap = _gap(r)
    r_wall = _closed_form(m, gap)
    r_stent = r_wall - gap / math.cos(math.pi / N)
    tol = 1e-6 if engine == "reference" else 2e-3  # Newton / dynamic relaxation to 0.2 %
    np.testing.assert_allclose(_radii(r.stent_xy) / r_stent, 1.0, atol=tol)
    np.testing.assert_allclose(_radii(r.aorta_xy) / r_wall, 1.0, atol=tol)
    if not rigid:  # the wall moved: the closed form is not the wall's rest radius
        assert abs(r_wall / float(_radii(m.aorta.init_xy).mean()) - 1) > 1e-4


@pytest.mark.parametrize("engine", ENGINES)
def test_free_ring_relaxes_to_its_rest_polygon(engine):
    m = build_model(_scene(True, wall_c=400.0, n_wall=40))
    r = get_engine(engine).run(m)
    assert r.status == "settled"
    r0 = float(m.stent.rest_length[0]) / (2 * math.sin(math.pi / N))
    tol = 1e-6 if engine == "reference" else 2e-3
    np.testing.assert_allclose(_radii(r.stent_xy) / r0, 1.0, atol=tol)


@pytest.mark.parametrize("engine", ENGINES)
def test_quasi_static_solve_is_deterministic(engine):
    m = build_model(load_scene("asymmetric").replace(simulation={"solver": "quasi_static"}))
    a = get_engine(engine).run(m)
    b = get_engine(engine).run(m)
    assert a.steps == b.steps
    np.testing.assert_array_equal(a.stent_xy, b.stent_xy)
    np.testing.assert_array_equal(a.aorta_xy, b.aorta_xy)


@pytest.mark.parametrize("engine", ENGINES)
def test_an_unconverged_solve_ends_at_the_time_limit_with_its_residual(engine, monkeypatch):
    monkeypatch.setitem(relax.QS_MAX_STEPS, "balanced", 40)
    monkeypatch.setitem(quasistatic.QS_MAX_ITER, "balanced", 2)
    m = build_model(load_scene("blob").replace(simulation={"solver": "quasi_static"}))
    r = get_engine(engine).run(m)
    assert r.status == "time_limit"
    assert r.diagnostics.residual_rel > quasistatic.QS_TOL["balanced"]
    res = simulate(load_scene("blob").replace(simulation={"solver": "quasi_static"}), engine=engine)
    assert res.raw.status == "time_limit"
    assert not res.to_dict()["equilibrium"]["converged"] or res.raw.status != "settled"


@pytest.mark.parametrize("engine", ENGINES)
def test_calibrated_wall_with_law_and_pressure_converges(engine):
    # Ep-based hoop stiffness (~2.5e3 N/m per edge, 4 orders above Table 5.1), tissue
    # support, the report's stent law and a lumen pressure: the sizing runs' set.
    params = {
        "aorta_ep_preset": "normal_30y",
        "tissue": "hard",
        "stent_law": "report",
        "lumen_pressure_mmHg": 100.0,
    }
    sc = load_scene("blob").replace(params=params, simulation={"solver": "quasi_static"})
    m = build_model(sc)
    r = get_engine(engine).run(m)
    assert r.status == "settled"
    assert r.diagnostics.residual_rel <= quasistatic.QS_TOL["balanced"]
    # with margin: the reference solve took 70 of its 600 Newton iterations (issue 28: it
    # ended at the cap when its stent law's energy was flat below 2 % of an edge, where an
    # edge then collapsed), the pymunk relaxation under half of its steps
    cap = quasistatic.QS_MAX_ITER if engine == "reference" else relax.QS_MAX_STEPS
    assert r.steps <= cap["balanced"] // 2, r.steps
    L = np.hypot(*(np.roll(r.stent_xy, -1, axis=0) - r.stent_xy).T)
    assert L.min() > 0.5 * float(m.stent.rest_length.mean())  # no collapsed edge


def test_stent_law_energy_is_the_integral_of_its_push_at_every_length():
    """The tabulated energy's slope is ``-T(L)`` from a collapsed edge to a stretched one.

    Issue 28: the table began at 2 % of the rest length and the energy was flat below it,
    so a Newton solve could collapse an edge at no cost and stall there.
    """
    law = build_model(_scene(True, stent_law="report")).stent.edge_law
    L = law.L0 * np.array([0.001, 0.01, 0.3, 0.99, 1.01, 1.5, 2.9])
    h = 1e-3 * law.L0
    slope = (law.energy(L + h) - law.energy(L - h)) / (2 * h)
    np.testing.assert_allclose(-slope, law(L), rtol=5e-3, atol=1e-3)
    far = law.energy(law.L0 * np.array([2.9, 3.5, 5.0]))
    assert np.all(np.diff(far) > 0)  # past the table the energy still rises


@pytest.mark.slow
@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("scene", ["round", "blob", "asymmetric", "rectangle", "triangle"])
def test_built_in_scene_verdicts_match_the_golden_dynamic_runs(engine, scene):
    golden = json.loads((GOLDEN / f"{scene}.json").read_text())[engine]["seal"]
    res = simulate(load_scene(scene).replace(simulation={"solver": "quasi_static"}), engine=engine)
    assert res.raw.status == "settled"
    assert res.seal.sealed == golden["sealed"]


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["round", "asymmetric", "rectangle", "triangle", "blob"])
def test_converged_pose_is_an_equilibrium_the_engines_reach(scene):
    """Each engine's pose lies within 1 % D of an equilibrium of the tight solve's energy.

    The equilibrium is not always one pose: on ``triangle`` and ``blob`` the stent can slide
    along the wall at equal energy (the tight solve and the Newton polish of pymunk's pose
    agree in energy to 1e-9 and differ by 3.4 % and 7.2 % D), so which pose of the family a
    relaxation ends on depends on its path and moves with the last digits (issue 28: 4.2 %
    on Intel, 7 % on AMD). The test polishes each engine's pose with the tight Newton solve
    and asserts that it was already close to that equilibrium, and that the equilibrium's
    energy is the tight solve's.
    """
    m = build_model(load_scene(scene))
    eq = converged_pose(m)
    assert eq.converged and eq.residual.rel <= 1e-4
    assert eq.iterations <= 0.9 * MAX_ITER, eq.iterations
    assert eq.penetration_mm <= 1e-5 * float(m.stent.rest_length.mean())
    d = float(m.stent.rest_circumference) / math.pi
    for engine in ENGINES:
        qs = m.__class__(**{**m.__dict__, "solver": "quasi_static"})
        r = get_engine(engine).run(qs)
        pose = offset_outward(r.stent_xy, _gap(r))
        near = converged_pose(m, start=(pose, r.aorta_xy))
        assert near.converged and near.iterations <= 100, (engine, near.iterations)
        err = float(np.max(np.hypot(*(pose - near.stent_xy).T))) / d
        # Measured: reference 1e-11 D; pymunk (dynamic relaxation to 2e-3, judged on its
        # contact surface) 0.2-0.5 % D on round, triangle and blob.
        assert err <= 0.01, (engine, err)
        assert near.energy_mNmm == pytest.approx(eq.energy_mNmm, rel=1e-6), engine


def test_a_warm_start_changes_only_the_start():
    """``continued``: the start is the given pose; rest shapes, anchors and calcium stay."""
    from dataclasses import replace

    from stent_pymunk.engines.model import continued
    from stent_pymunk.errors import InputError

    model = build_model(_scene(False, k_t=5.0).replace(simulation={"solver": "quasi_static"}))
    s = model.stent.init_xy * 1.1
    a = model.aorta.init_xy * 1.05
    fixed = np.zeros(model.aorta.n, dtype=bool)
    fixed[:3] = True
    warm = continued(replace(model, aorta=replace(model.aorta, fixed=fixed)), s, a)
    np.testing.assert_allclose(warm.stent.init_xy, s, rtol=0, atol=1e-12)
    np.testing.assert_allclose(warm.aorta.init_xy[3:], a[3:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(warm.aorta.init_xy[:3], model.aorta.init_xy[:3], rtol=0, atol=0)
    for ring, base in ((warm.stent, model.stent), (warm.aorta, model.aorta)):
        np.testing.assert_allclose(ring.rest_xy, base.rest_xy, rtol=0, atol=0)
        np.testing.assert_allclose(ring.anchor_xy, base.anchor_xy, rtol=0, atol=0)
    with pytest.raises(InputError, match="aorta pose of shape"):
        continued(model, s, a[:-1])
    with pytest.raises(InputError, match="stent pose of shape .10, 2., not finite"):
        continued(model, s * np.nan, a)
    with pytest.raises(InputError, match="only 'quasi_static'"):
        continued(replace(model, solver="dynamic"), s, a)
