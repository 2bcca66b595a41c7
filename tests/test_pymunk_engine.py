"""The pymunk engine (project issue 3): closed-form checks, contact, time step, determinism.

Every test states its tolerance and why. The engines-agree comparison over all built-in
scenes is in ``test_engines_agree.py``.
"""

import math
import re
from pathlib import Path

import numpy as np
import pymunk
import pytest

from stent_pymunk import geometry as geo
from stent_pymunk.engines import adapter
from stent_pymunk.engines.base import get_engine
from stent_pymunk.engines.model import build_model
from stent_pymunk.engines.pymunk_engine import PymunkEngine
from stent_pymunk.engines.reference import ParticleSystem, ReferenceEngine
from stent_pymunk.errors import InputError, SimulationUnstable
from stent_pymunk.scenario import load_scene, scene_from_dict

PACKAGE = Path(__file__).resolve().parent.parent / "stent_pymunk"


def _damped(t, x0, k, c, mu):
    """Free response of ``mu x'' + c x' + k x = 0`` from ``x(0) = x0``, ``x'(0) = 0``."""
    w0 = math.sqrt(k / mu)
    z = c / (2 * math.sqrt(k * mu))
    wd = w0 * math.sqrt(1 - z * z)
    return x0 * np.exp(-z * w0 * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))


@pytest.mark.parametrize("two_bodies", [False, True])
def test_spring_damper_matches_analytic_oscillation(two_bodies):
    # Table 5.1-like stent values in engine units: k = 0.06 mN/mm, c = 0.01 kg/s, m = 0.1 kg.
    # Tolerance 0.5 % of x0 over 4 periods: symplectic Euler has a phase error of order
    # (omega dt)^2 per radian (omega dt <= 0.0055 here); the exponential damper is exact.
    k, c, m, L0, x0 = 0.06, 0.01, 0.1, 10.0, 2.0
    space = pymunk.Space()
    a = pymunk.Body(m, math.inf)
    a.position = (0.0, 0.0)
    if two_bodies:
        b = pymunk.Body(m, math.inf)
        b.position = (L0 + x0, 0.0)
        space.add(a, b, pymunk.DampedSpring(a, b, (0, 0), (0, 0), L0, k, c))
        mu = m / 2
    else:
        a.position = (L0 + x0, 0.0)
        s = pymunk.DampedSpring(a, space.static_body, (0, 0), (0, 0), L0, k, c)
        space.add(a, s)
        b, mu = None, m
    w0 = math.sqrt(k / mu)
    dt = 0.005
    n = int(4 * 2 * math.pi / w0 / dt)
    xs = []
    for _ in range(n):
        space.step(dt)
        d = a.position.x if b is None else b.position.x - a.position.x
        xs.append(d - L0)
    t = dt * np.arange(1, n + 1)
    err = np.max(np.abs(np.array(xs) - _damped(t, x0, k, c, mu)))
    assert err < 0.005 * x0, err


def _scene(**over):
    d = {"name": "t", "aorta": {}, "stent": {}, "simulation": {}}
    for k, v in over.items():
        d[k].update(v)
    return scene_from_dict(d)


@pytest.mark.parametrize("rigid", [True, False])
def test_free_ring_settles_to_regular_polygon(rigid):
    # A 100 mm stent in a 1000 mm aorta never touches it. Tolerance 0.5 % (issue 3,
    # conftest TOL): circumference and every edge within 0.5 % of the rest values, and the
    # turning angles within 0.5 % of 2 pi / N (a regular polygon).
    scene = _scene(
        aorta={"circumference_mm": 1000.0, "n_nodes": 40, "rigid": rigid},
        stent={"circumference_mm": 100.0, "n_nodes": 10},
        simulation={"t_max_s": 60.0},
    )
    model = build_model(scene)
    run = PymunkEngine().run(model)
    assert run.status == "settled"
    L = geo.edge_lengths(run.stent_xy)
    rest = model.stent.rest_length
    assert abs(L.sum() / rest.sum() - 1) < 0.005
    assert np.max(np.abs(L / rest - 1)) < 0.005
    turn = geo.turning_angles(run.stent_xy)
    assert np.max(np.abs(turn / (2 * math.pi / 10) - 1)) < 0.005
    assert np.all(run.contact_force_mN == 0)
    if rigid:
        assert np.array_equal(run.aorta_xy, model.aorta.init_xy)


@pytest.fixture(scope="module")
def round_runs():
    model = build_model(load_scene("round"))
    return model, PymunkEngine().run(model), ReferenceEngine().run(model)


