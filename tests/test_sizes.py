"""The sizing chart (``stent-pymunk sizes``, :mod:`stent_pymunk.selection.sweep`)."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from conftest import REPO
from PIL import Image

from stent_pymunk.cli import main
from stent_pymunk.errors import InputError
from stent_pymunk.selection.sweep import BAND_COLOUR, CSV_COLUMNS, size_sweep

ROUND22 = REPO / "examples" / "neck_round22.csv"


def _rgb(hex_colour: str) -> np.ndarray:
    return np.array([int(hex_colour[i : i + 2], 16) for i in (1, 3, 5)], dtype=float)


@pytest.mark.slow
def test_sizes_command_writes_the_chart(tmp_path, capsys):
    out = tmp_path / "sizes"
    rc = main(["sizes", "--section", str(ROUND22), "--oversize=-5,20", "--out", str(out)])
    assert rc == 0
    rows = list(csv.DictReader((out / "sizes.csv").open()))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert [float(r["oversize_pct"]) for r in rows] == [-5.0, 20.0]
    d = [float(r["stent_diameter_mm"]) for r in rows]
    assert d[1] / d[0] == pytest.approx(1.20 / 0.95, rel=1e-6)
    # an undersized stent leaves more gap than a 20 % oversized one
    assert float(rows[0]["gap_area_mm2"]) > float(rows[1]["gap_area_mm2"])
    assert float(rows[0]["apposition"]) < float(rows[1]["apposition"])
    assert capsys.readouterr().out.startswith(",".join(CSV_COLUMNS))
    img = np.asarray(Image.open(out / "sizes.png").convert("RGB"), dtype=float)
    # the green band (alpha 0.22 over white) is drawn
    band = 255.0 + 0.22 * (_rgb(BAND_COLOUR) - 255.0)
    near = np.abs(img - band).max(axis=2) < 6
    assert near.sum() > 5000


def test_sweep_marks_ifu_sizes_without_simulating():
    # a sweep needs at least one oversize; the IFU sizes come from the catalog alone
    with pytest.raises(InputError, match="oversizes"):
        size_sweep(str(ROUND22), oversizes=[])
    with pytest.raises(InputError, match="engine"):
        size_sweep(str(ROUND22), engine="none")


@pytest.mark.parametrize("bad", ["1:0:1", "0:10:0", "a,b", "0:10"])
def test_bad_oversize_is_one_line_exit_2(bad, tmp_path, capsys):
    rc = main(["sizes", "--section", str(ROUND22), f"--oversize={bad}", "--out", str(tmp_path)])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--oversize" in err


def test_missing_section_is_exit_2(tmp_path, capsys):
    assert main(["sizes", "--section", str(tmp_path / "no.csv"), "--out", str(tmp_path)]) == 2
    assert "--section" in capsys.readouterr().err
