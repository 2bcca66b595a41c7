"""Wall time of the seal analysis (``sealing.analyse_seal``) against ring size.

The timing that used to sit in ``tests/test_sealing.py`` (a test must not assert on time):
a round wall with an outward pocket and a slightly rotated round stent, the sizes of the
project's scenes and of finer rings. Writes ``benchmarks/out/seal_analysis.md`` (versions and
machine) and prints it. Run:

    nice python benchmarks/seal_analysis.py [--repeat 20]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._bench import OUT, machine  # noqa: E402
from stent_pymunk.sealing import analyse_seal  # noqa: E402
from stent_pymunk.simulation import _versions  # noqa: E402

R = 12.0  # mm


def _pocket_wall(n: int) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    x = R * ((t - np.radians(60.0) + np.pi) % (2.0 * np.pi) - np.pi)
    rr = R + np.where(np.abs(x) < 4.0, 3.0 * np.cos(np.pi * x / 8.0) ** 2, 0.0)
    return np.c_[rr * np.cos(t), rr * np.sin(t)]


def _stent(n: int) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False) + 0.1
    return np.c_[R * np.cos(t), R * np.sin(t)]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=20)
    args = p.parse_args(argv)
    rows = ["| wall nodes | stent nodes | median ms per analysis |", "|---|---|---|"]
    for n_wall, n_stent in ((40, 10), (200, 80), (1000, 400)):
        wall, stent = _pocket_wall(n_wall), _stent(n_stent)
        analyse_seal(wall, stent)  # warm-up
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            analyse_seal(wall, stent)
            times.append(time.perf_counter() - t0)
        rows.append(f"| {n_wall} | {n_stent} | {1e3 * statistics.median(times):.2f} |")
    v = _versions()
    text = "\n".join(
        [
            "# Seal analysis wall time",
            "",
            *rows,
            "",
            "Machine: "
            + ", ".join(f"{k} {x}" for k, x in machine().items())
            + ". Versions: "
            + ", ".join(f"{k} {v[k]}" for k in sorted(v) if v[k]),
            "",
        ]
    )
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "seal_analysis.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
