"""Discretised model shared by both engines: rings of particles with their springs.

:func:`build_model` turns a :class:`~stent_pymunk.params.Scene` into two :class:`Ring`
records (stent and aorta) in engine units (mm, kg, s). This is where the report's
per-spring values (Table 5.1, at ``n_ref`` nodes) become per-spring values at the
scene's node counts, so that the ring's material properties do not depend on the mesh
(``docs/units.md``, "Mesh-independent scaling"):

=========================  ==================  ===========================================
quantity                   scales as           kept constant
=========================  ==================  ===========================================
edge stiffness ``k``        ``N / N_ref``       axial (hoop) rigidity ``EA = k L0``
edge damping ``b``          ``N / N_ref``       axial viscosity ``b L0``
angular stiffness           ``N / N_ref``       bending rigidity ``EI = k_ang L0``
angular damping             ``N / N_ref``       bending viscosity
node mass                   ``N_ref / N``       ring mass
tissue ``k`` and ``b``      ``N_ref / N``       support per unit wall length
=========================  ==================  ===========================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from .. import geometry as geo
from ..errors import InputError
from ..params import Scene, range_flags

__all__ = [
    "Ring",
    "Model",
    "build_model",
    "stent_rest_shape",
    "aorta_shape",
    "offset_outward",
    "continued",
    "SETTLE_FACTOR",
]


class EdgeForceLaw(Protocol):
    """What a ring's ``edge_law`` provides (:class:`EdgeLaw` is the one the model builds)."""

    def __call__(self, L: Any, /) -> Any:
        """Edge push ``T(L)``, mN, for edge lengths ``L`` (mm; scalar or array)."""

    def tangent(self, L: Any, /) -> Any:
        """``-dT/dL``, mN/mm."""

    def energy(self, L: Any, /) -> Any:
        """Elastic energy relative to the rest length, mN mm."""


