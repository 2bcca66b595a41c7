"""Live step rate of the explore window: simulation steps per second while drawing (Agg).

For each engine and scene, an :class:`~stent_pymunk.explore.Explorer` on a headless Agg
figure of the window's size (``window_figsize`` at 100 dpi) runs as the window does: the
adaptive chunk (about ``tick_budget_s`` = 40 ms of stepping per tick), then a full canvas
draw per tick (what an interactive canvas does on ``draw_idle``; Agg does not draw by
itself). Measured over ``--seconds`` of wall time (or to the end of the run): steps per
second drawn, frames (ticks) per second and steps per frame. For comparison, the same
number of steps of the same model without a window (``engine.start(model)`` then
``run.step``): the bare stepping rate. The timer period (30 ms) is not waited for here,
so the drawn figure is the window's ceiling on this machine.

    .venv/bin/python benchmarks/explore_rate.py [--seconds 8] [--scenes round blob]

Writes ``out/explore_rate.md`` (pasted into ``docs/explore.md``).
"""

from __future__ import annotations

import argparse
import time

import _bench as B
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from stent_pymunk.engines import get_engine
from stent_pymunk.explore import Explorer, available_engines, window_figsize

DPI = 100.0


def drawn_rate(scene: str, engine: str, seconds: float) -> dict:
    """Run the window headless for ``seconds`` (or to the end), one full draw per tick."""
    fig = Figure(figsize=window_figsize(DPI), dpi=DPI)
    FigureCanvasAgg(fig)
    ex = Explorer(scene, figure=fig, engine=engine)  # adaptive chunk, as the window runs
    ex.start()
    ex.fig.canvas.draw()  # the first frame (layout, text caches) is not timed
    ticks = 0
    t0 = time.perf_counter()
    while ex.status()["state"] == "running" and time.perf_counter() - t0 < seconds:
        ex.advance(1)
        ex.fig.canvas.draw()
        ticks += 1
    wall = time.perf_counter() - t0
    steps = int(ex.status()["steps"])
    return {
        "model": ex._model,
        "steps": steps,
        "ticks": ticks,
        "wall_s": wall,
        "state": ex.status()["state"],
    }


def bare_rate(engine: str, model, steps: int) -> float:
    """Steps per second of the same steps stepped without a window."""
    run = get_engine(engine).start(model)
    t0 = time.perf_counter()
    done = 0
    while done < steps:
        n = min(1000, steps - done)
        run.step(n)
        done += n
        if run.state().done:
            break
    return run.state().steps / (time.perf_counter() - t0)


def main() -> None:
    """Measure every available engine on the chosen scenes and write the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=8.0, help="wall time per case, s")
    ap.add_argument("--scenes", nargs="+", default=["round", "blob"])
    args = ap.parse_args()
    rows = []
    for scene in args.scenes:
        for engine in available_engines():
            r = drawn_rate(scene, engine, args.seconds)
            bare = bare_rate(engine, r["model"], r["steps"])
            rows.append(
                {
                    "scene": scene,
                    "engine": engine,
                    "steps drawn/s": r["steps"] / r["wall_s"],
                    "frames/s": r["ticks"] / r["wall_s"],
                    "steps/frame": r["steps"] / max(r["ticks"], 1),
                    "bare steps/s": bare,
                    "drawn / bare": r["steps"] / r["wall_s"] / bare,
                    "steps": r["steps"],
                    "ended": r["state"] != "running",
                }
            )
            print(rows[-1], flush=True)
    w, h = window_figsize(DPI)
    text = (
        f"Figure {w * DPI:.0f} x {h * DPI:.0f} px (Agg, {DPI:.0f} dpi), adaptive chunk "
        f"(40 ms of stepping per tick), one full draw per tick, {args.seconds:g} s per case.\n\n"
        + B.md_table(rows, list(rows[0]))
        + "\n\n"
        + B.provenance()
        + "\n"
    )
    B.OUT.mkdir(exist_ok=True)
    (B.OUT / "explore_rate.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
