"""Headless pictures of centerlines, landing planes and sections (matplotlib, Agg).

matplotlib is imported inside the functions only, so importing :mod:`stent_pymunk.anatomy`
stays cheap. Figures are built with :class:`matplotlib.figure.Figure` and an Agg canvas (no
pyplot state, no display needed). The ``figure_*`` functions return the figure, so tests
can inspect the artists; the ``save_*`` functions write a PNG and return its path.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from stent_pymunk.anatomy.mesh_io import Centerline, SurfaceMesh
from stent_pymunk.anatomy.sections import Section

__all__ = [
    "figure_centerline_3d",
    "save_centerline_png",
    "figure_section",
    "save_section_png",
]


def _new_figure(size_in: tuple[float, float], dpi: int):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size_in, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def figure_centerline_3d(
    centerline: Centerline,
    sections: Sequence[Section] = (),
    *,
    mesh: SurfaceMesh | None = None,
    n_surface_points: int = 3000,
    seed: int = 0,
    size_in: tuple[float, float] = (6.0, 6.0),
    dpi: int = 100,
):
    """3D view of the centerline, the section outlines and (optionally) surface points.

    Parameters
    ----------
    centerline : Centerline
        Drawn as a line (label ``"centerline"``).
    sections : sequence of Section
        Each outline is drawn closed in the world frame (label = section name or ``s=...``),
        with its origin marked.
    mesh : SurfaceMesh, optional
        A random subsample of ``n_surface_points`` vertices is scattered for context.
    n_surface_points : int
        Subsample size.
    seed : int
        Seed of the subsample (deterministic pictures).
    size_in : (float, float)
        Figure size, inches.
    dpi : int
        Resolution.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _new_figure(size_in, dpi)
    ax = fig.add_subplot(projection="3d")
    if mesh is not None and len(mesh.points):
        rng = np.random.default_rng(seed)
        k = min(n_surface_points, len(mesh.points))
        sub = mesh.points[rng.choice(len(mesh.points), size=k, replace=False)]
        ax.scatter(sub[:, 0], sub[:, 1], sub[:, 2], s=1, c="0.7", alpha=0.3, label="surface")
    p = centerline.points
    ax.plot(p[:, 0], p[:, 1], p[:, 2], "k-", lw=1.5, label="centerline")
    for sec in sections:
        w = sec.points_world_mm
        w = np.vstack([w, w[:1]])
        label = sec.name or (f"s={sec.s_mm:.1f} mm" if sec.s_mm is not None else "section")
        ax.plot(w[:, 0], w[:, 1], w[:, 2], "-", lw=2, label=label)
        o = sec.plane.origin
        ax.scatter([o[0]], [o[1]], [o[2]], s=20, c="r")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    lo, hi = p.min(axis=0), p.max(axis=0)
    c, r = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1.0)
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title("centerline and landing planes")
    return fig


def save_centerline_png(
    path: str | Path, centerline: Centerline, sections: Sequence[Section] = (), **kwargs
) -> Path:
    """Write :func:`figure_centerline_3d` to a PNG file and return its path."""
    fig = figure_centerline_3d(centerline, sections, **kwargs)
    p = Path(path)
    fig.savefig(p, format="png")
    return p


def figure_section(
    section: Section,
    *,
    size_in: tuple[float, float] = (5.0, 5.0),
    dpi: int = 100,
):
    """2D picture of one section polygon in its plane frame, with its metrics as text.

    The first line artist (label ``"section"``) holds the closed polygon: its data equal
    ``section.polygon_mm`` followed by the first vertex again.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _new_figure(size_in, dpi)
    ax = fig.add_subplot()
    poly = np.vstack([section.polygon_mm, section.polygon_mm[:1]])
    ax.plot(poly[:, 0], poly[:, 1], "b-", lw=1.5, label="section")
    ax.plot([0.0], [0.0], "r+", ms=10, label="centerline point")
    m = section.metrics
    cx, cy = m.centroid_mm
    ax.plot([cx], [cy], "kx", ms=6, label="centroid")
    ax.set_aspect("equal")
    ax.set_xlabel("u along e1 (mm)")
    ax.set_ylabel("v along e2 (mm)")
    title = section.name or "section"
    if section.s_mm is not None:
        title += f"  s = {section.s_mm:.1f} mm"
    ax.set_title(title)
    txt = (
        f"perimeter {m.perimeter_mm:.1f} mm\narea {m.area_mm2:.0f} mm²\n"
        f"D_area {m.diameter_area_eq_mm:.1f} mm\nD_perim {m.diameter_perimeter_eq_mm:.1f} mm\n"
        f"caliper {m.caliper_min_mm:.1f} / {m.caliper_max_mm:.1f} mm"
    )
    ax.text(0.02, 0.98, txt, transform=ax.transAxes, va="top", fontsize=8, family="monospace")
    ax.legend(loc="lower right", fontsize=7)
    ax.grid(True, lw=0.3)
    return fig


def save_section_png(path: str | Path, section: Section, **kwargs) -> Path:
    """Write :func:`figure_section` to a PNG file and return its path."""
    fig = figure_section(section, **kwargs)
    p = Path(path)
    fig.savefig(p, format="png")
    return p
