"""``stent-pymunk explore``: the report's 2D test environment (chapter 5.1-5.2) as a window.

A matplotlib window (widgets only, any interactive backend) that shows a scene in mm and
lets the user

* pick a built-in, pre-shaped aorta (5.1.1) or draw one by clicking points (5.1.2), with
  undo, close and "save to a points file";
* tune the Table 5.1 parameters with sliders limited to the report's ranges
  (:data:`~stent_pymunk.params.REPORT_RANGES`), the stent circumference and the node
  counts; pick the engine, the collision response (4.4) and the tissue (5.1.3);
* start, pause and reset the expansion, which is animated live: the simulation advances
  a number of steps per timer tick through the engines' stepping interface
  (:class:`~stent_pymunk.engines.base.Run`), for either engine, so the window never
  waits on a long run;
* read the sealing numbers and the verdict once the run settles, and save the scene
  file and the result, which ``stent-pymunk run scene.toml`` reproduces exactly.

All the window's actions are public methods of :class:`Explorer`, so that tests can
drive it headlessly (Agg backend) without clicking.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import tempfile
import time
import weakref
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import geometry as geo
from .engines import DEFAULT_ENGINE, ENGINES, get_engine
from .engines.base import RawRun, Run
from .engines.model import Model, build_model
from .errors import InputError, SimulationUnstable
from .params import (
    COLLISION_RESPONSES,
    REPORT_RANGES,
    TISSUE_PRESETS,
    AortaSpec,
    ModelParams,
    Scene,
    SimSettings,
    StentSpec,
)
from .scenario import BUILTIN_SCENES, load_scene, scene_to_toml

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from .simulation import SimulationResult

__all__ = [
    "SLIDERS",
    "Explorer",
    "analyse_run",
    "available_engines",
    "add_explore_arguments",
    "run_explore_command",
    "main",
]

#: Sliders of the window: parameter name -> (label, min, max, step or None).
#: Table 5.1 parameters use the report's ranges; the masses (range 0.1-0.1) are fixed.
SLIDERS: dict[str, tuple[str, float, float, float | None]] = {
    **{
        name: (label, *REPORT_RANGES[name], None)
        for name, label in (
            ("k_linear_stent_N_per_m", "k lin stent N/m"),
            ("b_linear_stent_Ns_per_m", "b lin stent Ns/m"),
            ("k_angular_stent_mNmm_per_rad", "k ang stent"),
            ("b_angular_stent_mNmm_s_per_rad", "b ang stent"),
            ("k_linear_aorta_N_per_m", "k lin aorta N/m"),
            ("b_linear_aorta_Ns_per_m", "b lin aorta Ns/m"),
            ("k_angular_aorta_mNmm_per_rad", "k ang aorta"),
            ("b_angular_aorta_mNmm_s_per_rad", "b ang aorta"),
            ("restitution", "restitution e"),
        )
    },
    "stent.circumference_mm": ("stent circ. mm", 40.0, 160.0, None),
    "aorta.circumference_mm": ("aorta circ. mm", 40.0, 160.0, None),
    "stent.n_nodes": ("stent nodes", 3, 40, 1),
    "aorta.n_nodes": ("aorta nodes", 8, 120, 1),
}

_SECTIONS = {
    "aorta": AortaSpec,
    "stent": StentSpec,
    "params": ModelParams,
    "simulation": SimSettings,
}
_PARAM_FIELDS = {f.name for f in dataclasses.fields(ModelParams)}
_INT_FIELDS = {"n_nodes", "iterations", "n_ref_stent", "n_ref_aorta"}
MANUAL = "manual"


def available_engines() -> list[str]:
    """Engines that can be imported here (the engine radio lists only these)."""
    out = []
    for name in ENGINES:
        try:
            get_engine(name)
        except Exception:  # any import failure hides the engine
            continue
        out.append(name)
    return out


# --------------------------------------------------------------------------------------------
# stepping
# --------------------------------------------------------------------------------------------


def analyse_run(
    scene: Scene, engine: str, model: Model, raw: RawRun, wall_time_s: float
) -> SimulationResult:
    """Package a finished run as :func:`~stent_pymunk.simulation.simulate` does."""
    from .simulation import analyse

    return analyse(scene, engine, model, raw, wall_time_s)


# --------------------------------------------------------------------------------------------
# the window
# --------------------------------------------------------------------------------------------


def _resolve(name: str) -> tuple[str, str]:
    """``'stent.n_nodes'`` -> ``('stent', 'n_nodes')``; bare Table 5.1 names -> params."""
    if "." in name:
        section, key = name.split(".", 1)
    elif name in _PARAM_FIELDS:
        section, key = "params", name
    elif name in ("engine", "collision_response"):
        section, key = "simulation", name
    else:
        section, key = "", name
    cls = _SECTIONS.get(section)
    if cls is None or key not in {f.name for f in dataclasses.fields(cls)}:
        raise InputError(
            f"explore: unknown parameter {name!r} (use a Table 5.1 name such as "
            f"'k_linear_stent_N_per_m', or 'section.field' such as 'stent.n_nodes')"
        )
    return section, key


def _build(scene: Scene) -> Model:
    """The scene's engine-neutral model."""
    return build_model(scene)


