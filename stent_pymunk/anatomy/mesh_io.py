"""Readers (and small writers) for 3D anatomy: surfaces, centerlines and section point files.

Everything here is plain numpy + :mod:`zlib` + :mod:`base64` + :mod:`xml.etree`; no VTK.

Formats
-------
VTK XML PolyData (``.vtp``)
    ``format="ascii"``, ``format="binary"`` (inline base64, with or without
    ``compressor="vtkZLibDataCompressor"``, ``header_type="UInt32"`` or ``"UInt64"``) and
    ``<AppendedData>`` with ``encoding="raw"`` or ``"base64"``. Points, ``Polys`` and ``Lines``
    (``connectivity`` + ``offsets``), point and cell data arrays. ``byte_order`` little or big.
STL
    Binary and ASCII, triangles only. Duplicate vertices are merged exactly (same coordinates).
Centerline CSV
    Header ``x_mm,y_mm,z_mm`` and optionally ``radius_mm``; ``#`` starts a comment line.
Section points CSV
    Header ``x_mm,y_mm``: one closed cross-section polygon, in plane coordinates.

Other formats (``.vtk`` legacy, ``.obj``, ``.ply``, ...) are read through ``meshio`` if it is
installed (optional dependency, imported only when needed).

All coordinates are millimetres, in the file's own (world) frame.
"""

from __future__ import annotations

import base64
import csv
import re
import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from stent_pymunk.errors import InputError

__all__ = [
    "SurfaceMesh",
    "Centerline",
    "PolyData",
    "read_vtp",
    "write_vtp",
    "read_stl",
    "write_stl",
    "read_surface",
    "read_centerline",
    "read_centerline_csv",
    "read_section_points",
]

_VTK_DTYPES = {
    "Int8": "i1",
    "UInt8": "u1",
    "Int16": "i2",
    "UInt16": "u2",
    "Int32": "i4",
    "UInt32": "u4",
    "Int64": "i8",
    "UInt64": "u8",
    "Float32": "f4",
    "Float64": "f8",
}
_NUMPY_TO_VTK = {np.dtype(v).newbyteorder("<").str[1:]: k for k, v in _VTK_DTYPES.items()}

#: Name of the centerline radius array written by vmtk.
VMTK_RADIUS_ARRAY = "MaximumInscribedSphereRadius"
#: Name of the centerline in-plane reference normals written by vmtk.
VMTK_NORMALS_ARRAY = "ParallelTransportNormals"


# --------------------------------------------------------------------------------------------
# records
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SurfaceMesh:
    """A triangle surface.

    Attributes
    ----------
    points : numpy.ndarray
        (n_points, 3) float array, mm, world frame.
    triangles : numpy.ndarray
        (n_triangles, 3) int array of indices into ``points``.
    point_data : Mapping[str, numpy.ndarray]
        Per-point arrays, each of first dimension ``n_points``.
    source : str
        Where the mesh came from (a path or a generator description).
    """

    points: np.ndarray
    triangles: np.ndarray
    point_data: Mapping[str, np.ndarray] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        # copies: the record freezes its arrays and must not freeze the caller's
        pts = np.array(self.points, dtype=float, order="C")
        tri = np.array(self.triangles, dtype=np.int64, order="C")
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InputError(f"points.shape = {pts.shape}: must be (n_points, 3)")
        if tri.ndim != 2 or tri.shape[1] != 3:
            raise InputError(f"triangles.shape = {tri.shape}: must be (n_triangles, 3)")
        if tri.size and (tri.min() < 0 or tri.max() >= len(pts)):
            raise InputError(
                f"triangles index range [{tri.min()}, {tri.max()}]: must lie in [0, {len(pts) - 1}]"
            )
        if not np.all(np.isfinite(pts)):
            raise InputError("points: contain NaN or inf; all coordinates must be finite")
        pts.setflags(write=False)
        tri.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "triangles", tri)
        object.__setattr__(self, "point_data", dict(self.point_data))

    @property
    def n_triangles(self) -> int:
        """Number of triangles."""
        return int(len(self.triangles))


