"""Slicer markups (.mrk.json) in and out: round trip, frames, units, refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stent_pymunk.anatomy.markups import Markups, read_markups, write_markups
from stent_pymunk.errors import InputError


def _doc(*markups):
    return {"@schema": "x", "markups": list(markups)}


def _write(tmp_path, doc, name="m.mrk.json"):
    p = tmp_path / name
    p.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return p


def test_round_trip_points_curves_planes(tmp_path):
    curve = np.array([[0.0, 0.0, 0.0], [0.5, 1.0, 10.0], [1.0, 3.0, 20.0]])
    mk = Markups(
        points={"lowest renal": (1.5, -2.0, 30.0), "bifurcation": (0.0, 4.0, 140.25)},
        curves={"centerline": curve},
        planes={"proximal": ((1.0, 2.0, 30.0), (0.0, 0.6, 0.8))},
    )
    p = write_markups(tmp_path / "plan.mrk.json", mk)
    doc = json.loads(p.read_text())
    assert {m["coordinateSystem"] for m in doc["markups"]} == {"LPS"}
    assert [m["type"] for m in doc["markups"]] == ["Fiducial", "Curve", "Plane"]
    back = read_markups(p)
    assert back.points == mk.points
    np.testing.assert_allclose(back.curves["centerline"], curve)
    centre, normal = back.planes["proximal"]
    np.testing.assert_allclose(centre, (1.0, 2.0, 30.0))
    np.testing.assert_allclose(normal, (0.0, 0.6, 0.8), atol=1e-12)
    # the plane's frame: its third axis is the normal, its translation the centre
    obj = np.array(doc["markups"][2]["objectToBase"]).reshape(4, 4)
    np.testing.assert_allclose(obj[:3, 2], (0.0, 0.6, 0.8), atol=1e-12)
    np.testing.assert_allclose(obj[:3, :3].T @ obj[:3, :3], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(obj[:3, 3], centre)


def test_ras_and_micrometres_are_converted_to_lps_mm(tmp_path):
    doc = _doc(
        {
            "type": "Fiducial",
            "coordinateSystem": "RAS",
            "coordinateUnits": ["um", "UCUM", "micrometer"],
            "controlPoints": [
                {"label": "lowest renal", "position": [1000.0, -2000.0, 3000.0]},
                {"label": "unplaced", "position": [0, 0, 0], "positionStatus": "undefined"},
            ],
        },
        {"type": "Plane", "coordinateSystem": "RAS", "center": [1, 2, 3], "normal": [0, 0, 2]},
        {"type": "ROI", "controlPoints": []},
    )
    mk = read_markups(_write(tmp_path, doc))
    assert mk.points == {"lowest renal": (-1.0, 2.0, 3.0)}
    assert mk.planes["Plane-2"] == ((-1.0, -2.0, 3.0), (-0.0, -0.0, 1.0))


@pytest.mark.parametrize(
    ("doc", "needle"),
    [
        ("{not json", "cannot be read as markups JSON"),
        ({"markups": 3}, "no 'markups' list"),
        (_doc({"type": "Fiducial", "controlPoints": [{"position": [1, "2", 3]}]}), "position"),
        (_doc({"type": "Fiducial", "controlPoints": [{"position": [1, 2]}]}), "three finite"),
        (_doc({"type": "Curve", "coordinateSystem": "XYZ", "controlPoints": []}), "LPS, RAS"),
        (_doc({"type": "Curve", "coordinateUnits": "in", "controlPoints": []}), "mm, um"),
        (_doc({"type": "Curve", "controlPoints": [{"position": [0, 0, 0]}]}), "2 control"),
        (_doc({"type": "Plane", "center": [0, 0, 0], "normal": [0, 0, 0]}), "is zero"),
        (_doc({"type": "Plane", "normal": [0, 0, 1]}), "needs a center"),
    ],
)
def test_bad_markups_are_one_line_errors(tmp_path, doc, needle):
    with pytest.raises(InputError, match=needle) as err:
        read_markups(_write(tmp_path, doc))
    assert "\n" not in str(err.value)


def test_non_utf8_file_is_an_input_error(tmp_path):
    p = tmp_path / "latin.mrk.json"
    p.write_bytes(b'{"markups": [{"name": "\xe9"}]}')
    with pytest.raises(InputError, match="cannot be read"):
        read_markups(p)