def _replace(scene: Scene, section: str, **changes) -> Scene:
    part = dataclasses.replace(getattr(scene, section), **changes)
    return dataclasses.replace(scene, **{section: part})


def _points_path(scene: Scene) -> Path | None:
    a = scene.aorta
    if a.shape != "points" or not a.points_file:
        return None
    p = Path(a.points_file)
    if not p.is_absolute() and scene.base_dir:
        p = Path(scene.base_dir) / p
    return p


class Explorer:
    """The interactive 2D test environment of report 5.1 on a matplotlib figure.

    Parameters
    ----------
    scene : Scene or str
        Starting scene, or a built-in name / scene file path.
    figure : matplotlib.figure.Figure, optional
        Figure to build the window in; default a new pyplot figure (so that
        ``plt.show()`` shows it). Tests pass an Agg figure.
    out_dir : str or Path, optional
        Where the Save buttons write; default ``out/explore/<scene name>``.
    steps_per_tick : int, optional
        Simulation steps per timer tick; default adaptive (about ``tick_budget_s`` of
        computation per tick). The result does not depend on it.
    interval_ms : int
        Timer period, ms.
    tick_budget_s : float
        Wall time of computation per tick aimed at when ``steps_per_tick`` is None.
    engine : str or None
        Engine of the window, for every scene shown (the *engine* radio changes it);
        default :data:`~stent_pymunk.engines.DEFAULT_ENGINE` (both engines are animated
        live). None keeps each
        scene's own ``simulation.engine``. The saved scene records the engine used.
    """

    def __init__(
        self,
        scene: Scene | str,
        *,
        figure: Figure | None = None,
        out_dir: str | Path | None = None,
        steps_per_tick: int | None = None,
        interval_ms: int = 30,
        tick_budget_s: float = 0.04,
        engine: str | None = DEFAULT_ENGINE,
    ):
        if isinstance(scene, (str, Path)):
            scene = load_scene(scene)
        self._engines = available_engines()
        if engine is not None and engine not in self._engines:
            raise InputError(f"explore: engine {engine!r} not available (have {self._engines})")
        self._engine = engine
        if figure is None:
            import matplotlib.pyplot as plt

            figure = plt.figure(figsize=(14, 8.5))
        self.fig = figure
        self.out_dir = None if out_dir is None else Path(out_dir)
        self.steps_per_tick = steps_per_tick
        self.tick_budget_s = float(tick_budget_s)
        self._chunk = 50 if steps_per_tick is None else int(steps_per_tick)
        scene = self._with_engine(scene)
        self._scenes: dict[str, Scene] = {
            n: self._with_engine(load_scene(n)) for n in BUILTIN_SCENES
        }
        if self._scenes.get(scene.name) != scene:  # a scene file: first in the list
            self._scenes = {
                scene.name: scene,
                **{k: v for k, v in self._scenes.items() if k != scene.name},
            }
        self._scene = scene
        self._model: Model | None = None
        self._stepper: Run | None = None
        self._unstable: SimulationUnstable | None = None
        self._result: SimulationResult | None = None
        self._state = "idle"
        self._message = ""
        self._drawing = False
        self._draft: list[tuple[float, float]] = []
        self._syncing = False
        self._tmp = Path(tempfile.mkdtemp(prefix="stent-explore-"))  # drawn polygons
        weakref.finalize(self, shutil.rmtree, self._tmp, ignore_errors=True)
        self._n_manual = 0
        self._live: dict | None = None
        self._interactive = (
            getattr(type(self.fig.canvas), "required_interactive_framework", None) is not None
        )
        self._build_widgets()
        for w in [*self.sliders.values(), *self.radios.values(), *self.buttons.values()]:
            w.drawon = self._interactive
        self._timer = self.fig.canvas.new_timer(interval=int(interval_ms))
        self._timer.add_callback(self._on_timer)
        self.fig.canvas.mpl_connect("button_press_event", self._on_click)
        self.reset()

    # -- layout ---------------------------------------------------------------------------
    def _build_widgets(self) -> None:
        from matplotlib.widgets import Button, RadioButtons, Slider

        fig = self.fig
        self.ax = fig.add_axes((0.05, 0.25, 0.44, 0.68))
        self._status_text = fig.text(0.05, 0.015, "", fontsize=9, family="monospace", va="bottom")
        self.sliders: dict[str, Slider] = {}
        y = 0.93
        for name, (label, lo, hi, step) in SLIDERS.items():
            sax = fig.add_axes((0.72, y, 0.2, 0.025))
            s = Slider(sax, label, lo, hi, valinit=lo, valstep=step)
            s.label.set_fontsize(8)
            s.valtext.set_fontsize(8)
            s.on_changed(lambda val, name=name: self._on_slider(name, val))
            self.sliders[name] = s
            y -= 0.042

        def radio(rect, title, labels, fn):
            rax = fig.add_axes(rect)
            rax.set_title(title, fontsize=8, loc="left")
            r = RadioButtons(rax, labels)
            for t in r.labels:
                t.set_fontsize(8)
            r.on_clicked(lambda label: None if self._syncing else self._guard(fn, label))
            return r

        scene_labels = [*self._scenes, MANUAL] if MANUAL not in self._scenes else list(self._scenes)
        self.radios: dict[str, RadioButtons] = {
            "scene": radio(
                (0.53, 0.62, 0.1, 0.3), "aorta / scene", scene_labels, self.select_scene
            ),
            "engine": radio(
                (0.53, 0.52, 0.1, 0.07),
                "engine",
                self._engines,
                lambda v: self.set_param("simulation.engine", v),
            ),
            "response": radio(
                (0.53, 0.38, 0.1, 0.11),
                "collision response",
                list(COLLISION_RESPONSES),
                lambda v: self.set_param("simulation.collision_response", v),
            ),
            "tissue": radio(
                (0.53, 0.24, 0.1, 0.11),
                "tissue (5.1.3)",
                list(TISSUE_PRESETS),
                lambda v: self.set_param("params.tissue", v),
            ),
        }
        self.buttons: dict[str, Button] = {}
        rows = (
            (
                0.12,
                (
                    ("start", "Start", self.start),
                    ("pause", "Pause", self.pause),
                    ("reset", "Reset", self.reset),
                    ("save", "Save scene+result", lambda: self.save()),
                ),
            ),
            (
                0.05,
                (
                    ("draw", "Draw aorta", self.toggle_drawing),
                    ("undo", "Undo point", self.undo_point),
                    ("close", "Close polygon", self.close_polygon),
                    ("save_polygon", "Save points", lambda: self.save_polygon()),
                ),
            ),
        )
        for y, row in rows:
            for i, (key, label, fn) in enumerate(row):
                bax = fig.add_axes((0.53 + i * 0.11, y, 0.1, 0.05))
                b = Button(bax, label)
                b.label.set_fontsize(8)
                b.on_clicked(lambda _event, fn=fn: self._guard(fn))
                self.buttons[key] = b

    def _with_engine(self, scene: Scene) -> Scene:
        if self._engine is None or scene.simulation.engine == self._engine:
            return scene
        return _replace(scene, "simulation", engine=self._engine)

    def _request_draw(self) -> None:
        """Ask an interactive canvas for a redraw; a headless (Agg) canvas draws on save."""
        if self._interactive:
            self.fig.canvas.draw_idle()

    def _guard(self, fn, *args):
        """Run a widget action; show an input error in the status line instead of raising."""
        if fn is None:
            return None
        try:
            return fn(*args)
        except (InputError, SimulationUnstable, OSError) as exc:
            self._message = f"error: {exc}"
            self._sync_widgets()
            self._show_status()
            self._request_draw()
            return None

    def _sync_widgets(self) -> None:
        """Set sliders and radios to the current scene without firing their callbacks."""
        self._syncing = True
        try:
            for name, s in self.sliders.items():
                section, key = _resolve(name)
                v = getattr(getattr(self._scene, section), key)
                if s.val != v:
                    s.set_val(v)
            for key, value in (
                ("scene", self._scene.name),
                ("engine", self._scene.simulation.engine),
                ("response", self._scene.simulation.collision_response),
                ("tissue", self._scene.params.tissue),
            ):
                r = self.radios[key]
                labels = [t.get_text() for t in r.labels]
                if value in labels and r.value_selected != value:
                    r.set_active(labels.index(value))
        finally:
            self._syncing = False

    def _on_slider(self, name: str, val: float) -> None:
        if self._syncing:
            return
        self._guard(self.set_param, name, val)

    # -- scene editing --------------------------------------------------------------------
    def current_scene(self) -> Scene:
        """The scene as set in the window (what Start runs and Save writes)."""
        return self._scene

    def _apply(self, scene: Scene) -> None:
        _build(scene)  # raises InputError (e.g. stent outside the wall) before any change
        self._scene = scene
        if scene.name in self._scenes or scene.name == MANUAL:
            self._scenes[scene.name] = scene
        self._message = ""
        self.reset()

    def set_param(self, name: str, value: Any) -> Scene:
        """Change one value of the scene and reset the run.

        Parameters
        ----------
        name : str
            A Table 5.1 field of :class:`~stent_pymunk.params.ModelParams` (e.g.
            ``'k_linear_stent_N_per_m'``), ``'engine'``, ``'collision_response'``, or any
            ``'section.field'`` (``'stent.circumference_mm'``, ``'aorta.n_nodes'``, ...).
        value
            The new value; node counts are rounded to integers.

        Returns
        -------
        Scene
            The new current scene.

        Raises
        ------
        InputError
            Unknown name, invalid value, or a scene that cannot be built (e.g. the stent
            would be outside the aorta); the scene is then left unchanged.
        """
        section, key = _resolve(name)
        if key in _INT_FIELDS:
            value = int(round(float(value)))
        elif isinstance(value, (np.floating, np.integer)):
            value = float(value)
        if section == "simulation" and key == "engine":
            if value not in self._engines:
                raise InputError(f"engine = {value!r}: not available here (have {self._engines})")
            if self._engine is not None:
                self._engine = value
        try:
            scene = _replace(self._scene, section, **{key: value})
        except TypeError as exc:
            raise InputError(f"explore: {name} = {value!r}: {exc}") from None
        self._apply(scene)
        return self._scene

    def select_scene(self, name: str) -> Scene:
        """Switch to a built-in (pre-shaped) scene, the starting scene or the drawn aorta.

        ``'manual'`` before any aorta was drawn enters the drawing mode (report 5.1.2).
        Each scene keeps the slider changes made while it was selected.
        """
        if name == MANUAL and name not in self._scenes:
            self._start_drawing()
            return self._scene
        if name not in self._scenes:
            raise InputError(f"explore: unknown scene {name!r} (have {list(self._scenes)})")
        self._drawing = False
        self._draft = []
        self._apply(self._with_engine(self._scenes[name]))
        return self._scene

    # -- manual aorta (5.1.2) -------------------------------------------------------------
    def toggle_drawing(self) -> bool:
        """Enter or leave the drawing mode; True when drawing."""
        if self._drawing:
            self._drawing = False
            self._draft = []
            self.reset()
        else:
            self._start_drawing()
        return self._drawing

    def _start_drawing(self) -> None:
        self.pause()
        self._drawing = True
        self._draft = []
        self._message = "drawing: click to add aorta points, then Close polygon"
        self._redraw()

    def add_point(self, x_mm: float, y_mm: float) -> int:
        """Add a point (mm) to the aorta being drawn; enters the drawing mode if needed.

        Returns
        -------
        int
            Number of points drawn so far.
        """
        if not (math.isfinite(x_mm) and math.isfinite(y_mm)):
            raise InputError(f"explore: point ({x_mm!r}, {y_mm!r}) must be finite")
        if not self._drawing:
            self._start_drawing()
        self._draft.append((float(x_mm), float(y_mm)))
        self._message = f"drawing: {len(self._draft)} points"
        self._redraw()
        return len(self._draft)

    def undo_point(self) -> int:
        """Remove the last drawn point; returns the number of points left."""
        if self._draft:
            self._draft.pop()
        self._message = f"drawing: {len(self._draft)} points" if self._drawing else ""
        self._redraw()
        return len(self._draft)

    def close_polygon(self) -> np.ndarray:
        """Close the drawn points into the aorta wall of a new scene ``'manual'``.

        The polygon is validated (at least 3 points, not crossing itself), oriented
        counter-clockwise, kept in a points file and resampled to the aorta node count
        (``aorta.resample``); the stent is centred on the polygon's centroid.

        Returns
        -------
        numpy.ndarray
            The closed polygon as drawn, ``(n, 2)`` mm, counter-clockwise.
        """
        if len(self._draft) < 3:
            raise InputError(f"explore: {len(self._draft)} points drawn; at least 3 are needed")
        xy = geo.validate_polygon(np.array(self._draft, dtype=float), "drawn aorta")
        self._n_manual += 1
        path = geo.write_points(self._tmp / f"manual_{self._n_manual}.csv", xy)
        self._use_points(path, xy)
        return xy

    def _use_points(self, path: Path, xy: np.ndarray) -> None:
        base = self._scene
        aorta = dataclasses.replace(
            base.aorta, shape="points", points_file=str(Path(path).resolve()), resample=True
        )
        c = geo.centroid(xy)
        stent = dataclasses.replace(base.stent, center_mm=(float(c[0]), float(c[1])))
        scene = dataclasses.replace(
            base,
            name=MANUAL,
            description="Aorta drawn by hand in stent-pymunk explore (report 5.1.2).",
            aorta=aorta,
            stent=stent,
            base_dir=None,
        )
        _build(scene)
        self._drawing = False
        self._draft = []
        self._scenes[MANUAL] = scene
        self._apply(scene)

    def save_polygon(self, path: str | Path | None = None) -> Path:
        """Write the drawn aorta to a points file (CSV ``x_mm,y_mm``, or ``.json``).

        Closes the drawing first if it is still open. The current scene then refers to
        this file. Default path: ``<out_dir>/manual_aorta.csv``.
        """
        if self._drawing and self._draft:
            self.close_polygon()
        src = _points_path(self._scene)
        if src is None:
            raise InputError("explore: no drawn aorta to save (draw points and close first)")
        xy = geo.read_points(src)
        dst = Path(path) if path is not None else self._default_out() / "manual_aorta.csv"
        dst.parent.mkdir(parents=True, exist_ok=True)
        geo.write_points(dst, xy)
        aorta = dataclasses.replace(self._scene.aorta, points_file=str(dst.resolve()))
        self._scene = dataclasses.replace(self._scene, aorta=aorta, base_dir=None)
        self._scenes[self._scene.name] = self._scene
        self._message = f"points saved: {dst}"
        self._show_status()
        self._request_draw()
        return dst

    # -- run control ----------------------------------------------------------------------
    def reset(self) -> None:
        """Stop the run and go back to the initial model of the current scene."""
        self._timer.stop()
        self._stepper = None
        self._unstable: SimulationUnstable | None = None
        self._result = None
        self._state = "idle"
        try:
            self._model = _build(self._scene)
        except InputError as exc:
            self._model = None
            self._message = f"error: {exc}"
        self._sync_widgets()
        self._redraw()

    def start(self) -> None:
        """Start (or resume) the expansion; after a finished run, start it again."""
        if self._drawing:
            raise InputError("explore: close the drawn polygon (or leave drawing) first")
        if self._state in ("finished", "failed"):
            self.reset()
        if self._model is None:
            self._model = _build(self._scene)
        if self._stepper is None:
            try:
                self._stepper = get_engine(self._scene.simulation.engine).start(self._model)
            except InputError as exc:  # e.g. a time step above the engine's bound
                self._state, self._message = "failed", f"error: {exc}"
                self._show_status()
                return
        self._state = "running"
        self._timer.start()
        self._show_status()

    def pause(self) -> None:
        """Pause the live run (the reference engine's stepper keeps its state)."""
        self._timer.stop()
        if self._state == "running":
            self._state = "paused"
            self._show_status()

    def advance(self, n_ticks: int = 1) -> dict:
        """Run ``n_ticks`` timer ticks now (headless stepping); returns :meth:`status`."""
        for _ in range(int(n_ticks)):
            if self._state != "running":
                break
            self._tick()
        return self.status()

    def run_to_end(self, max_ticks: int = 1_000_000) -> dict:
        """Start if needed and tick until the run has ended; returns :meth:`status`."""
        if self._state not in ("running", "paused"):
            self.start()
        self._state = "running"
        ticks = 0
        while self._state == "running" and ticks < max_ticks:
            self._tick(render=False)
            ticks += 1
        self._redraw()
        return self.status()

    def _on_timer(self) -> None:
        self._tick()
        if self._state != "running":
            self._timer.stop()

    def _tick(self, *, render: bool = True) -> None:
        if self._state != "running":
            return
        if self._stepper is not None:
            t0 = time.perf_counter()
            try:
                self._stepper.step(self._chunk)
            except SimulationUnstable as exc:
                self._unstable = exc
            if self.steps_per_tick is None:
                per_step = (time.perf_counter() - t0) / max(self._chunk, 1)
                self._chunk = int(min(5000, max(5, self.tick_budget_s / max(per_step, 1e-7))))
            if self._unstable is not None or self._stepper.state().done:
                self._finish()
        if not render:
            return
        if self._state == "running" and self._stepper is not None and self._live:
            self._update_live()
        else:
            self._redraw()

    def _update_live(self) -> None:
        """Move the live artists to the stepper's current pose (cheap per-tick redraw)."""
        st = self._stepper.state()
        w = np.vstack([st.aorta_xy, st.aorta_xy[:1]])
        s = np.vstack([st.stent_xy, st.stent_xy[:1]])
        self._live["wall"].set_data(w[:, 0], w[:, 1])
        self._live["stent"].set_data(s[:, 0], s[:, 1])
        self._live["stent_nodes"].set_data(st.stent_xy[:, 0], st.stent_xy[:, 1])
        self.ax.set_title(self._title(), fontsize=10)
        self._show_status()
        self._request_draw()

    def _title(self) -> str:
        st, sim = self.status(), self._scene.simulation
        return (
            f"{self._scene.name}: t = {st['t_s']:.2f} s, {st['steps']} steps "
            f"({sim.engine}, {sim.collision_response})"
        )

    def _finish(self) -> None:
        self._timer.stop()
        if self._unstable is not None:
            self._state, self._message = "failed", f"unstable: {self._unstable}"
            return
        raw = self._stepper.finish()
        self._result = analyse_run(
            self._scene,
            self._scene.simulation.engine,
            self._model,
            raw,
            raw.diagnostics.wall_time_loop_s,
        )
        self._state = "finished"
        self._message = ""

    def result(self) -> SimulationResult | None:
        """The finished run's result (None while running or before a run)."""
        return self._result

    def status(self) -> dict:
        """State of the window: run state, time, steps, verdict and sealing numbers.

        Returns
        -------
        dict
            ``state`` ('idle', 'running', 'paused', 'finished', 'failed' or 'drawing'),
            ``scene``, ``engine``, ``steps``, ``t_s``, ``run_status`` ('settled' or
            'time_limit' once finished), ``verdict`` ('sealed' / 'NOT sealed' / None),
            ``seal`` (the :class:`~stent_pymunk.sealing.SealResult` dict or None),
            ``risk`` (dict or None), ``flags``, ``message`` and ``draft_points``.
        """
        st, res = self._stepper, self._result
        steps = t = 0
        if res is not None:
            steps, t = int(res.raw.steps), float(res.raw.sim_time_s)
        elif st is not None:
            now = st.state()
            steps, t = now.steps, now.t_s
        seal = res.seal.to_dict() if res is not None and res.seal is not None else None
        return {
            "state": "drawing" if self._drawing else self._state,
            "scene": self._scene.name,
            "engine": self._scene.simulation.engine,
            "steps": steps,
            "t_s": t,
            "run_status": res.raw.status if res is not None else None,
            "verdict": None if seal is None else ("sealed" if seal["sealed"] else "NOT sealed"),
            "seal": seal,
            "risk": res.risk.to_dict() if res is not None and res.risk is not None else None,
            "flags": list(res.flags) if res is not None else [],
            "message": self._message,
            "draft_points": len(self._draft),
        }

    # -- saving ---------------------------------------------------------------------------
    def _default_out(self) -> Path:
        return self.out_dir if self.out_dir is not None else Path("out") / "explore"

    def save(self, out_dir: str | Path | None = None) -> tuple[Path, Path | None]:
        """Write ``scene.toml`` (and ``result.json`` + ``final.png`` of a finished run).

        A drawn aorta's points file is copied next to the scene and referred to by a
        relative name, so the folder is self-contained: ``stent-pymunk run
        <dir>/scene.toml --engine reference`` gives the same final poses as the window.

        Parameters
        ----------
        out_dir : str or Path, optional
            Folder; default ``<out_dir>/<scene name>``.

        Returns
        -------
        tuple
            ``(scene.toml path, result.json path)``; the second is None when no run has
            finished since the last change.
        """
        from .simulation import write_outputs

        out = Path(out_dir) if out_dir is not None else self._default_out() / self._scene.name
        out.mkdir(parents=True, exist_ok=True)
        scene = self._scene
        src = _points_path(scene)
        if src is not None:
            dst = out / f"{scene.name}_aorta{src.suffix or '.csv'}"
            if not (dst.exists() and dst.resolve() == src.resolve()):
                shutil.copyfile(src, dst)
            aorta = dataclasses.replace(scene.aorta, points_file=dst.name)
            scene = dataclasses.replace(scene, aorta=aorta, base_dir=str(out))
        toml_path = out / "scene.toml"
        toml_path.write_text(scene_to_toml(scene), encoding="utf-8")
        result_path = None
        if self._result is not None:
            res = dataclasses.replace(self._result, scene=scene)
            result_path = write_outputs(res, out, picture=True)["result"]
        self._message = f"saved {toml_path}" + (f" and {result_path}" if result_path else "")
        self._show_status()
        self._request_draw()
        return toml_path, result_path

    # -- drawing --------------------------------------------------------------------------
    def _limits(self) -> tuple[float, float, float, float]:
        pts = [self._model.aorta.init_xy] if self._model is not None else []
        pts.append(np.array([self._scene.stent.center_mm]))
        a = np.vstack(pts)
        c = 0.5 * (a.min(axis=0) + a.max(axis=0))
        half = max(0.6 * float(np.max(a.max(axis=0) - a.min(axis=0))), 25.0)
        return c[0] - half, c[0] + half, c[1] - half, c[1] + half

    def _redraw(self) -> None:
        from .render import STENT_COLOR, WALL_COLOR, _draw_final

        ax = self.ax
        ax.clear()
        self._live = None
        model, res = self._model, self._result
        if self._drawing:
            if model is not None:
                s = np.vstack([model.stent.init_xy, model.stent.init_xy[:1]])
                ax.plot(s[:, 0], s[:, 1], "-o", color=STENT_COLOR, ms=3, label="stent (crimped)")
            if self._draft:
                d = np.array(self._draft)
                ax.plot(d[:, 0], d[:, 1], "-o", color=WALL_COLOR, ms=4, label="drawn aorta")
            ax.set_xlim(*self._limits()[:2])
            ax.set_ylim(*self._limits()[2:])
            ax.set_aspect("equal", adjustable="box")
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.grid(True, lw=0.3, alpha=0.5)
            ax.set_title(f"drawing the aorta: {len(self._draft)} points (click to add)")
        elif model is not None:
            if res is not None:
                wall, stent, seal = res.aorta_xy, res.stent_xy, res.seal
            elif self._stepper is not None:
                now = self._stepper.state()
                wall, stent, seal = now.aorta_xy, now.stent_xy, None
            else:
                wall, stent, seal = model.aorta.init_xy, model.stent.init_xy, None
            self._live = _draw_final(
                ax,
                wall,
                stent,
                seal=seal,
                wall_initial_xy=model.aorta.init_xy,
                stent_initial_xy=model.stent.init_xy,
                legend=True,
            )
            ax.set_xlim(*self._limits()[:2])
            ax.set_ylim(*self._limits()[2:])
            ax.set_title(self._title(), fontsize=10)
        self._show_status()
        self._request_draw()

    def _show_status(self) -> None:
        from .render import seal_summary

        st = self.status()
        lines = [f"state: {st['state']}" + (f" ({st['run_status']})" if st["run_status"] else "")]
        if self._result is not None:
            lines.append(seal_summary(self._result.seal))
            if self._result.risk is not None:
                r = self._result.risk
                lines.append(f"risk score {r.value:.3g} (dominant: {r.dominant})")
            lines += [f"flag: {f}" for f in self._result.flags[:2]]
        elif self._model is not None:
            lines += [f"flag: {f}" for f in self._model.flags[:2]]
        if self._message:
            lines.append(self._message)
        self._status_text.set_text("\n".join(_wrap(line) for line in lines))

    # -- mouse ----------------------------------------------------------------------------
    def _on_click(self, event) -> None:
        if not self._drawing or event.inaxes is not self.ax or event.xdata is None:
            return
        toolbar = getattr(self.fig.canvas, "toolbar", None)
        if toolbar is not None and str(getattr(toolbar, "mode", "")):
            return  # zooming or panning
        if event.button == 1:
            self._guard(self.add_point, event.xdata, event.ydata)
        elif event.button == 3:
            self._guard(self.undo_point)