@dataclass(frozen=True)
class Ring:
    """A closed ring of particles, engine units (mm, kg, s).

    Edge ``i`` joins node ``i`` to node ``i+1`` (mod n); angular spring ``i`` acts on the
    node triple ``(i-1, i, i+1)`` with its reaction on the middle node (report 4.1.2).
    All arrays have length ``n`` (``(n, 2)`` for coordinates, mm, world frame). Frozen:
    build a changed ring with ``dataclasses.replace``.
    """

    name: str
    init_xy: np.ndarray
    rest_xy: np.ndarray
    mass: np.ndarray
    rest_length: np.ndarray
    k_edge: np.ndarray
    b_edge: np.ndarray
    rest_turn: np.ndarray
    k_ang: np.ndarray
    b_ang: np.ndarray
    k_tissue: np.ndarray
    b_tissue: np.ndarray
    anchor_xy: np.ndarray
    rigid: bool = False
    #: Optional nonlinear edge law replacing ``k_edge (L0 - L)``: a callable mapping edge
    #: lengths (mm, numpy array) to the edge's push (mN; positive pushes its two nodes
    #: apart, as a compressed spring does), with a ``tangent(L)`` method giving ``-dT/dL``
    #: (mN/mm) for the stability bounds. Set from a stent pressure-diameter law (5.3).
    edge_law: EdgeForceLaw | None = None
    #: Internal pressure times slice height (mN/mm = N/m), acting outward on every edge
    #: along its normal, half on each end node (a lumen pressure; 0 = none).
    pressure_line_load: float = 0.0
    #: Tissue label per node (``engines/tissue.py``: ``'wall'``, ``'calcium'``,
    #: ``'thrombus'``); None: all wall.
    tissue: tuple[str, ...] | None = None
    #: Boolean per node: True for a node held fixed in place (calcium); None: none.
    fixed: np.ndarray | None = None
    #: The wall behind each node, mm: the node's place, except on thrombus, whose nodes sit
    #: on the layer's luminal surface; None without tissue.
    behind_xy: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of nodes."""
        return len(self.init_xy)

    @property
    def rest_circumference(self) -> float:
        """Sum of the rest lengths, mm."""
        return float(self.rest_length.sum())


@dataclass(frozen=True)
class Model:
    """Everything an engine needs to run a scene (engine-neutral; frozen).

    The time step is not here: each engine chooses its own from its stability bounds
    and ``quality``, or takes ``dt_user`` (checked against its bound unless
    ``stability_check == 'force'``) when its run starts.
    """

    stent: Ring
    aorta: Ring
    restitution: float
    response: str
    t_max: float
    settle_speed: float
    settle_hold: float
    record_every: float | None
    iterations: int
    bar_inertia: str = "point_masses"
    dt_user: float | None = None
    quality: str = "balanced"
    stability_check: str = "refuse"
    flags: tuple[str, ...] = ()
    #: ``'dynamic'`` (physical time, the report's chapter 4) or ``'quasi_static'`` (the
    #: static equilibrium, :mod:`.quasistatic`; the engines' runs: :data:`.solvers.RUNS`).
    solver: str = "dynamic"
    #: Stent self-contact between non-adjacent parts of the ring (:mod:`.selfcontact`).
    self_contact: bool = False


def check_user_dt(
    dt: float, bound: float, why: str, stability_check: str, flags: list[str]
) -> None:
    """A user step ``dt`` above ``bound`` (named by ``why``): InputError, or a flag if forced."""
    if dt <= bound:
        return
    msg = f"dt_s = {dt:g}: above {why}"
    if stability_check != "force":
        raise InputError(msg + "; lower dt_s, or set stability_check = 'force' to try")
    flags.append(msg + " (forced by stability_check = 'force')")


def aorta_shape(scene: Scene) -> np.ndarray:
    """The aorta wall of a scene as an ``(n, 2)`` counter-clockwise array, mm."""
    a = scene.aorta
    if a.shape != "points":
        kw = {k: getattr(a, f) for k, f in _SHAPE_FIELDS.get(a.shape, {}).items()}
        return geo.make(a.shape, a.circumference_mm, a.n_nodes, **kw)
    if a.points_mm is not None:  # in-memory polygon (no file)
        what = "aorta points_mm"
        xy = geo.validate_polygon(np.asarray(a.points_mm, dtype=float), what)
    elif not a.points_file:  # AortaSpec requires points_file or points_mm
        raise InputError("aorta points_file = None: shape = 'points' needs a file or points_mm")
    else:
        what, path = "aorta points", Path(a.points_file)
        if not path.is_absolute() and scene.base_dir:
            path = Path(scene.base_dir) / path
        xy = geo.read_points(path)
    return geo.validate_polygon(geo.resample_closed(xy, a.n_nodes), what) if a.resample else xy


#: Aorta shape -> its generator's keywords -> the :class:`~stent_pymunk.params.AortaSpec` field.
_SHAPE_FIELDS: dict[str, dict[str, str]] = {
    "ellipse": {"axis_ratio": "axis_ratio"},
    "egg": {"asymmetry": "asymmetry"},
    "rectangle": {"aspect": "aspect"},
    "blob": {
        "height_mm": "blob_height_mm",
        "width_mm": "blob_width_mm",
        "angle_deg": "blob_angle_deg",
    },
}


def offset_outward(xy: np.ndarray, d: float) -> np.ndarray:
    """A counter-clockwise ring with every edge moved ``d`` mm outward (parallel offset).

    Vertex ``i`` moves to ``x_i + d (n_1 + n_2) / (1 + n_1 . n_2)``, ``n_1``, ``n_2`` the
    outward unit normals of its two edges: the point on both offset edge lines. Used to
    judge an engine's pose on its contact surface: the pymunk engine's stent centreline
    rests ``r_s + r_w`` inside the wall's, so its pose offset by that thickness is the
    zero-thickness geometry of the reference engine (``docs/pymunk_engine.md``).
    """
    xy = np.asarray(xy, dtype=float)
    if d == 0:
        return xy.copy()
    e = np.roll(xy, -1, axis=0) - xy
    n = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.hypot(e[:, 0], e[:, 1])[:, None]
    n_in = np.roll(n, 1, axis=0)  # normal of the edge ending at the vertex
    c = 1.0 + np.sum(n * n_in, axis=1)
    return np.asarray(xy + d * (n + n_in) / np.maximum(c, 1e-12)[:, None])


def continued(model: Model, stent_xy: np.ndarray, aorta_xy: np.ndarray) -> Model:
    """The quasi-static ``model`` started from another run's final pose (a warm start).

    ``stent_xy``, ``aorta_xy``: the final node positions, mm, of a run of the same rings (the
    same stent in the same section under other loads, e.g. the other end of the Ep range).
    Only the start (``init_xy``) changes; the rest shapes, the tissue anchors and the loads
    stay the model's, so the equilibrium the solver looks for is this model's: a
    continuation in the load ([Allgower1990]), not a change of the physics. Fixed (calcium)
    nodes and a rigid wall stay where they are. Raises ``InputError`` for a physical-time
    model (its start is the deployment, part of what it simulates) or poses of other rings.
    """
    if model.solver != "quasi_static":
        raise InputError(f"warm start: solver = {model.solver!r}; only 'quasi_static' runs")
    rings = []
    for ring, xy in ((model.stent, stent_xy), (model.aorta, aorta_xy)):
        a = np.asarray(xy, dtype=float)
        finite = bool(np.all(np.isfinite(a)))
        if a.shape != ring.init_xy.shape or not finite:
            raise InputError(
                f"warm start: {ring.name} pose of shape {a.shape}"
                f"{'' if finite else ', not finite'}; must be {ring.init_xy.shape}, finite"
            )
        if ring.rigid:
            a = ring.init_xy
        elif ring.fixed is not None:
            a = np.where(ring.fixed[:, None], ring.init_xy, a)
        rings.append(replace(ring, init_xy=a.copy()))
    return replace(model, stent=rings[0], aorta=rings[1])


def stent_rest_shape(scene: Scene) -> np.ndarray:
    """The stent's rest (fully expanded) ring, centred at its centre, ``(n, 2)`` mm."""
    s = scene.stent
    kw = {"aspect": scene.aorta.aspect} if s.shape == "rectangle" else {}
    p = geo.make(s.shape, s.circumference_mm, s.n_nodes, **kw)
    p = p - geo.centroid(p)
    th = math.radians(s.angle_deg)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    return np.asarray(p @ rot.T + np.asarray(s.center_mm))


