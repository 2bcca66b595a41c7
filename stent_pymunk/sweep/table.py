"""The results table of a sweep: one row per task, written in shards, read back to resume.

Layout of an output folder::

    OUT/shards/part-<run>-<n>.parquet    (or .csv) rows as tasks finished
    OUT/results.parquet                  (or .csv) every row of the plan, in plan order

Each shard is written to a temporary name and renamed (atomic on POSIX), so a killed client
leaves whole shards or none; a rerun reads the task ids of the existing shards and skips them.
"""

from __future__ import annotations

import uuid
from collections.abc import Iterable, Sequence
from pathlib import Path

__all__ = ["COLUMNS", "FORMATS", "schema", "ShardWriter", "read_rows", "read_table", "write_table"]

FORMATS = ("parquet", "csv")

#: Column name -> Arrow type name. ``params``, ``lights`` and ``versions`` are JSON strings.
COLUMNS: dict[str, str] = {
    "task_id": "string",
    "plan": "string",
    "patient": "string",
    "patient_source": "string",
    "sample": "int64",
    "sample_id": "string",
    "seed": "int64",
    "device": "string",
    "device_label": "string",
    "family": "string",
    "device_diameter_mm": "float64",
    "measured_neck_mm": "float64",
    "scale": "float64",
    "true_neck_mm": "float64",
    "oversize": "float64",
    "ep_kPa": "float64",
    "tissue": "string",
    "params": "string",
    "engine": "string",
    "quality": "string",
    "n_stent_nodes": "int64",
    "n_wall_nodes": "int64",
    "status": "string",
    "verdict": "string",
    "risk": "float64",
    "ifu_status": "string",
    "gap_area_mm2": "float64",
    "max_gap_mm": "float64",
    "apposition": "float64",
    "infolded": "bool",
    "seal_length_mm": "float64",
    "lights": "string",
    "run_status": "string",
    "steps": "int64",
    "message": "string",
    "wall_time_s": "float64",
    "versions": "string",
}


def schema():
    """The Arrow schema of :data:`COLUMNS`."""
    import pyarrow as pa

    types = {
        "string": pa.string(),
        "int64": pa.int64(),
        "float64": pa.float64(),
        "bool": pa.bool_(),
    }
    return pa.schema([(k, types[v]) for k, v in COLUMNS.items()])


def _to_table(rows: Sequence[dict]):
    import pyarrow as pa

    return pa.Table.from_pylist([{k: r.get(k) for k in COLUMNS} for r in rows], schema=schema())


def _atomic(path: Path, write) -> Path:
    """Write through ``_io.atomic_path``: a temporary name in the folder, fsync, rename.

    A killed writer leaves a temporary file that the next run's clean-up removes.
    """
    from .._io import atomic_path

    with atomic_path(path) as tmp:
        write(str(tmp))
    return path


def write_table(rows: Sequence[dict], path: str | Path, fmt: str = "parquet") -> Path:
    """Write rows with the table schema to ``path`` atomically (Parquet or CSV)."""
    p = Path(path)
    table = _to_table(rows)
    if fmt == "parquet":
        import pyarrow.parquet as pq

        return _atomic(p, lambda tmp: pq.write_table(table, tmp))
    import pyarrow.csv as pcsv

    return _atomic(p, lambda tmp: pcsv.write_csv(table, tmp))


def read_table(path: str | Path) -> list[dict]:
    """Rows of one table file (Parquet or CSV, by its suffix), with the table schema."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path, schema=schema()).to_pylist()
    import pyarrow.csv as pcsv

    opts = pcsv.ConvertOptions(
        column_types=schema(), strings_can_be_null=True, include_columns=list(COLUMNS)
    )
    return pcsv.read_csv(path, convert_options=opts).to_pylist()


def read_rows(shard_dir: str | Path) -> list[dict]:
    """Every row of every shard in ``shard_dir`` (both formats), first occurrence of an id kept."""
    d = Path(shard_dir)
    if not d.is_dir():
        return []
    seen: set[str] = set()
    out: list[dict] = []
    for p in sorted(d.glob("part-*")):
        if p.suffix not in (".parquet", ".csv"):
            continue
        for r in read_table(p):
            if r["task_id"] not in seen:
                seen.add(r["task_id"])
                out.append(r)
    return out


class ShardWriter:
    """Buffer rows and write them as numbered shards of at most ``shard_rows`` rows.

    Parameters
    ----------
    shard_dir : Path
        Folder of the shards (created).
    fmt : str
        ``"parquet"`` or ``"csv"``.
    shard_rows : int
        Rows per shard; a partial shard is written by :meth:`flush`.
    """

    def __init__(self, shard_dir: str | Path, fmt: str = "parquet", shard_rows: int = 64):
        self.dir = Path(shard_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.fmt = fmt
        self.shard_rows = max(1, int(shard_rows))
        self._buf: list[dict] = []
        self._run = uuid.uuid4().hex[:8]
        self._n = 0
        self.written: list[Path] = []

    def add(self, rows: Iterable[dict]) -> None:
        """Buffer rows; write a shard whenever ``shard_rows`` are waiting."""
        self._buf.extend(rows)
        while len(self._buf) >= self.shard_rows:
            self._write(self._buf[: self.shard_rows])
            self._buf = self._buf[self.shard_rows :]

    def flush(self) -> None:
        """Write the rows still buffered as one (smaller) shard."""
        if self._buf:
            self._write(self._buf)
            self._buf = []

    def _write(self, rows: list[dict]) -> None:
        name = f"part-{self._run}-{self._n:05d}.{self.fmt}"
        self._n += 1
        self.written.append(write_table(rows, self.dir / name, self.fmt))