def _wrap(line: str, width: int = 110) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(line, width)) or line


# --------------------------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------------------------


def add_explore_arguments(parser) -> None:
    """Add the arguments of ``stent-pymunk explore`` to an argparse (sub)parser."""
    parser.add_argument(
        "scene", nargs="?", default=None, help="built-in scene name or scene .toml (default round)"
    )
    parser.add_argument("--out", help="folder the Save buttons write to (default out/explore)")
    parser.add_argument(
        "--steps-per-tick", type=int, help="simulation steps per redraw (default: adaptive)"
    )
    parser.add_argument(
        "--engine",
        default=DEFAULT_ENGINE,
        help=f"engine of the window (default {DEFAULT_ENGINE}; 'scene' keeps each scene's own)",
    )


def run_explore_command(args) -> int:
    """Run ``stent-pymunk explore`` from parsed arguments; returns the exit code."""
    return main(
        getattr(args, "scene", None),
        out_dir=getattr(args, "out", None),
        steps_per_tick=getattr(args, "steps_per_tick", None),
        engine=getattr(args, "engine", DEFAULT_ENGINE),
    )


def _interactive_backend() -> bool:
    """Whether matplotlib's current backend opens windows."""
    import matplotlib

    try:  # matplotlib >= 3.9
        from matplotlib.backends import BackendFilter, backend_registry

        interactive = backend_registry.list_builtin(BackendFilter.INTERACTIVE)
    except ImportError:  # pragma: no cover - older matplotlib
        from matplotlib import rcsetup

        interactive = rcsetup.interactive_bk
    name = matplotlib.get_backend().lower()
    return name in {b.lower() for b in interactive} or name.startswith("module://")