def _ring(
    name: str, init_xy: np.ndarray, rest_xy: np.ndarray, p: Any, kt: float, bt: float
) -> Ring:
    """A ring from the params' per-spring values of its side (``name``) at ``n_ref`` nodes."""
    m, k, b, ka, ba = (float(getattr(p, f"{q}_{name}_{u}")) for q, u in _SPRINGS)
    n_ref = getattr(p, f"n_ref_{name}")
    n = len(init_xy)
    s = n / n_ref  # mesh scaling factor, see the module docstring
    ones = np.ones(n)
    return Ring(
        name=name,
        init_xy=np.array(init_xy, dtype=float),
        rest_xy=np.array(rest_xy, dtype=float),
        mass=ones * m / s,
        rest_length=geo.edge_lengths(rest_xy),
        k_edge=ones * k * s,
        b_edge=ones * b * s,
        rest_turn=geo.turning_angles(rest_xy),
        k_ang=ones * ka * s,
        b_ang=ones * ba * s,
        k_tissue=ones * kt / s,
        b_tissue=ones * bt / s,
        anchor_xy=np.array(init_xy, dtype=float),
    )


#: The params' per-spring fields of a ring side: ``{quantity}_{side}_{unit}``.
_SPRINGS = (
    ("m_particle", "kg"),
    ("k_linear", "N_per_m"),
    ("b_linear", "Ns_per_m"),
    ("k_angular", "mNmm_per_rad"),
    ("b_angular", "mNmm_s_per_rad"),
)


#: Quality presets: factor on the settle threshold (both engines). The study of
#: docs/performance.md found the remaining error of 'accurate' on the blob scene to be
#: the stent still creeping at stop, not the step, so 'accurate' settles ten times tighter.
SETTLE_FACTOR = {"fast": 1.0, "balanced": 1.0, "accurate": 0.1}


