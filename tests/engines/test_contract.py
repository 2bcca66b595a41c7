"""The engine contract, written once and run for every engine of ``ENGINES``.

Each case drives the engine through its stepping interface (``start``, ``step``,
``state``, ``finish``) or its ``run`` loop, and checks a closed form or an invariant that
any correct engine of the report's chapter 4 model must meet. Engine-specific tests (the
reference engine's collision responses, the pymunk construction) stay in their own files.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stent_pymunk import geometry as geo
from stent_pymunk.engines import DEFAULT_ENGINE, ENGINES, get_engine
from stent_pymunk.engines.model import Model, Ring, build_model
from stent_pymunk.errors import InputError, SimulationUnstable
from stent_pymunk.scenario import load_scene, scene_from_dict

#: Every engine; the reference engine's multi-second runs are in the slow tier.
ALL = pytest.mark.parametrize("engine", ENGINES)
HEAVY = pytest.mark.parametrize(
    "engine",
    [pytest.param(e, marks=[pytest.mark.slow] if e == "reference" else []) for e in ENGINES],
)


def _ring(name, init_xy, rest_xy, *, m, k=0.0, b=0.0, ka=0.0, ba=0.0, kt=0.0, bt=0.0, rigid=False):
    n = len(init_xy)
    full = np.full
    return Ring(
        name=name,
        init_xy=np.asarray(init_xy, dtype=float),
        rest_xy=np.asarray(rest_xy, dtype=float),
        mass=full(n, m),
        rest_length=geo.edge_lengths(rest_xy),
        k_edge=full(n, k),
        b_edge=full(n, b),
        rest_turn=geo.turning_angles(rest_xy),
        k_ang=full(n, ka),
        b_ang=full(n, ba),
        k_tissue=full(n, kt),
        b_tissue=full(n, bt),
        anchor_xy=np.asarray(rest_xy, dtype=float),
        rigid=rigid,
    )


def _model(stent, aorta, **sim):
    kw = dict(
        restitution=0.5,
        response="rigid",
        t_max=10.0,
        settle_speed=0.0,
        settle_hold=1.0,
        record_every=None,
        iterations=10,
    )
    kw.update(sim)
    return Model(stent=stent, aorta=aorta, **kw)


def _damped(t, k, b, m, x0):
    """Free response of ``m x'' + b x' + k x = 0`` from ``x(0) = x0``, ``x'(0) = 0``."""
    w0 = math.sqrt(k / m)
    zeta = b / (2 * math.sqrt(k * m))
    wd = w0 * math.sqrt(1 - zeta**2)
    return x0 * np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta * w0 / wd * np.sin(wd * t))


def _oscillator(k, b, m, x0, dt, T):
    """Three particles on tissue springs (no edges, no bending), displaced by ``x0`` in x,
    inside a far rigid round wall: three independent damped oscillators."""
    rest = np.array([[-5.0, -5.0], [5.0, -5.0], [-5.0, 5.0]])
    stent = _ring("osc", rest + [x0, 0.0], rest, m=m, kt=k, bt=b)
    wall = geo.round_section(400.0, 40)
    aorta = _ring("wall", wall, wall, m=m, rigid=True)
    return _model(stent, aorta, t_max=T, dt_user=dt)


@ALL
def test_registry_names_every_engine(engine):
    assert get_engine(engine).name == engine
    assert DEFAULT_ENGINE in ENGINES
    with pytest.raises(InputError, match="engine = 'nope'"):
        get_engine("nope")


@HEAVY
def test_damped_oscillator_through_the_engine_converges_with_first_order(engine):
    # Table 5.1-like values (k = 0.2 N/m, b = 0.05 Ns/m, m = 0.1 kg), underdamped, 2.5 s.
    # Both engines integrate first order in dt (reference: eq. 4.6-4.7, forward-Euler
    # velocity; pymunk: symplectic Euler with an exponential damper), so the fitted order
    # of the largest error over the run is 1 (0.8-1.2), and the finest step is within
    # 0.2 % of x0. pymunk's tissue springs are two long springs (arm 100 circumferences),
    # exact to O(x0 / arm) ~ 1e-4 relative: below the errors fitted here.
    k, b, m, x0, T = 0.2, 0.05, 0.1, 2.0, 2.5
    dts = [4e-3, 2e-3, 1e-3]
    errors = []
    for dt in dts:
        run = get_engine(engine).start(_oscillator(k, b, m, x0, dt, T))
        xs, ts = [], []
        while not run.step(1):
            s = run.state()
            xs.append(s.stent_xy[0, 0] + 5.0)
            ts.append(s.t_s)
        errors.append(np.max(np.abs(np.array(xs) - _damped(np.array(ts), k, b, m, x0))))
    order = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert errors[-1] < 2e-3 * x0, errors
    assert 0.8 < order < 1.2, (errors, order)


@HEAVY
def test_free_ring_reexpands_to_its_rest_polygon(engine):
    # A 100 mm stent in a 400 mm rigid wall never touches it: it must settle to its rest
    # polygon, every edge and turning angle within 0.5 % (conftest TOL).
    d = {
        "aorta": {"shape": "round", "circumference_mm": 400.0, "n_nodes": 40, "rigid": True},
        "stent": {"circumference_mm": 100.0, "n_nodes": 10},
        "simulation": {"quality": "fast", "t_max_s": 80.0},
    }
    m = build_model(scene_from_dict(d))
    r = get_engine(engine).run(m)
    assert r.status == "settled"
    L = geo.edge_lengths(r.stent_xy)
    assert np.max(np.abs(L / m.stent.rest_length - 1)) < 0.005
    assert np.max(np.abs(geo.turning_angles(r.stent_xy) / (2 * math.pi / 10) - 1)) < 0.005
    assert np.all(r.contact_force_mN == 0)
    np.testing.assert_array_equal(r.aorta_xy, m.aorta.init_xy)


@HEAVY
def test_round_equilibrium_matches_the_closed_form(engine):
    # A 100 mm, 10-node stent in a rigid round wall of 90 mm (120 nodes). At equilibrium the
    # stent is the regular 10-gon whose nodes touch the wall: radius R_w (minus the pymunk
    # contact thickness r_s + r_w) up to the wall polygon's sagitta, edge L = 2 r sin(pi/N),
    # hoop push T = k (L0 - L), and the wall carries N 2 T sin(pi/N) in all (report 3.1).
    # Non-rigid response (4.4.3): the node rests on the bar, so the reference engine's
    # impulse read-out is the force (under the rigid response the bounces add 13-50 %).
    d = {
        "aorta": {"shape": "round", "circumference_mm": 90.0, "n_nodes": 120, "rigid": True},
        "stent": {"circumference_mm": 100.0, "n_nodes": 10},
        "simulation": {"quality": "balanced", "t_max_s": 120.0, "collision_response": "nonrigid"},
    }
    m = build_model(scene_from_dict(d))
    r = get_engine(engine).run(m)
    assert r.status == "settled"
    n = m.stent.n
    R_w = 90.0 / (2 * math.pi)
    diag = r.diagnostics.to_dict()
    offset = diag.get("segment_radius_stent_mm", 0.0) + diag.get("segment_radius_aorta_mm", 0.0)
    radius = np.hypot(*(r.stent_xy - r.stent_xy.mean(axis=0)).T)
    r_closed = R_w - offset
    assert np.max(np.abs(radius / r_closed - 1)) < 2e-3, radius / r_closed
    L = 2 * r_closed * math.sin(math.pi / n)
    T = float(m.stent.k_edge[0]) * (float(m.stent.rest_length[0]) - L)
    total = n * 2 * T * math.sin(math.pi / n)
    assert r.contact_force_mN.sum() == pytest.approx(total, rel=0.01)


@ALL
def test_a_time_step_above_the_engines_bound_is_refused_or_forced(engine):
    # Above the engine's own bound a user step is refused (InputError naming dt_s); forced,
    # the run is flagged, and far above it (10x) the blow-up is caught, never returned.
    eng = get_engine(engine)
    base = build_model(load_scene("round"))
    bound = eng.start(base).finish().diagnostics.dt_bound_s
    assert 0 < bound < math.inf
    with pytest.raises(InputError, match=r"dt_s = .*above .*stability bound"):
        eng.start(dataclasses.replace(base, dt_user=1.5 * bound))
    flagged = eng.start(dataclasses.replace(base, dt_user=1.5 * bound, stability_check="force"))
    assert any("forced" in f for f in flagged.finish().flags)
    forced = dataclasses.replace(base, dt_user=10.0 * bound, stability_check="force")
    run = eng.start(forced)
    with pytest.raises(SimulationUnstable, match=f"{engine} engine"):
        while not run.step(500):
            pass


@ALL
def test_runs_are_deterministic_in_any_chunking(engine):
    # Same model, same numbers: twice through run(), and once stepped in random chunks.
    scene = scene_from_dict(
        {
            "aorta": {"shape": "blob", "circumference_mm": 96.0, "n_nodes": 40},
            "stent": {"circumference_mm": 100.0, "n_nodes": 10},
            "simulation": {"quality": "fast", "t_max_s": 3.0, "record_every_s": 1.0},
        }
    )
    m = build_model(scene)
    eng = get_engine(engine)
    a, b = eng.run(m), eng.run(m)
    run = eng.start(m)
    rng = np.random.default_rng(1)
    while not run.step(int(rng.integers(1, 200))):  # ~8 chunks of the reference's 764 steps
        assert run.state().stent_xy.shape == (10, 2)
    c = run.finish()
    for x in (b, c):
        assert (x.status, x.steps) == (a.status, a.steps)
        np.testing.assert_array_equal(x.stent_xy, a.stent_xy)
        np.testing.assert_array_equal(x.aorta_xy, a.aorta_xy)
        np.testing.assert_array_equal(x.contact_force_mN, a.contact_force_mN)
        assert x.diagnostics.energy_final_mNmm == a.diagnostics.energy_final_mNmm
        assert len(x.frames) == len(a.frames) >= 4
        assert all(np.array_equal(p[0], q[0]) for p, q in zip(x.frames, a.frames, strict=True))


@HEAVY
@pytest.mark.parametrize("scene", ["blob", "asymmetric"])
def test_no_node_on_the_wrong_side_and_energy_never_grows(engine, scene):
    # Checked every 25 steps along the whole run: every stent node inside the wall, no wall
    # node inside the stent (exact, no tolerance), and the total energy never above its
    # initial value (the model has no energy source); at the end it is below 5 % of it.
    d = load_scene(scene).to_dict()
    d["simulation"].update(quality="fast", t_max_s=40.0)
    run = get_engine(engine).start(build_model(scene_from_dict(d)))
    e0 = run.state().energy_mNmm
    energies = []
    while not run.step(25):
        s = run.state()
        assert np.all(geo.points_inside(s.stent_xy, s.aorta_xy)), s.t_s
        assert not np.any(geo.points_inside(s.aorta_xy, s.stent_xy)), s.t_s
        energies.append(s.energy_mNmm)
    assert max(energies) <= e0 * (1 + 1e-9)
    assert run.finish().diagnostics.energy_final_mNmm < 0.05 * e0
