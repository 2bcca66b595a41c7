"""Write the generated entries of the bad-input corpus (``tests/corpus/README.md``).

The text entries are tracked files beside this script; the entries that are binary (a
non-UTF-8 byte) or large (a 1e5-point circle, a 5,000-level nested TOML, a mesh in metres)
are written by :func:`make` into a folder, by ``tests/test_corpus.py`` into its temporary
folder, or by hand::

    python tests/corpus/make_corpus.py OUT_FOLDER
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent.parent / "examples"


def _circle(n: int, r: float) -> str:
    rows = ["x_mm,y_mm"]
    for i in range(n):
        t = 2 * math.pi * i / n
        rows.append(f"{r * math.cos(t)!r},{r * math.sin(t)!r}")
    return "\n".join(rows) + "\n"


def make(out: str | Path) -> dict[str, Path]:
    """Write the generated entries into ``out``; return them by name."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}

    def put(name: str, data: bytes) -> None:
        (out / name).write_bytes(data)
        files[name] = out / name

    # Encoding: one Latin-1 byte (0xb5, the micro sign) in otherwise valid files.
    put("nonutf8_points.csv", b"x_mm,y_mm\n0,0\n10,0\n10,10\n0,10 # \xb5m\n")
    put("nonutf8_scene.toml", b'name = "caf\xe9"\n[aorta]\nshape = "round"\n')
    put("nonutf8_catalog.toml", b'schema_version = 1\n# \xff\n[[family]]\nkey = "x"\n')
    put("nonutf8_plan.toml", b'name = "p\xe9"\n')
    put("nonutf8_centerline.csv", b"x_mm,y_mm,z_mm\n0,0,0\n0,0,10 \xb5\n")
    # Unbounded work: a 1e5-point circle (issue 17: criteria never returned).
    put("huge_points.csv", _circle(100_000, 12.0).encode())
    # Parsers: 5,000 levels of nested arrays (issue 17: RecursionError, 3,000 lines).
    nested = ("a = " + "[" * 5000 + "]" * 5000 + "\n").encode()
    put("nested_scene.toml", nested)
    put("nested_plan.toml", nested)
    put("nested_catalog.toml", nested)
    put("nested_points.json", ("[" * 5000 + "]" * 5000).encode())
    # Parsers: garbage XML attributes in a .vtp surface (issue 17: ValueError traceback) and
    # a centerline whose connectivity points past its points (issue 17: IndexError traceback).
    tri = (
        '<?xml version="1.0"?>\n<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">'
        '<PolyData><Piece NumberOfPoints="three" NumberOfPolys="1"><Points>'
        '<DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0'
        "</DataArray></Points><Polys>"
        '<DataArray type="Int32" Name="connectivity" format="ascii">0 1 2</DataArray>'
        '<DataArray type="Int32" Name="offsets" format="ascii">3</DataArray>'
        "</Polys></Piece></PolyData></VTKFile>\n"
    )
    put("garbage_attributes.vtp", tri.encode())
    line = (
        '<?xml version="1.0"?>\n<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">'
        '<PolyData><Piece NumberOfPoints="3" NumberOfLines="1"><Points>'
        '<DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 0 0 10 0 0 20'
        "</DataArray></Points><Lines>"
        '<DataArray type="Int32" Name="connectivity" format="ascii">0 1 7</DataArray>'
        '<DataArray type="Int32" Name="offsets" format="ascii">3</DataArray>'
        "</Lines></Piece></PolyData></VTKFile>\n"
    )
    put("bad_connectivity_centerline.vtp", line.encode())
    _issue28(put)
    # Units: the example mesh and centerline in metres.
    from stent_pymunk.anatomy import read_centerline, read_surface
    from stent_pymunk.anatomy.mesh import SurfaceMesh
    from stent_pymunk.anatomy.mesh_io import write_surface

    mesh = read_surface(EXAMPLES / "aaa_neck45.vtp")
    metres = SurfaceMesh(mesh.points * 1e-3, mesh.triangles, {}, source="metres")
    write_surface(out / "metres_mesh.vtp", metres)
    files["metres_mesh.vtp"] = out / "metres_mesh.vtp"
    cl = read_centerline(EXAMPLES / "aaa_neck45_cl.vtp")
    rows = ["x_mm,y_mm,z_mm"] + [f"{x * 1e-3!r},{y * 1e-3!r},{z * 1e-3!r}" for x, y, z in cl.points]
    put("metres_centerline.csv", ("\n".join(rows) + "\n").encode())
    return files


def _ply(fmt: str, n_vertex: int, n_face: int, body: bytes) -> bytes:
    head = (
        f"ply\nformat {fmt} 1.0\nelement vertex {n_vertex}\nproperty float x\n"
        f"property float y\nproperty float z\nelement face {n_face}\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    return head.encode() + body


def _issue28(put) -> None:
    """The crafted inputs of issue 28's hostile-user pass (its table's defect numbers)."""
    import gzip
    import struct

    # 1: VTK's PLY reader trusts the header's counts and the face indices (exit 139).
    put("crafted_counts.ply", _ply("binary_little_endian", 10**8, 10**8, bytes(64)))
    tri = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0)
    face = struct.pack("<B3i", 3, 0, 1, 99_999_999)
    put("crafted_index.ply", _ply("binary_little_endian", 3, 1, tri + face))
    put("crafted_ascii.ply", _ply("ascii", 3, 5_000_000, b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"))
    put("crafted_count.stl", bytes(80) + struct.pack("<I", 50_000_000) + bytes(100))
    put("crafted_index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 999999\n")
    # 2: a NIfTI declaring 4 GB of float64 voxels in a few hundred bytes of gzip.
    import nibabel
    import numpy as np

    hdr = nibabel.Nifti1Header()
    hdr.set_data_shape((1000, 1000, 500))
    hdr.set_data_dtype(np.float64)
    hdr["vox_offset"] = 352
    put("bomb_label.nii.gz", gzip.compress(hdr.binaryblock + bytes(4) + bytes(1 << 16)))
    # 5, 6: a 200 KB field; Latin-1 bytes in a JSON points file.
    put("big_field.csv", b"x_mm,y_mm\n0," + b"1" * 200_000 + b"\n10,0\n10,10\n")
    put("nonutf8_points.json", b'{"x_mm": [0, 10, 10, 0], "y_mm": [0, 0, 10, 10], "n": "\xe9"}')
    # 8: a centerline of 100,001 points (the limit is 100,000).
    rows = "\n".join(f"0,0,{i * 1e-3:.3f}" for i in range(100_001))
    put("long_centerline.csv", f"x_mm,y_mm,z_mm\n{rows}\n".encode())
    # 12: ANSI escapes in a catalog string.
    text = (HERE.parent.parent / "stent_pymunk" / "data" / "devices.toml").read_text()
    ansi = text.replace('"Endurant II (', '"\\u001b[2J\\u001b[31mEndurant II (', 1)  # TOML escapes
    put("ansi_catalog.toml", ansi.encode())


if __name__ == "__main__":  # pragma: no cover
    for p in make(sys.argv[1] if len(sys.argv) > 1 else HERE / "generated").values():
        print(p)