class EdgeLaw:
    """A stent pressure-diameter law as the push of a ring edge (report 2.2, figure 2.2).

    Wraps :func:`stent_pymunk.laws.ring.edge_tension_from_pressure_law`: ``T(L) = P(D) D h / 2``
    with ``D = L / sin(pi/N)`` (Laplace's law for a thin ring), in mN, positive pushing the
    edge's nodes apart. :meth:`tangent` is ``-dT/dL`` (mN/mm) and :meth:`energy` the elastic
    energy ``int_L^L0 T dl`` (mN mm), tabulated once.
    """

    def __init__(self, law: Any, n_nodes: int, slice_height_mm: float, rest_length_mm: float):
        from ..laws.ring import edge_tension_from_pressure_law

        self.law = law
        self.n = int(n_nodes)
        self.h = float(slice_height_mm)
        self._t = edge_tension_from_pressure_law(law, self.n, self.h)
        self._s = math.sin(math.pi / self.n)
        self.L0 = float(rest_length_mm)
        # From length 0 (a collapsed edge must cost its energy, not be flat) to 3 L0; past
        # the table the energy goes on with the last push's slope.
        grid = np.linspace(0.0, 3.0 * self.L0, 10001)
        t = np.asarray(self._t(grid), dtype=float)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (t[1:] + t[:-1]) * np.diff(grid))])
        self._grid, self._cum = grid, cum - np.interp(self.L0, grid, cum)

    def __call__(self, L: Any) -> np.ndarray:
        """Edge push ``T(L)``, mN (vectorised)."""
        return np.asarray(self._t(L))

    def tangent(self, L: Any) -> np.ndarray:
        """``-dT/dL``, mN/mm: the edge's tangent stiffness (vectorised)."""
        return self.linear(L)[1]

    def linear(self, L: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(T(L), -dT/dL)``, mN and mN/mm, from one evaluation of the law (vectorised).

        ``T[mN] = P[Pa] D[mm] h[mm] / 2 * 1e-3`` and ``dD/dL = 1 / sin(pi/N)``.
        """
        d = np.asarray(L, dtype=float) / self._s
        p, dp = self.law._hermite(d)  # a StentPressureLaw: P and dP/dD in one segment search
        c = self.h / 2 * 1e-3
        return p * d * c, -(dp * d + p) * c / self._s

    def energy(self, L: Any) -> np.ndarray:
        """Elastic energy of edges of length ``L`` relative to the rest length, mN mm."""
        L = np.asarray(L, dtype=float)
        far = np.maximum(L - self._grid[-1], 0.0) * self._t(self._grid[-1])
        return np.asarray(-np.interp(L, self._grid, self._cum) - far)


def _stent_law(scene: Scene) -> Any:
    """The stent's pressure-diameter law at its nominal diameter (``stent_law`` of the params)."""
    from ..laws.stent import StentPressureLaw, default_stent_law

    p = scene.params
    d_nom = scene.stent.circumference_mm / math.pi
    if p.stent_law == "points" and p.stent_law_points is not None:
        pts = p.stent_law_points
        return StentPressureLaw(
            tuple(x * d_nom for x, _ in pts),
            tuple(q for _, q in pts),
            f"device curve (stent_law_points) at nominal {d_nom:g} mm",
        )
    return default_stent_law(d_nom)


def _apply_physiology(
    scene: Scene, stent: Ring, aorta: Ring, flags: list[str]
) -> tuple[Ring, Ring]:
    """Physiological / calibrated mode: ring constants from physical quantities.

    * ``aorta_ep_*``: the aorta's hoop edge stiffness from its pressure-strain modulus,
      ``k = Ep R h / L0`` (thin ring, Laplace; ``laws.ring.hoop_edge_stiffness_from_ep``).
    * ``stent_law = 'report'`` or ``'points'``: the stent's edges follow a pressure-diameter law
      (the report's Table 2.1 law with the shape of figure 2.2 scaled to the stent's nominal
      diameter, or the device's own curve); ``k_edge`` then holds the law's largest tangent
      stiffness, used by the stability bounds.
    * ``lumen_pressure_mmHg``: blood pressure on the aorta wall, as a line load ``P h``.
    * ``tissue_support_Pa_per_m``: the wall's tissue springs ``k_s L h`` per node
      (``laws.support.tissue_node_stiffness``, a Robin support [Moireau2012]).
    * ``damping = 'critical'``: the wall's tissue dampers ``b = 2 sqrt(k_r m)`` per node, with
      ``k_r = 4 k_edge sin^2(pi/N) + k_tissue`` the radial stiffness of the ring's uniform
      (breathing) mode: that mode is critically damped, the softer ones overdamped. Absolute
      dampers do not lower the zig-zag mode's stable step as edge dampers would.

    Returns the changed ``(stent, aorta)`` rings; ``flags`` gets a note per change.
    """
    from ..laws.ring import hoop_edge_stiffness_from_ep
    from ..laws.support import tissue_node_stiffness
    from ..units import mmhg_to_pa, pa_to_engine_pressure

    p = scene.params
    h = float(p.slice_height_mm)
    ep = p.aorta_ep_pa
    if ep is not None:
        r = geo.perimeter(aorta.rest_xy) / (2 * math.pi)
        k = hoop_edge_stiffness_from_ep(ep, r, aorta.n, h)
        aorta = replace(aorta, k_edge=np.full(aorta.n, k))
        flags.append(
            f"physiological mode: aorta hoop stiffness from Ep = {ep / 1e4:g} N/cm^2 "
            f"(k = {k:.4g} N/m per edge at {aorta.n} nodes, slice {h:g} mm)"
        )
    if p.stent_law in ("report", "points"):
        law = _stent_law(scene)
        L0 = float(stent.rest_length.mean())
        edge_law = EdgeLaw(law, stent.n, h, L0)
        lo = min(float(geo.edge_lengths(stent.init_xy).min()), L0)
        grid = np.linspace(0.9 * lo, 1.05 * L0, 400)
        stent = replace(
            stent, edge_law=edge_law, k_edge=np.full(stent.n, float(np.max(edge_law.tangent(grid))))
        )
        what = "the report's law" if p.stent_law == "report" else "the device's curve"
        flags.append(f"physiological mode: stent edges follow {what} ({law.source})")
        if p.stent_law == "report" and p.parameter_set == "calibrated":
            flags.append("uncalibrated device: generic stent law (no device radial-force curve)")
    if p.lumen_pressure_mmHg:
        q = pa_to_engine_pressure(mmhg_to_pa(p.lumen_pressure_mmHg)) * h
        aorta = replace(aorta, pressure_line_load=q)
    if p.tissue_support_Pa_per_m is not None:
        seg = geo.perimeter(aorta.rest_xy) / aorta.n
        kt = tissue_node_stiffness(p.tissue_support_Pa_per_m, seg, h)
        aorta = replace(aorta, k_tissue=np.full(aorta.n, kt))
        flags.append(
            f"calibrated mode: tissue support k_s = {p.tissue_support_Pa_per_m:g} Pa/m "
            f"(k = {kt:.4g} N/m per node)"
        )
    if p.damping == "critical":
        s2 = math.sin(math.pi / aorta.n) ** 2
        k_r = 4.0 * aorta.k_edge * s2 + aorta.k_tissue
        aorta = replace(aorta, b_tissue=2.0 * np.sqrt(k_r * aorta.mass))
    return stent, aorta


def build_model(scene: Scene) -> Model:
    """Discretise a scene into the stent and aorta rings (report 4.1.3, initial model).

    The aorta starts at rest in its given shape; the stent starts crimped on the catheter:
    its rest shape scaled down to ``crimped_diameter_mm`` around its centre, so that only
    its linear springs are loaded (the turning angles of a scaled polygon are unchanged).

    The model is engine-neutral: each engine checks a user's ``dt_s`` against its own
    stability bound, and chooses its step otherwise, when its run starts. Raises InputError if
    the crimped stent is not inside the aorta.
    """
    p = scene.params
    wall = aorta_shape(scene)
    rest = stent_rest_shape(scene)
    c = np.asarray(scene.stent.center_mm)
    scale = scene.stent.crimped_diameter_mm * math.pi / geo.perimeter(rest)
    crimped = c + (rest - c) * scale
    inside = geo.points_inside(crimped, wall)
    if not np.all(inside):
        i = int(np.argmin(inside))
        raise InputError(
            f"stent: placed outside the aorta (crimped node {i} at "
            f"{crimped[i].round(2).tolist()} mm is not inside the wall); move center_mm inside"
        )
    kt, bt = p.tissue_k_b
    stent = _ring("stent", crimped, rest, p, 0.0, 0.0)
    aorta = replace(_ring("aorta", wall, wall, p, kt, bt), rigid=scene.aorta.rigid)
    sim = scene.simulation
    flags = range_flags(p)
    stent, aorta = _apply_physiology(scene, stent, aorta, flags)
    if scene.aorta.tissue is not None or scene.aorta.tissue_arcs or scene.aorta.shape == "points":
        from .tissue import apply_tissue

        aorta = apply_tissue(scene, aorta, flags, offset_outward)
    return Model(
        stent=stent,
        aorta=aorta,
        restitution=float(p.restitution),
        response=sim.collision_response,
        t_max=float(sim.t_max_s),
        settle_speed=float(sim.settle_speed_mm_per_s) * SETTLE_FACTOR[sim.quality],
        settle_hold=float(sim.settle_hold_s),
        record_every=sim.record_every_s,
        iterations=int(sim.iterations),
        bar_inertia=p.bar_inertia,
        dt_user=sim.dt_s,
        quality=sim.quality,
        stability_check=sim.stability_check,
        flags=tuple(flags),
        solver=sim.solver,
        self_contact=bool(sim.self_contact),
    )