@dataclass(frozen=True, eq=False)
class Centerline:
    """An ordered polyline through a vessel.

    Attributes
    ----------
    points : numpy.ndarray
        (n, 3) float array, mm, world frame, ordered from the start (arc length 0).
        Consecutive duplicate points are removed on construction.
    radius_mm : numpy.ndarray or None
        (n,) maximum inscribed sphere radius per point, mm, if known.
    normals : numpy.ndarray or None
        (n, 3) reference normals (vmtk ``ParallelTransportNormals``), if known. They fix the
        in-plane frame of sections (see :func:`stent_pymunk.anatomy.sections.plane_at`).
    point_data : Mapping[str, numpy.ndarray]
        Every per-point array read from the file (after duplicate removal).
    source : str
        Where the centerline came from.
    """

    points: np.ndarray
    radius_mm: np.ndarray | None = None
    normals: np.ndarray | None = None
    point_data: Mapping[str, np.ndarray] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise InputError(f"centerline points.shape = {pts.shape}: must be (n, 3)")
        if not np.all(np.isfinite(pts)):
            raise InputError("centerline points: contain NaN or inf; must be finite")
        keep = np.ones(len(pts), dtype=bool)
        if len(pts) > 1:
            keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0.0
        pts = np.ascontiguousarray(pts[keep])
        if len(pts) < 2:
            raise InputError(
                f"centerline has {len(pts)} distinct point(s): needs at least 2 distinct points"
            )
        n_in = len(keep)

        def _filter(a: np.ndarray | None, name: str) -> np.ndarray | None:
            if a is None:
                return None
            a = np.asarray(a, dtype=float)
            if len(a) != n_in:
                raise InputError(f"centerline {name} has {len(a)} rows: must have {n_in}")
            a = np.ascontiguousarray(a[keep])
            a.setflags(write=False)
            return a

        radius = _filter(self.radius_mm, "radius_mm")
        normals = _filter(self.normals, "normals")
        if normals is not None and normals.shape[1:] != (3,):
            raise InputError(f"centerline normals.shape = {normals.shape}: must be (n, 3)")
        pdata = {}
        for k, v in dict(self.point_data).items():
            v = np.asarray(v)
            pdata[k] = v[keep] if len(v) == n_in else v
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "radius_mm", radius)
        object.__setattr__(self, "normals", normals)
        object.__setattr__(self, "point_data", pdata)

    @property
    def arc_length_mm(self) -> np.ndarray:
        """(n,) cumulative chord length from the first point, mm."""
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def length_mm(self) -> float:
        """Total polyline length, mm."""
        return float(self.arc_length_mm[-1])

    def radius_at(self, s_mm: float) -> float | None:
        """Maximum inscribed sphere radius interpolated at arc length ``s_mm``, or None."""
        if self.radius_mm is None:
            return None
        return float(np.interp(s_mm, self.arc_length_mm, self.radius_mm))


@dataclass(frozen=True, eq=False)
class PolyData:
    """The content of one VTK XML PolyData piece.

    Attributes
    ----------
    points : numpy.ndarray
        (n_points, 3) float array.
    polys : tuple of numpy.ndarray
        One int array of point ids per polygon cell.
    lines : tuple of numpy.ndarray
        One int array of point ids per polyline cell, in cell order.
    point_data, cell_data : Mapping[str, numpy.ndarray]
        Arrays by name; multi-component arrays have shape (n, n_components).
    """

    points: np.ndarray
    polys: tuple[np.ndarray, ...] = ()
    lines: tuple[np.ndarray, ...] = ()
    point_data: Mapping[str, np.ndarray] = field(default_factory=dict)
    cell_data: Mapping[str, np.ndarray] = field(default_factory=dict)


# --------------------------------------------------------------------------------------------
# VTK XML PolyData
# --------------------------------------------------------------------------------------------


