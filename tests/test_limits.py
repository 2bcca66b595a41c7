"""The limits of ``docs/limits.md``: each one refused just above, accepted at or below."""

from __future__ import annotations

import pytest

from stent_pymunk import limits
from stent_pymunk._input import MAX_NESTING, parse_json, parse_toml, unit_hint
from stent_pymunk.cli import main
from stent_pymunk.errors import InputError
from stent_pymunk.geometry import round_section, validate_polygon
from stent_pymunk.scenario import load_scene, scene_from_dict
from stent_pymunk.simulation import check_run


@pytest.mark.parametrize(
    ("section", "field", "ok", "bad"),
    [
        ("aorta", "n_nodes", limits.MAX_RING_NODES, limits.MAX_RING_NODES + 1),
        ("aorta", "circumference_mm", 96.0, limits.MAX_CIRCUMFERENCE_MM * 1.01),
        ("stent", "circumference_mm", 100.0, 1.7e308),
        ("stent", "center_mm", [1.0, 1.0], [limits.MAX_COORD_MM * 2, 0.0]),
        ("params", "k_linear_stent_N_per_m", limits.MAX_CONSTANT, limits.MAX_CONSTANT * 2),
        ("params", "m_particle_aorta_kg", 0.1, limits.MASS_RANGE_KG[0] / 2),
        ("simulation", "dt_s", 1e-3, limits.MIN_DT_S / 2),
        ("simulation", "t_max_s", limits.MAX_TIME_S, 1e308),
        ("simulation", "settle_hold_s", 2.0, limits.MAX_TIME_S * 2),
        ("simulation", "iterations", limits.MAX_ITERATIONS, limits.MAX_ITERATIONS + 1),
        ("aorta", "rigid", True, "false"),
        ("aorta", "resample", False, "true"),
    ],
)
def test_scene_limit(section, field, ok, bad):
    scene_from_dict({section: {field: ok}})
    with pytest.raises(InputError, match=field):
        scene_from_dict({section: {field: bad}})


def test_polygon_limits():
    validate_polygon(round_section(90.0, limits.MAX_POLYGON_NODES), "s")
    with pytest.raises(InputError, match="at most 20000"):
        validate_polygon(round_section(90.0, limits.MAX_POLYGON_NODES + 1), "s")
    with pytest.raises(InputError, match="extent"):
        validate_polygon(round_section(90.0, 8) * 1e-6, "s")
    with pytest.raises(InputError, match="coordinate"):
        validate_polygon(round_section(90.0, 8) + 2e4, "s")


def test_nesting_limit():
    deep = "[" * MAX_NESTING + "]" * MAX_NESTING
    parse_json(deep, "x")
    with pytest.raises(InputError, match="nested deeper"):
        parse_json("[" + deep + "]", "x")
    with pytest.raises(InputError, match="nested deeper"):
        parse_toml("a = " + "[" * 3000 + "]" * 3000, "x")
    with pytest.raises(InputError, match="not a number JSON allows"):
        parse_json("[NaN]", "x")


def test_run_refuses_above_max_steps_with_the_estimate(tmp_path, capsys):
    scene = load_scene("round")
    steps = check_run(scene)
    assert 1_000 < steps < limits.MAX_STEPS
    with pytest.raises(InputError, match="raise it with --max-steps"):
        check_run(scene, max_steps=steps / 2)
    assert main(["run", "round", "--max-steps", "10", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "estimated" in err and "--max-steps" in err
    assert not (tmp_path / "o").exists()  # refused before the output folder is made


@pytest.mark.parametrize(
    ("d", "hint"),
    [
        (0.024, "metres: coordinates x1000?"),
        (2.4, "centimetres: coordinates x10?"),
        (24_000.0, "micrometres: coordinates /1000?"),
        (1e-9, "too small"),
        (500.0, "too large"),
    ],
)
def test_unit_hint(d, hint):
    msg = unit_hint(d, "neck diameter")
    assert msg is not None and hint in msg
    assert unit_hint(24.0, "neck diameter") is None
