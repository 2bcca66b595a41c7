"""Wall time of ``select_devices`` on one section with the whole catalog: engine x jobs.

Writes ``benchmarks/out/select_jobs.md`` (a table with versions and machine) and checks that
every job count gives the same numbers and leaves no worker process behind. Run:

    nice python benchmarks/select_jobs.py [--repeat 3]

Each row is the median of ``--repeat`` runs in one process (the machine may be shared: the
ratios between rows of one run are what to read).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import statistics
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._bench import OUT, machine  # noqa: E402
from stent_pymunk.selection import select_devices  # noqa: E402
from stent_pymunk.simulation import _versions  # noqa: E402


def _section() -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, 80, endpoint=False)
    return np.c_[12.0 * np.cos(t), 10.0 * np.sin(t)]  # ellipse, D_area ~ 21.9 mm


def _numbers(res) -> str:
    d = res.to_dict()
    for k in ("wall_time_s", "jobs"):
        d.pop(k, None)
    for c in d["candidates"]:
        if c["simulation"]:
            c["simulation"].pop("wall_time_s", None)
    return json.dumps(d, sort_keys=True)


def main(argv: list[str] | None = None) -> int:
    """Run the table; returns 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    rows = []
    for engine, quality in (("pymunk", "fast"), ("reference", "fast")):
        ref = None
        for jobs in (1, 2):
            times = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                res = select_devices(_section(), engine=engine, quality=quality, jobs=jobs)
                times.append(time.perf_counter() - t0)
                left = multiprocessing.active_children()
                assert not left, f"worker processes left behind: {left}"
            nums = _numbers(res)
            ref = ref or nums
            rows.append(
                (engine, quality, jobs, len(res.runs), statistics.median(times), nums == ref)
            )
    OUT.mkdir(exist_ok=True)
    m, v = machine(), _versions()
    lines = [
        "# select: wall time per call, whole catalog, one section",
        "",
        f"Machine: {m['cpu']}, {m['nproc']} CPUs, {m['platform']}. Versions: "
        + ", ".join(f"{k} {x}" for k, x in v.items())
        + f". Median of {args.repeat}. Command: `python benchmarks/select_jobs.py`.",
        "",
        "| engine | quality | jobs | simulations | wall s | same numbers as jobs 1 |",
        "|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {e} | {q} | {j} | {n} | {t:.2f} | {'yes' if s else 'NO'} |" for e, q, j, n, t, s in rows
    ]
    text = "\n".join(lines) + "\n"
    (OUT / "select_jobs.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
