import math
import tomllib
from pathlib import Path

import pytest

from stent_pymunk.engines import get_engine
from stent_pymunk.engines.model import build_model
from stent_pymunk.errors import InputError
from stent_pymunk.params import ModelParams, StentSpec, range_flags
from stent_pymunk.scenario import BUILTIN_SCENES, load_scene, scene_from_dict, scene_to_toml

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"k_linear_stent_N_per_m": -0.1}, "k_linear_stent_N_per_m = -0.1: must be >= 0"),
        ({"b_angular_aorta_mNmm_s_per_rad": math.nan}, "must be finite"),
        ({"k_angular_stent_mNmm_per_rad": math.inf}, "must be finite"),
        ({"m_particle_stent_kg": 0.0}, "m_particle_stent_kg = 0.0: must be > 0"),
        ({"restitution": 1.5}, r"must be in \[0, 1\]"),
        ({"tissue": "medium"}, "tissue = 'medium'"),
        ({"k_linear_aorta_N_per_m": "stiff"}, "must be a number"),
    ],
)
def test_meaningless_params_are_errors(kw, match):
    with pytest.raises(InputError, match=match):
        ModelParams(**kw)


def test_out_of_range_is_allowed_but_flagged():
    p = ModelParams(k_linear_stent_N_per_m=0.5)
    flags = range_flags(p)
    assert any("k_linear_stent_N_per_m = 0.5 is outside" in f for f in flags)
    assert range_flags(ModelParams()) == []


def test_stent_spec_rejects_two_nodes_and_bad_crimp():
    with pytest.raises(InputError, match="n_nodes = 2: at least 3"):
        StentSpec(n_nodes=2)
    with pytest.raises(InputError, match="crimped stent must be smaller"):
        StentSpec(circumference_mm=10.0, crimped_diameter_mm=6.0)


def test_loader_reports_every_problem_at_once():
    bad = {
        "aorta": {"n_nodes": 2, "colour": "red"},
        "params": {"k_linear_stent_N_per_m": -1},
        "simulation": {"engine": "bullet"},
        "extra": 1,
    }
    with pytest.raises(InputError) as info:
        scene_from_dict(bad)
    msg = str(info.value)
    for part in ("'extra'", "'colour'", "n_nodes = 2", "k_linear_stent_N_per_m = -1", "bullet"):
        assert part in msg
    assert "\n" not in msg


@pytest.mark.parametrize("name", sorted(BUILTIN_SCENES))
def test_builtin_scene_files_match_builtins(name):
    from_file = load_scene(SCENARIOS / f"{name}.toml")
    builtin = load_scene(name)
    assert from_file.to_dict() == builtin.to_dict()


@pytest.mark.parametrize("name", sorted(BUILTIN_SCENES))
def test_toml_roundtrip(name):
    s = load_scene(name)
    assert scene_from_dict(tomllib.loads(scene_to_toml(s))).to_dict() == s.to_dict()


def test_blob_scene_has_the_reports_values():
    s = load_scene("blob")
    assert s.aorta.circumference_mm == 96.0 and s.stent.circumference_mm == 100.0
    assert s.stent.n_nodes == 10 and s.aorta.n_nodes >= 20


def test_mesh_scaling_keeps_ring_properties():
    """Per-spring constants scale so that EA, EI, mass and tissue support stay fixed."""
    base = load_scene("round")
    props = []
    for n in (10, 20, 40, 80):
        s = scene_from_dict({**base.to_dict(), "stent": {**base.stent.to_dict(), "n_nodes": n}})
        st = build_model(s).stent
        L0 = st.rest_length.mean()
        props.append((st.k_edge[0] * L0, st.k_ang[0] * L0, st.mass.sum()))
    ea, ei, m = zip(*props, strict=True)
    # EA = k L0 and EI = k_ang L0 tend to constants (L0 of an inscribed polygon -> C/N).
    assert max(ea) / min(ea) < 1.02 and max(ei) / min(ei) < 1.02
    assert m == pytest.approx([m[0]] * 4)


def test_stent_outside_aorta_is_refused():
    d = load_scene("round").to_dict()
    d["stent"]["center_mm"] = [40.0, 0.0]
    with pytest.raises(InputError, match="stent: placed outside the aorta"):
        build_model(scene_from_dict(d))


def test_dt_above_bound_is_refused_before_the_run():
    d = load_scene("round").to_dict()
    d["simulation"].update(dt_s=0.5, engine="reference")
    with pytest.raises(InputError, match=r"eq\. \(4\.8\)"):
        get_engine("reference").start(build_model(scene_from_dict(d)))


def test_scene_from_section_in_memory_and_replace():
    import numpy as np

    from stent_pymunk.params import AortaSpec, Scene

    t = np.linspace(0.0, 2.0 * np.pi, 50, endpoint=False)
    xy = np.c_[11.0 * np.cos(t) + 5.0, 9.0 * np.sin(t) - 2.0]
    s = Scene.from_section(xy, stent_diameter_mm=24.0, simulation={"quality": "fast"})
    assert s.aorta.shape == "points" and s.aorta.points_file is None
    assert len(s.aorta.points_mm) == 50 and s.simulation.quality == "fast"
    assert s.stent.circumference_mm == pytest.approx(24.0 * math.pi)
    assert s.stent.center_mm == pytest.approx((5.0, -2.0), abs=1e-9)
    m = build_model(s)  # no file anywhere
    assert m.aorta.init_xy.shape == (40, 2)
    s2 = s.replace(stent={"circumference_mm": 70.0}, name="x")
    assert s2.stent.circumference_mm == 70.0 and s2.stent.n_nodes == s.stent.n_nodes
    assert s2.name == "x" and s2.aorta == s.aorta
    back = scene_from_dict(s.to_dict())  # points_mm round-trips through the dict form
    assert back.aorta.points_mm == s.aorta.points_mm
    with pytest.raises(InputError, match="unknown field"):
        s.replace(colour="red")
    with pytest.raises(InputError, match="stent has no field"):
        s.replace(stent={"diameter": 3})
    with pytest.raises(InputError, match="points_mm: 2 points"):
        AortaSpec(shape="points", points_mm=[(0, 0), (1, 1)])
    with pytest.raises(InputError, match="not both"):
        AortaSpec(shape="points", points_mm=xy, points_file="a.csv")
    with pytest.raises(InputError, match="stent_diameter_mm"):
        Scene.from_section(xy, stent_diameter_mm=-1.0)
