"""Calcium and thrombus from a label map (issue 25 item 3, issue 29 item 2): named segments,
the wall tissue of the cut sections, the lights it fills and the seal-zone runs it reaches.

The generated neck (``anatomy.synthetic.tissue_neck``): a 28 mm wall with a calcified plaque
3 mm high over 60-120 degrees and a thrombus crescent up to 4 mm thick over 210-330 degrees,
0.5 mm voxels, written as a layered ``.seg.nrrd`` (calcium in a second layer) and a
multi-label ``.nii.gz``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from stent_pymunk.anatomy.label_map import read_segments, surface_from_label
from stent_pymunk.anatomy.landing import zone_tissue
from stent_pymunk.anatomy.mesh_io import Centerline, read_surface
from stent_pymunk.anatomy.sections import section_at, section_tissue, tissue_extent_deg
from stent_pymunk.anatomy.synthetic import CRESCENT, NODULE, TISSUE_LABELS, tissue_neck
from stent_pymunk.cli import main
from stent_pymunk.errors import InputError
from stent_pymunk.params import AortaSpec
from stent_pymunk.sizing.inputs import PatientAnatomy
from stent_pymunk.sizing.lights import calcification_light, thrombus_light

#: Two voxels of the generated map, mm / degrees at its ~12 mm lumen radius.
TWO_VOX_MM = 1.0
TWO_VOX_DEG = 5.0
NAMES = ("lumen", "thrombus", "calcium")


def write_tissue_neck(folder, voxel_mm: float = 0.5) -> dict:
    """:func:`tissue_neck` as a layered Slicer ``.seg.nrrd`` and a ``.nii.gz``; their paths.

    The ``.seg.nrrd`` holds two layers [Slicer-seg]: lumen (1) and thrombus (2) in layer 0,
    calcium in layer 1 with label value 1, so a reader must follow ``SegmentN_Layer``.
    """
    import nibabel
    import nrrd

    lm = tissue_neck(voxel_mm)
    lab = TISSUE_LABELS
    folder = Path(folder)
    seg, nii = folder / "tissue_neck.seg.nrrd", folder / "tissue_neck.nii.gz"
    d = lm.data
    layers = np.stack([np.where(d == lab["calcium"], 0, d), (d == lab["calcium"])]).astype(np.uint8)
    header: dict = {
        "space": "left-posterior-superior",
        "space directions": np.vstack([np.full(3, np.nan), lm.affine[:3, :3].T]),
        "space origin": lm.affine[:3, 3],
        "kinds": ["list", "domain", "domain", "domain"],
    }
    where = {"lumen": (0, 1), "thrombus": (0, 2), "calcium": (1, 1)}
    for i, (name, (layer, value)) in enumerate(where.items()):
        header |= {f"Segment{i}_Name": name, f"Segment{i}_Layer": layer}
        header[f"Segment{i}_LabelValue"] = value
    nrrd.write(str(seg), layers, header)
    ras = np.diag([-1.0, -1.0, 1.0, 1.0]) @ lm.affine
    nibabel.save(nibabel.Nifti1Image(d, ras), str(nii))
    return {"seg.nrrd": seg, "nii.gz": nii}


@pytest.fixture(scope="module")
def neck(tmp_path_factory):
    files = write_tissue_neck(tmp_path_factory.mktemp("neck"))
    lumen, thrombus, calcium = read_segments(files["seg.nrrd"], NAMES)
    cl = Centerline(np.column_stack([np.zeros(21), np.zeros(21), np.linspace(0.0, 20.0, 21)]))
    return files, surface_from_label(lumen), cl, thrombus, calcium


def _world_deg(sec) -> np.ndarray:
    w = sec.points_world_mm
    return np.degrees(np.arctan2(w[:, 1], w[:, 0])) % 360.0


def test_named_segments_equal_the_label_values(neck):
    files = neck[0]
    by_name = read_segments(files["seg.nrrd"], NAMES)
    by_value = read_segments(files["nii.gz"], [TISSUE_LABELS[k] for k in NAMES])
    for a, b in zip(by_name, by_value, strict=True):
        assert a.data.any() and np.array_equal(a.data, b.data)  # calcium: layer 1, value 1
        np.testing.assert_allclose(a.affine, b.affine, atol=1e-6)
    assert not np.any(by_name[0].data & by_name[2].data)  # lumen (layer 0, value 1) is not it
    m1, m2 = read_surface(files["seg.nrrd"], label="lumen"), read_surface(files["nii.gz"], label=1)
    np.testing.assert_allclose(m1.points, m2.points, atol=1e-4)


def test_an_absent_segment_is_refused_with_the_files_list(neck):
    files = neck[0]
    with pytest.raises(InputError, match=r"segment 'wall': not in .*'lumen' \(layer 0, label 1\)"):
        read_segments(files["seg.nrrd"], ["wall"])
    with pytest.raises(InputError, match=r"label = 5: not in .*'calcium' \(layer 1, label 1\)"):
        read_segments(files["seg.nrrd"], [5])
    with pytest.raises(InputError, match=r"segment 'lumen': not in .*labels present: \[1, 2, 3\]"):
        read_segments(files["nii.gz"], ["lumen"])


def test_section_tissue_finds_the_nodule_and_the_crescent(neck):
    _, mesh, cl, thrombus, calcium = neck
    sec = section_at(mesh, cl, 10.0)
    st = section_tissue(sec, thrombus, calcium)
    ang, lab = _world_deg(sec), np.array(st.labels)
    centre, half, _ = NODULE
    cal = ang[lab == "calcium"]
    assert abs(cal.min() - (centre - half)) < TWO_VOX_DEG
    assert abs(cal.max() - (centre + half)) < TWO_VOX_DEG
    centre, half, thick = CRESCENT
    on = lab == "thrombus"
    assert ang[on].min() > centre - half - TWO_VOX_DEG
    assert ang[on].max() < centre + half + TWO_VOX_DEG
    expected = thick * np.cos(np.radians(90.0 * (ang[on] - centre) / half))
    assert np.abs(st.thickness_mm[on] - expected).max() < TWO_VOX_MM
    assert np.all(st.thickness_mm[~on] == 0.0)
    calcium = tissue_extent_deg(st.polygon_mm, st.labels, "calcium")
    assert calcium == pytest.approx(2 * NODULE[1], abs=2 * TWO_VOX_DEG)
    # the scene's wall: the lumen moved out by the layer; a per-point thickness the engines read
    poly, fields = st.scene_wall(560.0)
    r_out = np.hypot(*sec.plane.to_world(poly)[on][:, :2].T)
    assert np.abs(r_out - 14.0).max() < TWO_VOX_MM
    spec = AortaSpec(shape="points", points_mm=poly, **fields)
    assert spec.thrombus_thickness_mm == tuple(st.thickness_mm)
    assert st.scene_wall(None)[1] == {"tissue": ["wall" if t == "thrombus" else t for t in lab]}


def test_the_engine_puts_the_measured_layer_back_on_the_lumen(neck):
    from stent_pymunk.engines.model import build_model
    from stent_pymunk.geometry.polygon import nearest_on_ring
    from stent_pymunk.params import Scene

    _, mesh, cl, thrombus, calcium = neck
    sec = section_at(mesh, cl, 10.0)
    poly, fields = section_tissue(sec, thrombus, calcium).scene_wall(560.0)
    ring = build_model(Scene.from_section(poly, stent_diameter_mm=28.0, aorta=fields)).aorta
    lab = np.array(ring.tissue)
    assert {"calcium", "thrombus"} <= set(lab) and ring.fixed is not None
    assert np.array_equal(ring.fixed, lab == "calcium")
    on = lab == "thrombus"
    thick = np.hypot(*(ring.behind_xy - ring.init_xy).T)
    assert thick[on].max() == pytest.approx(CRESCENT[2], abs=TWO_VOX_MM)  # measured, no crescent
    assert np.all(thick[~on] == 0.0)
    # the layer's luminal side lies on the label map's lumen (resampled to 40 wall nodes)
    assert nearest_on_ring(ring.init_xy[on], sec.polygon_mm)[0].max() < TWO_VOX_MM


def test_a_per_point_thickness_is_checked():
    xy = np.c_[np.cos(np.arange(6)), np.sin(np.arange(6))] * 12.0
    lab = ["thrombus", "wall"] * 3
    with pytest.raises(InputError, match="must be > 0 on every thrombus point"):
        AortaSpec(shape="points", points_mm=xy, tissue=lab, thrombus_thickness_mm=[0.0] * 6)
    with pytest.raises(InputError, match="a list needs tissue labels and one number"):
        AortaSpec(shape="points", points_mm=xy, tissue=lab, thrombus_thickness_mm=[1.0] * 5)


def test_the_lights_are_filled_from_the_label_map(neck):
    files, mesh, cl, *_ = neck
    kinds = {"thrombus": "thrombus", "calcium": "calcium"}
    record, fields, _ = zone_tissue(files["seg.nrrd"], kinds, mesh, cl, 2.0, 6.0)
    assert [s["s_mm"] for s in record["slices"]] == [2.0, 4.0, 6.0]
    anat = PatientAnatomy(**fields)
    assert thrombus_light(PatientAnatomy()).colour == "grey"
    light = thrombus_light(anat)  # about 111 of the 120 degrees: the thin ends are < 1 voxel
    assert light.colour == "amber" and 100.0 < anat.thrombus_pct * 3.6 < 125.0
    light = calcification_light(anat)
    assert light.colour == "green" and light.reason.startswith("6")  # 60 deg and a vertex
    assert "deg of the lumen: minimal (< 90 deg)" in light.reason
    assert calcification_light(PatientAnatomy(calcium_deg=200.0)).colour == "red"
    assert calcification_light(PatientAnatomy(calcium_deg=0.0)).reason.endswith(": none")
    assert (
        calcification_light(PatientAnatomy(calcium_deg=30.0, calcification="partial")).colour
        == "amber"
    )


@pytest.mark.slow
def test_select_label_map_fills_the_lights_and_refuses_bad_segments(neck, tmp_path, capsys):
    files = neck[0]
    csv = tmp_path / "cl.csv"
    np.savetxt(csv, neck[2].points, delimiter=",", header="x_mm,y_mm,z_mm", comments="")
    argv = ["select", "--label-map", str(files["nii.gz"]), "--centerline", str(csv)]
    argv += ["--proximal", "2", "--segment", "1", "--thrombus-segment", "2"]
    argv += ["--calcium-segment", "3", "--engine", "none", "--out", str(tmp_path / "o")]
    assert main([*argv, "--no-picture", "--format", "json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    lights = {k: v for k, v in rows[0].items() if k in ("thrombus", "calcification")}
    assert set(lights) == {"thrombus", "calcification"}, rows[0].keys()
    assert "not assessed" not in json.dumps(lights)
    cmd = ["centerline", str(files["seg.nrrd"]), "--segment", "Lumen", "--out"]
    assert main([*cmd, str(tmp_path / "c.vtp")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "its segments: 'lumen'" in err
    no_lumen = [a for a in argv if a not in ("--segment", "1")]
    assert main([*no_lumen, "--no-picture"]) == 2
    assert "need --segment (the lumen)" in capsys.readouterr().err


def _gap_deg(run) -> np.ndarray:
    """World angles (deg) of the gap bins of every slice (the plane's e1 is +x, e2 +y here)."""
    from stent_pymunk.selection.seal_zone import ANGLE_GAP

    states = np.array([s.angle_state for s in run.slices])
    return ((np.flatnonzero((states == ANGLE_GAP).any(axis=0)) + 0.5) * 360.0 / run.n_bins) % 360


@pytest.mark.slow
def test_seal_zone_holds_the_nodule_rigid(neck):
    """The rigid nodule leaves gutters beside it at the IFU size too; plain wall seals there.

    D_area of the lumen is 25.7 mm: 26 mm is undersized (1 %), 30 mm the IFU size (+16 %).
    The 10-node stent's chords cannot follow the wall down both flanks of a nodule that does
    not give way, so a gutter stays next to it at both sizes (docs/tissue.md); the same lumen
    as plain wall is pushed out and seals at 30 mm.
    """
    from stent_pymunk.selection.seal_zone import seal_zone_run

    _, mesh, cl, thrombus, calcium = neck

    def tissue(sec):
        return section_tissue(sec, thrombus, calcium).scene_wall(None)

    kw = dict(length_mm=2.0, step_mm=2.0, engine="pymunk", ep_kpa=313.0)
    lo, hi = NODULE[0] - NODULE[1] - 30.0, NODULE[0] + NODULE[1] + 30.0
    for d in (26.0, 30.0):
        run = seal_zone_run(mesh, cl, 8.0, d, tissue=tissue, **kw)
        gaps = _gap_deg(run)
        assert run.seal_length_mm == 0.0
        assert np.any((gaps > lo) & (gaps < NODULE[0] - 10.0)), gaps  # beside the nodule
        assert np.any((gaps > NODULE[0] + 10.0) & (gaps < hi)), gaps
    plain = seal_zone_run(mesh, cl, 8.0, 30.0, **kw)
    assert all(s.sealed for s in plain.slices) and len(_gap_deg(plain)) == 0


@pytest.mark.slow
def test_centerline_of_a_named_segment(neck, tmp_path, capsys):
    from stent_pymunk.anatomy import read_centerline
    from stent_pymunk.centerline import vmtk_available

    if not vmtk_available():
        pytest.skip("vmtk not installed")
    out = tmp_path / "cl.vtp"
    assert (
        main(["centerline", str(neck[0]["seg.nrrd"]), "--segment", "lumen", "--out", str(out)]) == 0
    )
    pts = read_centerline(out).points
    assert sorted([pts[0, 2], pts[-1, 2]]) == pytest.approx([0.0, 20.0], abs=1.0)
    # inside the lumen (radius ~11-12 mm): the centres of its inscribed spheres lie up to
    # about 3.3 mm off the wall's axis, the nodule and crescent being on opposite sides
    assert np.hypot(pts[:, 0], pts[:, 1]).max() < 5.0