def main(
    scene_name_or_path: str | None = None,
    *,
    out_dir: str | Path | None = None,
    steps_per_tick: int | None = None,
    engine: str | None = DEFAULT_ENGINE,
) -> int:
    """Open the explore window on a scene and block in ``plt.show()``; 0, or 2 on bad input.

    Without a display (a non-interactive matplotlib backend such as Agg) it says so on one
    line and returns 2 instead of opening nothing.
    """
    import sys

    import matplotlib.pyplot as plt

    if not _interactive_backend():
        import matplotlib

        print(
            f"stent-pymunk: error: explore needs a display; matplotlib backend "
            f"{matplotlib.get_backend()!r} is not interactive (set DISPLAY, or MPLBACKEND to "
            "e.g. TkAgg or QtAgg)",
            file=sys.stderr,
        )
        return 2
    try:
        scene = load_scene(scene_name_or_path or "round")
        explorer = Explorer(
            scene,
            out_dir=out_dir,
            steps_per_tick=steps_per_tick,
            engine=None if engine == "scene" else engine,
        )
    except InputError as exc:
        print(f"stent-pymunk: error: {exc}", file=sys.stderr)
        return 2
    try:
        explorer.fig.canvas.manager.set_window_title(f"stent-pymunk explore: {scene.name}")
    except AttributeError:
        pass
    plt.show()
    return 0
