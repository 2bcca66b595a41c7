"""The unrolled apposition map of a seal-zone run: angle around the wall vs distance down the neck.

matplotlib is imported inside the function only. Not for clinical use.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import _io
from .seal_zone import ANGLE_CONTACT, ANGLE_FOLD, ANGLE_GAP, ANGLE_NOT_ASSESSED, SealZoneRun

__all__ = ["MAP_AXES_RECT", "MAP_COLOURS", "save_seal_map_png"]

#: State -> RGB colour of the map (0-255).
MAP_COLOURS: dict[int, tuple[int, int, int]] = {
    ANGLE_NOT_ASSESSED: (160, 160, 160),
    ANGLE_CONTACT: (46, 160, 67),
    ANGLE_GAP: (214, 39, 40),
    ANGLE_FOLD: (118, 42, 131),
}
#: Position of the map axes in figure fractions ``(left, bottom, width, height)``; fixed so a
#: pixel of the PNG maps to an (angle, distance) pair.
MAP_AXES_RECT: tuple[float, float, float, float] = (0.11, 0.12, 0.57, 0.74)


def _rgb(state: int) -> tuple[float, float, float]:
    r, g, b = MAP_COLOURS[state]
    return (r / 255.0, g / 255.0, b / 255.0)


def save_seal_map_png(
    path: str | Path,
    run: SealZoneRun,
    *,
    title: str | None = None,
    dpi: float = 100.0,
    root: str | Path | None = None,
) -> Path:
    """Write the unrolled apposition map of ``run`` as a PNG.

    x is the angle around the wall, 0-360 degrees from the plane's ``e1`` axis; y is the
    distance below the proximal plane, mm, increasing downwards (proximal at the top). Slice
    ``k`` fills the band ``[s_k, s_k + step)`` (the seal-length convention: ``k`` sealed slices
    count ``k * step``). Cells are green (contact), red (gap), purple (fold) or grey (not
    assessed: the run failed). The longest sealed run is bracketed on the right with its
    length; the proximal seal length is given in the legend.

    - ``path``: Target PNG (written atomically through :mod:`stent_pymunk._io`).
    - ``title``: Heading; default names the stent diameter, engine and quality.
    - ``dpi``: Resolution (the figure is 7 x 5 inches).
    - ``root``: Folder the path must stay inside.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    states = sorted(MAP_COLOURS)
    cmap = ListedColormap([_rgb(s) for s in states])
    grid = np.searchsorted(states, run.angle_map)
    s0, step = run.proximal_s_mm, run.step_mm
    y_edges = np.concatenate([run.s_mm - s0, [run.s_mm[-1] - s0 + step]])
    x_edges = np.linspace(0.0, 360.0, run.n_bins + 1)

    fig = Figure(figsize=(7.0, 5.0), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes(MAP_AXES_RECT)
    ax.pcolormesh(x_edges, y_edges, grid, cmap=cmap, vmin=-0.5, vmax=len(states) - 0.5)
    ax.set_xlim(0.0, 360.0)
    ax.set_ylim(y_edges[-1], y_edges[0])
    ax.set_xticks(np.arange(0, 361, 45))
    ax.set_xlabel("angle around the wall (deg, from the plane's e1 axis)")
    ax.set_ylabel("distance below the proximal plane (mm)")
    if run.seal_start_s_mm is not None and run.seal_end_s_mm is not None:
        a, b = run.seal_start_s_mm - s0, run.seal_end_s_mm - s0 + step
        ax.annotate(
            "",
            xy=(1.03, a),
            xytext=(1.03, b),
            xycoords=("axes fraction", "data"),
            arrowprops={"arrowstyle": "<->", "color": "black", "lw": 1.5},
            annotation_clip=False,
        )
        ax.text(
            1.06,
            (a + b) / 2,
            f"seal\n{run.seal_length_mm:g} mm",
            transform=ax.get_yaxis_transform(),
            va="center",
            fontsize=9,
        )
        for y in (a, b):
            ax.axhline(y, color="black", lw=1.0, ls="--")
    handles = [
        Patch(color=_rgb(s), label=n)
        for s, n in (
            (ANGLE_CONTACT, "contact"),
            (ANGLE_GAP, "gap"),
            (ANGLE_FOLD, "fold"),
            (ANGLE_NOT_ASSESSED, "not assessed"),
        )
    ]
    fig.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(0.77, 0.86),
        fontsize=8,
        title=f"longest seal {run.seal_length_mm:g} mm\nfrom proximal "
        f"{run.proximal_seal_length_mm:g} mm",
        title_fontsize=8,
        frameon=False,
    )
    fig.suptitle(
        title
        or (
            f"seal zone, stent {run.stent_diameter_mm:g} mm ({run.engine}, {run.quality}"
            f"{'' if run.ep_kpa is None else f', Ep {run.ep_kpa:g} kPa'}), "
            f"slices every {step:g} mm\nNot for clinical use."
        ),
        fontsize=10,
    )
    return _io.savefig(fig, path, root=root, dpi=dpi)