def test_round_equilibrium_inside_and_equal_to_reference(round_runs):
    model, run, ref = round_runs
    assert run.status == "settled"
    # No node on the wrong side: exact (no tolerance), since the segments keep the two
    # centrelines r_stent + r_wall - slop > 0 apart.
    assert np.all(geo.points_inside(run.stent_xy, run.aorta_xy))
    assert not np.any(geo.points_inside(run.aorta_xy, run.stent_xy))
    # Mean stent radius equal to the reference's within 2 % of the rest diameter (issue 3).
    diameter = model.stent.rest_circumference / math.pi

    def mean_radius(xy):
        return float(np.mean(np.hypot(*(xy - xy.mean(0)).T)))

    assert abs(mean_radius(run.stent_xy) - mean_radius(ref.stent_xy)) < 0.02 * diameter


def test_round_contact_force_balances_the_stent(round_runs):
    # At rest the wall takes the stent's net internal (edge + angular) force. The read-out
    # sums magnitudes of several slightly non-parallel contacts per node, so it can only
    # be above the magnitude of their sum: 0 to +10 % (measured +5.7 %).
    model, run, _ = round_runs
    f_int = ParticleSystem([model.stent]).forces(run.stent_xy, np.zeros_like(run.stent_xy))
    total = float(np.hypot(*f_int.T).sum())
    f = run.contact_force_mN
    assert f.shape == (model.aorta.n,)
    assert np.all(f >= 0)
    assert total <= f.sum() <= 1.10 * total


def test_runs_are_bit_identical():
    model = build_model(_scene(simulation={"t_max_s": 8.0, "record_every_s": 2.0}))
    a, b = PymunkEngine().run(model), PymunkEngine().run(model)
    assert a.steps == b.steps
    assert np.array_equal(a.stent_xy, b.stent_xy)
    assert np.array_equal(a.aorta_xy, b.aorta_xy)
    assert np.array_equal(a.contact_force_mN, b.contact_force_mN)
    assert len(a.frames) == len(b.frames) >= 5  # t = 0, 2, 4, 6, 8 s (+ the last step)
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(a.frames, b.frames, strict=True))


def test_dt_above_the_stability_bound_is_refused_or_detected():
    model = build_model(load_scene("round"))
    limit = adapter.dt_stable(model)
    assert 0 < limit < math.inf
    with pytest.raises(InputError, match=r"dt_s = .*above the pymunk engine's stability bound"):
        PymunkEngine(dt_s=1.5 * limit).run(model)
    with pytest.raises(SimulationUnstable, match="pymunk engine"):
        PymunkEngine(dt_s=1.5 * limit, stability_check="force").run(model)
    # A model whose own dt (forced past eq. 4.8) is above the pymunk bound is refused too.
    model.dt = 1.5 * limit
    with pytest.raises(InputError, match="stability bound"):
        PymunkEngine().run(model)


def test_stability_bound_formula():
    # omega_max of a uniform ring: (4 k_e + k_t)/m + 16 k_b / (m L^2 + 4 I), I = m L^2,
    # checked against the numbers by hand to 1e-12.
    model = build_model(load_scene("round"))
    s = model.stent
    L = min(geo.edge_lengths(s.init_xy).min(), s.rest_length.min())
    m, ke, kb = s.mass[0], s.k_edge[0], s.k_ang[0]
    w2 = 4 * ke / m + 16 * kb / (m * L**2 + 4 * m * s.rest_length[0] ** 2)
    assert adapter.omega_max(s) == pytest.approx(np.full(s.n, math.sqrt(w2)), rel=1e-12)
    choice = adapter.choose_dt(model, "balanced")
    assert choice.dt == pytest.approx(
        0.5 * min(choice.dt_stable, choice.dt_damping, choice.dt_contact)
    )
    with pytest.raises(InputError, match="quality = 'best'"):
        adapter.choose_dt(model, "best")


def test_rotary_rest_angles_on_the_bodies_branch():
    # The closing pair (n-1, 0) is 2 pi off the naive -rest_turn; on the right branch the
    # initial (scaled) pose has zero angular strain everywhere.
    model = build_model(load_scene("triangle"))
    ang = adapter.body_angles(model.stent.init_xy)
    rel = np.roll(ang, 1) - ang
    np.testing.assert_allclose(rel, adapter.rotary_rest_angles(model.stent), atol=1e-9)


def test_get_engine_returns_pymunk():
    assert get_engine("pymunk").name == "pymunk"


def test_only_the_pymunk_engine_imports_pymunk():
    pattern = re.compile(r"^\s*(import pymunk|from pymunk)", re.MULTILINE)
    hits = sorted(
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if pattern.search(p.read_text(encoding="utf-8"))
    )
    assert hits == ["engines/pymunk_engine.py"]
