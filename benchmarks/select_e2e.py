"""``stent-pymunk select`` end to end, as a whole process: one section, and the thoracic mesh.

Two cases, each the command a user types, timed as a process (start, imports, sections,
sizing, simulations, table, pictures, exit), repeats interleaved:

* ``section``: ``select --section examples/neck_ellipse26x22.csv`` with the whole catalog
  (target: <= 2 s on 2 cores);
* ``thoracic``: ``select --mesh aorta.vtp --centerline parentCenterline.vtp --proximal 140
  --distal 280 --wall-thickness 2`` on the shared Saitta thoracic aorta
  (``$STENT_PYMUNK_DATA`` or ``../shared/data``; skipped with a note when absent), two planes
  (target: <= 5 s).

Each at ``--jobs 1`` and ``--jobs 2``, with and without pictures (``--no-picture``), and at
``--jobs 1`` without pictures also with ``--no-warm-start`` (every run from the crimped
stent); the time at which the table was on stdout (the first line after the ranking table's
heading is read from the pipe as it comes) and the simulations' steps (base runs, from
``selection.json``). Writes ``benchmarks/out/select_e2e.md``; ``--docs`` also its
block of ``docs/performance.md``.

    nice python benchmarks/select_e2e.py [--repeat 3] [--quick] [--solver S] [--docs]
        [--only section|thoracic] [--section FILE]

``--only`` times one case; ``--section`` another section file for the ``section`` case (e.g.
``examples/neck_round22.csv``, the one-section ``select`` of issue 26).
"""

from __future__ import annotations

import datetime
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks._bench import provenance  # noqa: E402
from benchmarks._docblocks import bench_parser, children_cpu_s, command_line, publish  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SAITTA = (
    Path(os.environ.get("STENT_PYMUNK_DATA") or REPO.parent / "shared" / "data")
    / "saitta-thoracic-aorta"
)
TARGET_S = {"section": 2.0, "thoracic": 5.0}


def _cases(section: Path) -> dict[str, list[str] | None]:
    thoracic = None
    if (SAITTA / "aorta.vtp").is_file() and (SAITTA / "parentCenterline.vtp").is_file():
        thoracic = [
            "--mesh",
            str(SAITTA / "aorta.vtp"),
            "--centerline",
            str(SAITTA / "parentCenterline.vtp"),
            "--proximal",
            "140",
            "--distal",
            "280",
            "--wall-thickness",
            "2",
        ]
    return {
        "section": ["--section", str(section)],
        "thoracic": thoracic,
    }


def _steps(sel: dict) -> str:
    """``steps (warm runs)`` of the distinct base runs of a ``selection.json``."""
    runs = {}
    for c in sel["candidates"]:
        one = [c["simulation"]] if c.get("simulation") else []
        for r in c.get("simulations_ep_range") or one:
            runs[(r["stent_diameter_mm"], r["stent_law"], r["ep_kpa"])] = r
    warm = sum(r.get("start", "crimped") != "crimped" for r in runs.values())
    return f"{sum(r['steps'] for r in runs.values())} ({warm} of {len(runs)} warm)"


def _run(cmd: list[str], out: Path) -> tuple[float, float, int, float, str]:
    """(wall s, s until the table's first row was on stdout, workers used, CPU s, steps)."""
    c0, t0 = children_cpu_s(), time.perf_counter()
    table_at = float("nan")
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as p:
        assert p.stdout is not None
        heading = False
        for line in p.stdout:
            if heading and table_at != table_at:  # the first row under the heading
                table_at = time.perf_counter() - t0
            heading = heading or line.startswith("rank ")
        err = p.stderr.read() if p.stderr else ""
        code = p.wait()
    wall, cpu = time.perf_counter() - t0, children_cpu_s() - c0
    if code != 0:
        raise SystemExit(f"{' '.join(cmd)}: exit {code}: {err.strip()[-300:]}")
    sel = json.loads((out / "selection.json").read_text(encoding="utf-8"))
    return wall, table_at, int(sel["jobs"]), cpu, _steps(sel)


def main(argv: list[str] | None = None) -> int:
    """Time the cases; returns 0."""
    ap = bench_parser(__doc__, repeat=3, quick="1 repeat, jobs 1 only")
    ap.add_argument("--only", choices=sorted(TARGET_S), help="time this case only")
    ap.add_argument("--section", default="examples/neck_ellipse26x22.csv", help="section case")
    args = ap.parse_args(argv)
    repeat = 1 if args.quick else args.repeat
    cli = Path(sys.executable).with_name("stent-pymunk")
    base = [str(cli)] if cli.exists() else [sys.executable, "-m", "stent_pymunk"]
    load = os.getloadavg()[0]
    tmp = Path(tempfile.mkdtemp(prefix="select-e2e-"))
    variants = [(1, True, True), (1, False, True), (1, False, False)]
    variants += [] if args.quick else [(2, True, True), (2, False, True)]
    results: dict[tuple, list[tuple[float, float, int, float, str]]] = {}
    skipped = []
    t_start = time.perf_counter()
    try:
        cases = _cases(REPO / args.section)
        cases = {k: v for k, v in cases.items() if args.only in (None, k)}
        for name, case in cases.items():
            if case is None:
                skipped.append(name)
        for _ in range(repeat):
            for name, case in cases.items():
                if case is None:
                    continue
                for jobs, picture, warm in variants:
                    cmd = [*base, "select", *case, "--out", str(tmp / name), "--jobs", str(jobs)]
                    cmd += [] if picture else ["--no-picture"]
                    cmd += [] if warm else ["--no-warm-start"]
                    cmd += ["--solver", args.solver] if args.solver else []
                    key = (name, jobs, picture, warm)
                    results.setdefault(key, []).append(_run(cmd, tmp / name))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    cmd = command_line("select_e2e.py", args) + (f" --only {args.only}" if args.only else "")
    cmd += f" --section {args.section}" if args.section != ap.get_default("section") else ""
    lines = [
        f"Generated by `{cmd}` on {datetime.date.today()}. {provenance()} Load average at the "
        f"start {load:.2f}. Engine and quality: select's defaults; solver: "
        f"{args.solver or 'the default'}. Median of {repeat} interleaved repeats; total "
        f"{time.perf_counter() - t_start:.0f} s.",
        "",
        "| case | --jobs | workers used | pictures | warm start | process wall s "
        "| table on stdout at s | CPU s (workers included) | steps | target s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (name, jobs, picture, warm), v in results.items():
        wall = statistics.median(x[0] for x in v)
        at = statistics.median(x[1] for x in v)
        used = "/".join(sorted({str(x[2]) for x in v}))
        cpu = statistics.median(x[3] for x in v)
        steps = "/".join(sorted({x[4] for x in v}))
        yn = ["yes" if b else "no" for b in (picture, warm)]
        lines.append(
            f"| {name} | {jobs} | {used} | {yn[0]} | {yn[1]} | {wall:.2f} | {at:.2f} "
            f"| {cpu:.2f} | {steps} | {TARGET_S[name]:g} |"
        )
    for name in skipped:
        lines.append(
            f"| {name} | | | | | skipped: no data at {SAITTA.name} | | | | {TARGET_S[name]:g} |"
        )
    publish("select_e2e.py", "\n".join(lines) + "\n", docs=args.docs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