def _b64_len(n_bytes: int) -> int:
    """Number of base64 characters that encode ``n_bytes`` bytes (with padding)."""
    return 4 * ((n_bytes + 2) // 3)


class _VtpDecoder:
    """Decode DataArray payloads of one VTK XML file (inline or appended)."""

    def __init__(self, root: ElementTree.Element, appended: bytes | None, enc: str, path: str):
        self.path = path
        bo = root.get("byte_order", "LittleEndian")
        if bo not in ("LittleEndian", "BigEndian"):
            raise InputError(f"{path}: byte_order = {bo!r}: must be LittleEndian or BigEndian")
        self.endian = "<" if bo == "LittleEndian" else ">"
        ht = root.get("header_type", "UInt32")
        if ht not in ("UInt32", "UInt64"):
            raise InputError(f"{path}: header_type = {ht!r}: must be UInt32 or UInt64")
        self.header = np.dtype(self.endian + _VTK_DTYPES[ht])
        comp = root.get("compressor")
        if comp not in (None, "", "vtkZLibDataCompressor"):
            raise InputError(
                f"{path}: compressor = {comp!r}: only vtkZLibDataCompressor (or none) is supported"
            )
        self.compressed = bool(comp)
        self.appended = appended
        self.appended_encoding = enc

    def _payload(self, raw: bytes) -> bytes:
        """Return the uncompressed data bytes from header+data bytes ``raw``."""
        hs = self.header.itemsize
        if not self.compressed:
            n = int(np.frombuffer(raw[:hs], self.header)[0])
            return raw[hs : hs + n]
        nb = int(np.frombuffer(raw[:hs], self.header)[0])
        head = np.frombuffer(raw[: hs * (3 + nb)], self.header)
        sizes = head[3:].astype(np.int64)
        pos = hs * (3 + nb)
        out = []
        for sz in sizes:
            out.append(zlib.decompress(raw[pos : pos + sz]))
            pos += int(sz)
        return b"".join(out)

    def _inline_binary(self, text: str) -> bytes:
        s = "".join(text.split())
        hs = self.header.itemsize
        if not self.compressed:
            # VTK may encode header and data as one base64 stream or as two; a '=' before the
            # end can only be the padding of a separately encoded header.
            hl = _b64_len(hs)
            if "=" in s.rstrip("="):
                n = int(np.frombuffer(base64.b64decode(s[:hl])[:hs], self.header)[0])
                return base64.b64decode(s[hl:])[:n]
            return self._payload(base64.b64decode(s))
        # compressed: the header (nblocks, blocksize, lastsize, sizes...) is always its own chunk
        nb = int(np.frombuffer(base64.b64decode(s[: _b64_len(hs)])[:hs], self.header)[0])
        hl = _b64_len(hs * (3 + nb))
        head = base64.b64decode(s[:hl])[: hs * (3 + nb)]
        return self._payload(head + base64.b64decode(s[hl:]))

    def _appended(self, offset: int) -> bytes:
        assert self.appended is not None
        hs = self.header.itemsize
        buf = self.appended
        if self.appended_encoding == "raw":
            return self._payload(buf[offset:])
        s = buf[offset:].decode("ascii")
        if not self.compressed:
            hl = _b64_len(hs)
            n = int(np.frombuffer(base64.b64decode(s[:hl])[:hs], self.header)[0])
            if s[hl - 1] == "=":  # header padded: encoded as its own chunk
                return base64.b64decode(s[hl : hl + _b64_len(n)])[:n]
            return base64.b64decode(s[: _b64_len(hs + n)])[hs : hs + n]
        # compressed: the header is always its own chunk
        nb = int(np.frombuffer(base64.b64decode(s[: _b64_len(hs)])[:hs], self.header)[0])
        hl = _b64_len(hs * (3 + nb))
        head = base64.b64decode(s[:hl])[: hs * (3 + nb)]
        total = int(np.frombuffer(head, self.header)[3:].astype(np.int64).sum())
        return self._payload(head + base64.b64decode(s[hl : hl + _b64_len(total)])[:total])

    def array(self, el: ElementTree.Element) -> np.ndarray:
        """Decode one ``<DataArray>`` to a numpy array of shape (n,) or (n, n_components)."""
        name = el.get("Name", "?")
        vtype = el.get("type")
        if vtype not in _VTK_DTYPES:
            raise InputError(
                f"{self.path}: DataArray {name!r} type = {vtype!r}: must be one of "
                f"{', '.join(_VTK_DTYPES)}"
            )
        dt = np.dtype(self.endian + _VTK_DTYPES[vtype])
        fmt = el.get("format", "ascii")
        try:
            if fmt == "ascii":
                a = np.array((el.text or "").split(), dtype=float).astype(dt.newbyteorder("="))
            elif fmt == "binary":
                a = np.frombuffer(self._inline_binary(el.text or ""), dt)
            elif fmt == "appended":
                if self.appended is None:
                    raise InputError(f"{self.path}: DataArray {name!r} is appended but no data")
                a = np.frombuffer(self._appended(int(el.get("offset", "0"))), dt)
            else:
                raise InputError(
                    f"{self.path}: DataArray {name!r} format = {fmt!r}: "
                    "must be ascii, binary or appended"
                )
        except (ValueError, zlib.error, struct.error, IndexError, UnicodeDecodeError) as exc:
            raise InputError(
                f"{self.path}: DataArray {name!r} ({fmt}) cannot be decoded: {exc}"
            ) from None
        a = a.astype(dt.newbyteorder("="), copy=False)
        nc = int(el.get("NumberOfComponents", "1"))
        if nc > 1:
            if a.size % nc:
                raise InputError(
                    f"{self.path}: DataArray {name!r} has {a.size} values: "
                    f"not a multiple of NumberOfComponents = {nc}"
                )
            a = a.reshape(-1, nc)
        return a


def _split_appended(raw: bytes) -> tuple[bytes, bytes | None, str]:
    """Cut an ``<AppendedData>`` block (possibly raw binary, not XML) out of the file bytes."""
    i = raw.find(b"<AppendedData")
    if i < 0:
        return raw, None, ""
    j = raw.find(b">", i)
    tag = raw[i : j + 1].decode("ascii", "replace")
    m = re.search(r'encoding\s*=\s*"(\w+)"', tag)
    enc = m.group(1) if m else "raw"
    us = raw.find(b"_", j)
    end = raw.rfind(b"</AppendedData>")
    data = raw[us + 1 : end if end > us else len(raw)]
    if enc == "base64":
        data = b"".join(data.split())
    # a raw block is followed by a newline and indentation before the closing tag; offsets
    # count from just after '_', so those trailing bytes are never read.
    # VTK writes <AppendedData> after </PolyData>, so closing the root is enough
    xml = raw[:i] + b"</VTKFile>"
    return xml, data, enc


def _cells(dec: _VtpDecoder, el: ElementTree.Element | None) -> tuple[np.ndarray, ...]:
    if el is None:
        return ()
    arrays = {a.get("Name"): a for a in el.findall("DataArray")}
    if "connectivity" not in arrays or "offsets" not in arrays:
        return ()
    conn = dec.array(arrays["connectivity"]).astype(np.int64)
    offs = dec.array(arrays["offsets"]).astype(np.int64)
    if offs.size == 0:
        return ()
    starts = np.concatenate([[0], offs[:-1]])
    if offs[-1] != conn.size or np.any(offs < starts):
        raise InputError(
            f"{dec.path}: {el.tag} offsets end at {offs[-1]}: must be non-decreasing and end at "
            f"the connectivity length {conn.size}"
        )
    return tuple(conn[a:b] for a, b in zip(starts, offs, strict=True))


def read_vtp(path: str | Path) -> PolyData:
    """Read a VTK XML PolyData file (first piece).

    Parameters
    ----------
    path : str or Path
        A ``.vtp`` file, ascii, inline binary (optionally zlib compressed) or appended.

    Returns
    -------
    PolyData
        Points, polygon and line cells, point and cell data.

    Raises
    ------
    InputError
        If the file is missing, is not PolyData, or an array cannot be decoded.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise InputError(f"path = {str(p)!r}: cannot be read ({exc.strerror})") from None
    xml, appended, enc = _split_appended(raw)
    try:
        root = ElementTree.fromstring(xml)
    except ElementTree.ParseError as exc:
        raise InputError(f"{p}: not a valid VTK XML file ({exc})") from None
    if root.tag != "VTKFile" or root.get("type") != "PolyData":
        raise InputError(
            f"{p}: VTKFile type = {root.get('type')!r}: must be 'PolyData' (a .vtp file)"
        )
    dec = _VtpDecoder(root, appended, enc, str(p))
    piece = root.find("PolyData/Piece")
    if piece is None:
        raise InputError(f"{p}: no <PolyData><Piece> element")
    pts_el = piece.find("Points/DataArray")
    if pts_el is None:
        raise InputError(f"{p}: no <Points> DataArray")
    pts = dec.array(pts_el).astype(float).reshape(-1, 3)
    npts = int(piece.get("NumberOfPoints", len(pts)))
    if npts != len(pts):
        raise InputError(f"{p}: NumberOfPoints = {npts} but the Points array has {len(pts)}")

    def _data(tag: str) -> dict[str, np.ndarray]:
        el = piece.find(tag)
        if el is None:
            return {}
        return {
            a.get("Name", f"array{i}"): dec.array(a)
            for i, a in enumerate(el)
            if a.tag == "DataArray"
        }

    return PolyData(
        points=pts,
        polys=_cells(dec, piece.find("Polys")),
        lines=_cells(dec, piece.find("Lines")),
        point_data=_data("PointData"),
        cell_data=_data("CellData"),
    )


def write_vtp(
    path: str | Path,
    points: np.ndarray,
    *,
    polys: np.ndarray | None = None,
    lines: list[np.ndarray] | None = None,
    point_data: Mapping[str, np.ndarray] | None = None,
    data_format: str = "binary",
    compress: bool = True,
    header_type: str = "UInt32",
    block_size: int = 32768,
) -> Path:
    """Write a VTK XML PolyData file (used by the tests and to export sections).

    Parameters
    ----------
    path : str or Path
        Output file.
    points : numpy.ndarray
        (n, 3) float array.
    polys : numpy.ndarray, optional
        (m, k) int array of polygon cells (e.g. triangles).
    lines : list of numpy.ndarray, optional
        Polyline cells (point id arrays).
    point_data : Mapping[str, numpy.ndarray], optional
        Per-point arrays (n,) or (n, c).
    data_format : {"binary", "ascii"}
        Inline base64 binary or ascii.
    compress : bool
        zlib-compress binary arrays (``vtkZLibDataCompressor``).
    header_type : {"UInt32", "UInt64"}
        Binary header integer type.
    block_size : int
        Uncompressed block size for compression, bytes.

    Returns
    -------
    Path
        The written path.
    """
    if data_format not in ("binary", "ascii"):
        raise InputError(f"data_format = {data_format!r}: must be 'binary' or 'ascii'")
    if header_type not in ("UInt32", "UInt64"):
        raise InputError(f"header_type = {header_type!r}: must be 'UInt32' or 'UInt64'")
    hdt = np.dtype("<" + _VTK_DTYPES[header_type])
    compress = compress and data_format == "binary"

    def enc(a: np.ndarray) -> str:
        a = np.ascontiguousarray(a)
        if data_format == "ascii":
            return " ".join(
                repr(float(x)) if a.dtype.kind == "f" else str(int(x)) for x in a.ravel()
            )
        data = a.astype(a.dtype.newbyteorder("<")).tobytes()
        if not compress:
            return base64.b64encode(np.array([len(data)], hdt).tobytes() + data).decode()
        blocks = [data[i : i + block_size] for i in range(0, len(data), block_size)] or [b""]
        comp = [zlib.compress(b) for b in blocks]
        head = [len(blocks), block_size, len(blocks[-1])] + [len(c) for c in comp]
        return (
            base64.b64encode(np.array(head, hdt).tobytes()).decode()
            + base64.b64encode(b"".join(comp)).decode()
        )

    def da(name: str, a: np.ndarray) -> str:
        a = np.asarray(a)
        vt = _NUMPY_TO_VTK[a.dtype.newbyteorder("<").str[1:]]
        nc = a.shape[1] if a.ndim == 2 else 1
        return (
            f'<DataArray type="{vt}" Name="{name}" NumberOfComponents="{nc}" '
            f'format="{data_format}">{enc(a)}</DataArray>\n'
        )

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out = ['<?xml version="1.0"?>\n']
    comp_attr = ' compressor="vtkZLibDataCompressor"' if compress else ""
    out.append(
        f'<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" '
        f'header_type="{header_type}"{comp_attr}>\n<PolyData>\n'
    )
    npolys = 0 if polys is None else len(polys)
    nlines = 0 if lines is None else len(lines)
    out.append(
        f'<Piece NumberOfPoints="{len(pts)}" NumberOfLines="{nlines}" '
        f'NumberOfPolys="{npolys}">\n<PointData>\n'
    )
    for k, v in (point_data or {}).items():
        out.append(da(k, np.asarray(v)))
    out.append("</PointData>\n<Points>\n" + da("Points", pts) + "</Points>\n")
    if lines:
        conn = np.concatenate([np.asarray(c, np.int64) for c in lines])
        offs = np.cumsum([len(c) for c in lines]).astype(np.int64)
        out.append("<Lines>\n" + da("connectivity", conn) + da("offsets", offs) + "</Lines>\n")
    if polys is not None and len(polys):
        pl = np.asarray(polys, np.int64)
        offs = np.arange(1, len(pl) + 1, dtype=np.int64) * pl.shape[1]
        out.append(
            "<Polys>\n" + da("connectivity", pl.ravel()) + da("offsets", offs) + "</Polys>\n"
        )
    out.append("</Piece>\n</PolyData>\n</VTKFile>\n")
    p = Path(path)
    p.write_text("".join(out), encoding="ascii")
    return p


# --------------------------------------------------------------------------------------------
# STL
# --------------------------------------------------------------------------------------------


def _merge_vertices(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge exactly equal corner coordinates; (3m, 3) -> points, (m, 3) triangles."""
    pts, inv = np.unique(corners, axis=0, return_inverse=True)
    return pts, inv.reshape(-1, 3)


def read_stl(path: str | Path) -> SurfaceMesh:
    """Read a binary or ASCII STL file.

    Parameters
    ----------
    path : str or Path
        The STL file. Binary is detected by its size (84 + 50 bytes per facet).

    Returns
    -------
    SurfaceMesh
        Triangles with exactly coincident corners merged into shared points.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise InputError(f"path = {str(p)!r}: cannot be read ({exc.strerror})") from None
    if len(raw) >= 84:
        n = struct.unpack("<I", raw[80:84])[0]
        if len(raw) == 84 + 50 * n:
            rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
            facets = np.frombuffer(raw, rec, count=n, offset=84)
            corners = facets["v"].reshape(-1, 3).astype(float)
            pts, tri = _merge_vertices(corners)
            return SurfaceMesh(pts, tri, source=str(p))
    text = raw.decode("ascii", "replace")
    if not text.lstrip().lower().startswith("solid"):
        raise InputError(f"{p}: not an STL file (neither binary size nor 'solid' header)")
    vals = re.findall(r"vertex\s+(\S+)\s+(\S+)\s+(\S+)", text)
    if not vals or len(vals) % 3:
        raise InputError(f"{p}: ASCII STL has {len(vals)} vertices: must be a multiple of 3 > 0")
    try:
        corners = np.array(vals, dtype=float)
    except ValueError as exc:
        raise InputError(f"{p}: ASCII STL vertex is not a number ({exc})") from None
    pts, tri = _merge_vertices(corners)
    return SurfaceMesh(pts, tri, source=str(p))


def write_stl(path: str | Path, mesh: SurfaceMesh, *, binary: bool = True) -> Path:
    """Write a surface as binary or ASCII STL (normals from the corner order)."""
    v = mesh.points[mesh.triangles]
    nrm = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    ln = np.linalg.norm(nrm, axis=1, keepdims=True)
    nrm = np.divide(nrm, ln, out=np.zeros_like(nrm), where=ln > 0)
    p = Path(path)
    if binary:
        rec = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
        arr = np.zeros(len(v), rec)
        arr["n"] = nrm
        arr["v"] = v
        p.write_bytes(b"stent_pymunk".ljust(80, b" ") + struct.pack("<I", len(v)) + arr.tobytes())
    else:
        lines = ["solid stent_pymunk"]
        for n_, tri in zip(nrm, v, strict=True):
            lines.append(f"facet normal {n_[0]:.9g} {n_[1]:.9g} {n_[2]:.9g}\nouter loop")
            lines += [f"vertex {c[0]:.9g} {c[1]:.9g} {c[2]:.9g}" for c in tri]
            lines.append("endloop\nendfacet")
        lines.append("endsolid stent_pymunk\n")
        p.write_text("\n".join(lines), encoding="ascii")
    return p


# --------------------------------------------------------------------------------------------
# surfaces and centerlines
# --------------------------------------------------------------------------------------------


def _triangulate(polys: tuple[np.ndarray, ...]) -> np.ndarray:
    """Fan-triangulate polygon cells; cells with fewer than 3 points are dropped."""
    if not polys:
        return np.zeros((0, 3), np.int64)
    sizes = np.array([len(c) for c in polys])
    if np.all(sizes == 3):
        return np.stack(polys)
    tris = []
    for c in polys:
        for k in range(1, len(c) - 1):
            tris.append((c[0], c[k], c[k + 1]))
    return np.array(tris, np.int64).reshape(-1, 3)


def read_surface(path: str | Path) -> SurfaceMesh:
    """Read a triangle surface from ``.vtp`` or ``.stl`` (others through optional meshio).

    Parameters
    ----------
    path : str or Path
        The surface file, coordinates in mm.

    Returns
    -------
    SurfaceMesh
        Polygons with more than 3 corners are fan-triangulated.

    Raises
    ------
    InputError
        If the file cannot be read, has no triangles, or the format needs meshio and it is
        not installed.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".vtp":
        pd = read_vtp(p)
        tri = _triangulate(pd.polys)
        mesh = SurfaceMesh(pd.points, tri, point_data=pd.point_data, source=str(p))
    elif ext == ".stl":
        mesh = read_stl(p)
    else:
        try:
            import meshio  # optional dependency
        except ImportError:
            raise InputError(
                f"path = {str(p)!r}: format {ext!r} is not built in (allowed: .vtp, .stl); "
                "install the optional package meshio to read it"
            ) from None
        try:
            m = meshio.read(p)
        except Exception as exc:  # meshio raises many types
            raise InputError(f"{p}: meshio cannot read it ({exc})") from None
        tri = np.concatenate(
            [c.data for c in m.cells if c.type == "triangle"] or [np.zeros((0, 3), int)]
        )
        mesh = SurfaceMesh(m.points[:, :3], tri, source=str(p))
    if mesh.n_triangles == 0:
        raise InputError(f"{p}: contains no triangles: a surface mesh is required")
    return mesh


def read_centerline(path: str | Path, *, cell: int = 0, reverse: bool = False) -> Centerline:
    """Read a centerline from a ``.vtp`` polyline or a ``.csv`` of points.

    Parameters
    ----------
    path : str or Path
        ``.vtp`` (one or more line cells; vmtk arrays ``MaximumInscribedSphereRadius`` and
        ``ParallelTransportNormals`` are used when present) or ``.csv`` (see
        :func:`read_centerline_csv`).
    cell : int
        Which line cell of a ``.vtp`` to use. Points follow the cell's connectivity order,
        which is the vmtk ``Abscissas`` order, not the point id order.
    reverse : bool
        Reverse the direction (arc length 0 at the other end).

    Returns
    -------
    Centerline
        The ordered polyline.
    """
    p = Path(path)
    if p.suffix.lower() == ".csv":
        cl = read_centerline_csv(p)
        if not reverse:
            return cl
        return Centerline(
            cl.points[::-1], None if cl.radius_mm is None else cl.radius_mm[::-1], source=cl.source
        )
    pd = read_vtp(p)
    if not pd.lines:
        raise InputError(f"{p}: has no line cells: a centerline .vtp needs a polyline")
    if not 0 <= cell < len(pd.lines):
        raise InputError(f"cell = {cell}: must be in [0, {len(pd.lines) - 1}] for {p}")
    ids = pd.lines[cell]
    if reverse:
        ids = ids[::-1]
    npts = len(pd.points)
    pdata = {k: np.asarray(v)[ids] for k, v in pd.point_data.items() if len(v) == npts}
    radius = pdata.get(VMTK_RADIUS_ARRAY)
    normals = pdata.get(VMTK_NORMALS_ARRAY)
    if normals is not None and normals.shape[1:] != (3,):
        normals = None
    return Centerline(pd.points[ids], radius, normals, pdata, source=str(p))


def _read_csv_columns(path: Path, required: tuple[str, ...], optional: tuple[str, ...]):
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise InputError(f"path = {str(path)!r}: cannot be read ({exc.strerror})") from None
    rows = [
        r
        for r in csv.reader(
            ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")
        )
    ]
    if not rows:
        raise InputError(f"{path}: empty; needs a header {','.join(required)}")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(
            f"{path}: header = {','.join(header)!r}: missing column(s) {', '.join(missing)}; "
            f"required {','.join(required)}, optional {','.join(optional) or 'none'}"
        )
    cols = {}
    for name in required + optional:
        if name not in header:
            continue
        j = header.index(name)
        vals = []
        for i, r in enumerate(rows[1:], start=2):
            try:
                vals.append(float(r[j]))
            except (ValueError, IndexError):
                raise InputError(
                    f"{path}: line {i} column {name} = {r[j] if j < len(r) else ''!r}: "
                    "must be a number"
                ) from None
        a = np.array(vals, dtype=float)
        if not np.all(np.isfinite(a)):
            raise InputError(f"{path}: column {name} contains NaN or inf: must be finite")
        cols[name] = a
    return cols


def read_centerline_csv(path: str | Path) -> Centerline:
    """Read a centerline CSV with header ``x_mm,y_mm,z_mm`` and optional ``radius_mm``.

    Rows are the points in order (arc length 0 at the first row).
    """
    p = Path(path)
    cols = _read_csv_columns(p, ("x_mm", "y_mm", "z_mm"), ("radius_mm",))
    pts = np.column_stack([cols["x_mm"], cols["y_mm"], cols["z_mm"]])
    r = cols.get("radius_mm")
    pdata = {} if r is None else {"radius_mm": r}
    return Centerline(pts, r, None, pdata, source=str(p))


def read_section_points(path: str | Path) -> np.ndarray:
    """Read a cross-section polygon from a CSV with header ``x_mm,y_mm``.

    Parameters
    ----------
    path : str or Path
        One row per vertex, in order around the section; the closing vertex may be repeated.

    Returns
    -------
    numpy.ndarray
        (N, 2) float array, mm, in the section's own plane coordinates, without a repeated
        closing vertex, counter-clockwise.
    """
    p = Path(path)
    cols = _read_csv_columns(p, ("x_mm", "y_mm"), ())
    poly = np.column_stack([cols["x_mm"], cols["y_mm"]])
    if len(poly) > 1 and np.array_equal(poly[0], poly[-1]):
        poly = poly[:-1]
    if len(poly) < 3:
        raise InputError(f"{p}: has {len(poly)} vertices: a section needs at least 3")
    x, y = poly[:, 0], poly[:, 1]
    area2 = np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)
    if area2 == 0:
        raise InputError(f"{p}: the polygon has zero area: vertices must not be collinear")
    return poly if area2 > 0 else poly[::-1].copy()
