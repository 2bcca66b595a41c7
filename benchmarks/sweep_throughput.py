"""Throughput of ``stent-pymunk sweep`` (issue 16): tasks per second, and Dask's cost per task.

The plan is the scenes of ``scenarios/sweep/example_plan.toml`` (generated sections, pymunk
engine, ``fast``, 24 wall / 8 stent nodes) with fixed diameters instead of families:
2 patients x 4 devices x ``--samples`` samples. Measured in ``--repeat`` interleaved rounds,
best of each kept (the machine is shared):

* ``loop``: :func:`stent_pymunk.sweep.evaluate.evaluate_task` over every task in this process;
* ``dask N``: :func:`stent_pymunk.sweep.run.run_sweep` on a fresh :class:`LocalCluster` of N
  worker processes (1 thread each) into an empty folder, summary off: submit, compute, gather,
  shard writes and the final table. Cluster start-up is timed apart (``startup_s``);
* ``no-op N``: the same number of trivial tasks (return the task id) through ``client.map``
  and ``as_completed``: Dask's own cost per task, without the physics.

``in_tasks_s`` is the time spent inside :func:`evaluate_task`, summed over the tasks (the
rows' ``wall_time_s``): against ``wall_s`` it splits a run's time into the physics and the
rest. ``overhead_ms_per_task`` for ``dask 1`` is ``(T_dask1 - T_loop) / n``: what one worker pays on
top of a plain loop. Writes ``benchmarks/out/sweep_throughput.{csv,md}``; ``--docs`` also
replaces the table in ``docs/sweep.md``.

    .venv/bin/python benchmarks/sweep_throughput.py [--samples 8] [--repeat 2] [--docs]
"""

from __future__ import annotations

import argparse
import math
import os
import re
import tempfile
import time
from importlib import metadata
from pathlib import Path

import _bench as B
from distributed import as_completed

from stent_pymunk.sweep.evaluate import evaluate_task
from stent_pymunk.sweep.plan import expand, plan_from_dict
from stent_pymunk.sweep.run import local_client, run_sweep
from stent_pymunk.sweep.table import read_rows

DOC = Path(__file__).resolve().parent.parent / "docs" / "sweep.md"


def plan(samples: int):
    return plan_from_dict(
        {
            "name": "throughput",
            "seed": 1,
            "samples": samples,
            "engine": "pymunk",
            "quality": "fast",
            "n_stent_nodes": 8,
            "n_wall_nodes": 24,
            "patient": [
                {"id": "round-22", "shape": "round", "diameter_mm": 22.0},
                {"id": "ellipse-24", "shape": "ellipse", "diameter_mm": 24.0, "axis_ratio": 0.77},
            ],
            "devices": {"diameters_mm": [23.0, 25.0, 26.0, 28.0]},
            "uncertainty": {"diameter_sigma_mm": 1.0, "tissue": ["soft", "hard"]},
        }
    )


def _noop(task: dict) -> str:
    return task["task_id"]


def _sweep(p, client, n):
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        rep = run_sweep(p, tmp, client=client, progress=False, summary=False)
        wall = time.perf_counter() - t0
        task_s = sum(r["wall_time_s"] for r in read_rows(Path(tmp) / "shards"))
    assert rep.n_run == n and not rep.failures, rep.failures
    return wall, task_s


def _noop_run(client, tasks, r):
    t0 = time.perf_counter()
    futs = client.map(_noop, tasks, key=[f"noop-{r}-{t['task_id']}" for t in tasks])
    for _ in as_completed(futs):
        pass
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=2, help="rounds; the best of each is kept")
    ap.add_argument("--docs", action="store_true", help="update the table in docs/sweep.md")
    args = ap.parse_args()
    p = plan(args.samples)
    tasks = expand(p)
    n = len(tasks)
    load0 = os.getloadavg()[0]
    best: dict[str, float] = {}

    inside: dict[str, float] = {}

    def keep(name, wall, task_s=None):
        if wall < best.get(name, math.inf):
            best[name] = wall
            if task_s is not None:
                inside[name] = task_s

    # Rounds interleave the runs, so a change of load on the shared machine hits all alike;
    # one cluster at a time.
    for r in range(max(1, args.repeat)):
        t0 = time.perf_counter()
        task_s = sum(evaluate_task(t)["wall_time_s"] for t in tasks)
        keep("loop", time.perf_counter() - t0, task_s)
        for w in (1, 2):
            t0 = time.perf_counter()
            client = local_client(w, dashboard=False)
            keep(f"startup {w}", time.perf_counter() - t0)
            try:
                keep(f"dask {w}", *_sweep(p, client, n))
                keep(f"no-op {w}", _noop_run(client, tasks, r))
            finally:
                cluster = client.cluster
                client.close()
                cluster.close()
    rows = [{"run": "loop", "workers": 1, "tasks": n, "wall_s": best["loop"]}]
    for w in (1, 2):
        rows.append({"run": f"dask {w}", "workers": w, "tasks": n, "wall_s": best[f"dask {w}"]})
        rows[-1]["startup_s"] = best[f"startup {w}"]
        rows.append({"run": f"no-op {w}", "workers": w, "tasks": n, "wall_s": best[f"no-op {w}"]})
        rows[-1]["overhead_ms_per_task"] = 1e3 * best[f"no-op {w}"] / n
    for row in rows:
        row["tasks_per_s"] = n / row["wall_s"]
        if row["run"] in inside:
            row["in_tasks_s"] = inside[row["run"]]
    rows[1]["overhead_ms_per_task"] = 1e3 * (best["dask 1"] - best["loop"]) / n
    cols = ["run", "workers", "tasks", "wall_s", "in_tasks_s", "tasks_per_s", "startup_s"]
    cols.append("overhead_ms_per_task")
    dask_v = f"dask {metadata.version('dask')}, distributed {metadata.version('distributed')}"
    md = (
        B.md_table(rows, cols)
        + f"\n\nBest of {max(1, args.repeat)} interleaved rounds; 1-min load average "
        + f"{load0:.1f} before, {os.getloadavg()[0]:.1f} after (other processes share the CPUs). "
        + f"{B.provenance()} {dask_v}.\n"
    )
    B.write_csv(rows, B.OUT / "sweep_throughput.csv")
    (B.OUT / "sweep_throughput.md").write_text(md)
    print(md)
    if args.docs:
        text = DOC.read_text()
        block = (
            "<!-- sweep_throughput:begin (benchmarks/sweep_throughput.py --docs) -->\n"
            + md
            + "<!-- sweep_throughput:end -->"
        )
        new, k = re.subn(
            r"<!-- sweep_throughput:begin.*?<!-- sweep_throughput:end -->", block, text, flags=re.S
        )
        if k != 1:
            raise SystemExit("docs/sweep.md: the sweep_throughput markers are missing")
        DOC.write_text(new)


if __name__ == "__main__":
    main()
