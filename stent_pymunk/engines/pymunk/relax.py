"""The pymunk engine's quasi-static solve: dynamic relaxation through ``Space.step``.

A sizing run needs only the final pose, the static equilibrium, which does not depend on
the masses or the dampers. Dynamic relaxation ([Underwood1983], [Papadrakakis1981],
[Barnes1999]) finds it with a pseudo-dynamic iteration whose masses and damping are chosen
for speed, not physics:

* **Mass scaling** (:func:`relaxation_masses`): node ``i`` gets ``m_i = S dt^2 G_i / 4``,
  ``G_i`` its Gershgorin bound (:func:`..particles.gershgorin`, the eq. 4.8 ``K``), ``S`` =
  :data:`MASS_SAFETY`, so every node has the stable step ``dt`` ([Underwood1983], eq. 26:
  central differences are stable for ``omega dt <= 2``, ``omega_i^2 <= 4 / (S dt^2)``). The
  steps to converge then grow with the square root of the condition number (about ``N``).
* **Kinetic damping** (:class:`KineticDamper`, [Barnes1999] section 3): no viscous
  damping; all velocities are set to zero when the kinetic energy passes a peak.
* A **velocity cap**: a step that would move a node more than :data:`CAP_GAP` of the
  contact thickness ``r_s + r_w`` is scaled down (pymunk has no continuous collision
  detection).
* Contacts by pymunk's own solver (inelastic), each on its own feature
  (:class:`.contacts.ContactFeatures`), so that pymunk's equilibrium is the one the residual
  checks; :data:`ITERATIONS` solver iterations (sequential impulses converge with the
  iteration count, [Catto2005]; 10 left a pseudo-equilibrium on stiff supported walls).
* **Convergence on the residual** (:func:`..equilibrium.residual` with the contact
  thickness) below the preset's :data:`..quasistatic.QS_TOL`, checked every
  :data:`FULL_CHECK_EVERY` steps and on every step after a kinetic reset whose net-force
  proxy ``max m |v| / dt`` (one step from rest, the velocity is the net force's impulse)
  is already below it; an unconverged run ends at :func:`qs_max_steps` (``time_limit``).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from pymunk.batch import BodyFields, Buffer, get_body_layout, get_space_bodies, set_space_bodies

from ..base import PymunkDiagnostics, RawRun
from ..equilibrium import Residual, residual
from ..model import Model, Ring
from ..particles import ParticleSystem, gershgorin
from ..quasistatic import QS_TOL, qs_flags
from . import adapter
from .contacts import ContactFeatures, check_sides
from .run import PymunkRun
from .space import STENT_TYPE, Segments

__all__ = ["PymunkRelaxRun", "relaxation_model", "relaxation_masses", "qs_max_steps", "start"]

#: Pseudo time step of the relaxation, s (a fixed number: the masses are scaled to it).
DT = 1.0
#: Safety factor on the fictitious masses (``omega dt <= 2 / sqrt(S)``).
MASS_SAFETY = 2.0
#: Pseudo-time steps after which the relaxation stops, per preset, up to
#: :data:`QS_STEPS_NODES` nodes (:func:`qs_max_steps` above).
QS_MAX_STEPS: dict[str, int] = {"fast": 5_000, "balanced": 10_000, "accurate": 20_000}
#: Node count (both rings) up to which :data:`QS_MAX_STEPS` holds as it is.
QS_STEPS_NODES = 250
#: ``Constraint.error_bias``: the fraction of a joint's error left after one pseudo step
#: (pymunk's default corrects 99.8 % per step here, which destabilised rings of 500 nodes:
#: energy growth, benchmarks/scaling.py).
JOINT_ERROR_BIAS = 0.5
#: Steps between two unconditional residual checks.
FULL_CHECK_EVERY = 200
#: Steps between two NaN checks (and five of them between two energy and side checks).
CHECK_EVERY = 20
#: Contact segments are re-set when their length moved by more than this many radii.
SEGMENT_TOLERANCE = 0.1
#: ``space.iterations`` of the relaxation (pymunk's default is 10).
ITERATIONS = 50
#: Tissue-spring anchors sit this many ring circumferences away (the dynamic runs'
#: ``adapter.TISSUE_ARM_FACTOR`` is 100): ``-k_t d`` is exact to ``|d| / arm``, 1e-7 for a
#: millimetre, where the default arm left a residual floor of about 1e-5 on hard tissue
#: (``docs/robustness.md``).
TISSUE_ARM_FACTOR = 1e4
#: Largest node displacement of a step, as a fraction of the contact thickness ``r_s + r_w``.
CAP_GAP = 0.5
_VW = BodyFields.VELOCITY | BodyFields.ANGULAR_VELOCITY


def qs_max_steps(quality: str, n_nodes: int) -> int:
    """Step budget: :data:`QS_MAX_STEPS` times ``(N / 250)^2`` above 250 nodes.

    The steps to convergence grow as ``N^2`` at large ``N`` (``benchmarks/scaling.py``: 3344
    steps at 250 nodes, 13184 at 500), as kinetic damping's do for a bending-dominated chain
    ([Barnes1999]: steps ~ the square root of the stiffness matrix's condition number).
    """
    return int(QS_MAX_STEPS[quality] * max(1.0, n_nodes / QS_STEPS_NODES) ** 2)


def relaxation_masses(ring: Ring, dt: float = DT, contact_g: float = 0.0) -> np.ndarray:
    """Fictitious node masses ``S dt^2 max(G_i, G_c) / 4``, kg (module docstring).

    ``contact_g``: the largest Gershgorin bound of the other ring (a node in contact must be
    as heavy as the nodes it is tied to). A node without stiffness gets 1.
    """
    gi = gershgorin(ring)
    if ring.fixed is not None:  # pinned (calcium, engines/tissue.py): as heavy as the heaviest,
        gi = np.where(ring.fixed, gi.max(), gi)  # for pymunk's pin and groove joints
    g = MASS_SAFETY * dt * dt * np.maximum(gi, contact_g) / 4.0
    return np.where(g > 0, g, 1.0)


class KineticDamper:
    """Kinetic damping: True from :meth:`peak` when the kinetic energy passed a maximum."""

    def __init__(self) -> None:
        self.last = 0.0
        self.resets = 0

    def peak(self, ke: float) -> bool:
        """Record this step's kinetic energy; True if it fell (zero the velocities then)."""
        if ke < self.last:
            self.last = 0.0
            self.resets += 1
            return True
        self.last = ke
        return False


def relaxation_model(model: Model) -> Model:
    """The model the relaxation steps: :func:`relaxation_masses`, no dampers, inelastic.

    pymunk's contacts are velocity constraints, so the masses need no contact term; the
    dampers do no work at rest. Stiffnesses, laws and loads are unchanged, so the static
    equilibrium is the model's.
    """
    rings = []
    for r in (model.stent, model.aorta):
        z = np.zeros(r.n)
        rings.append(replace(r, mass=relaxation_masses(r, DT), b_edge=z, b_ang=z, b_tissue=z))
    return replace(model, stent=rings[0], aorta=rings[1], response="nonrigid")


class PymunkRelaxRun(PymunkRun):
    """The space of :class:`.run.PymunkRun` on :func:`relaxation_model`, relaxed (module doc)."""

    tissue_arm = TISSUE_ARM_FACTOR

    def __init__(self, model: Model, flags: tuple[str, ...] = ()):
        self.source_model = model
        relaxed = relaxation_model(model)
        ds = adapter.dt_stable(relaxed)
        choice = adapter.DtChoice(
            DT, ds, math.inf, math.inf, "quasi-static (pseudo step)", [*flags]
        )
        super().__init__(relaxed, choice, adapter.Preset(1.0, segment_tolerance=SEGMENT_TOLERANCE))
        self.tol = QS_TOL[model.quality]
        self.n_max = qs_max_steps(model.quality, model.stent.n + model.aorta.n)
        self.done = False
        self.damper = KineticDamper()
        self.cap = CAP_GAP * self.contact_gap
        lay = get_body_layout(_VW)
        self._vbuf = Buffer()
        get_space_bodies(self.space, _VW, self._vbuf)
        self._vrec = np.frombuffer(self._vbuf.float_buf()).reshape(self.n_rows, -1).copy()
        self._ov, self._ow = lay[BodyFields.VELOCITY][0], lay[BodyFields.ANGULAR_VELOCITY][0]
        self._m2 = np.repeat(self.mass, 2)
        self._psys = ParticleSystem([model.stent, model.aorta])
        self._segs = Segments(self.rings, [SEGMENT_TOLERANCE * r.radius for r in self.rings], False)
        self._after_reset = False
        self._scale = residual(model, *self._split(self.p), self.contact_gap, self._psys).scale_mN

    def _configure_space(self) -> None:
        """The relaxation's space settings (module docstring), before the batch rows."""
        space = self.space
        space.iterations = ITERATIONS
        for con in space.constraints:
            con.error_bias = JOINT_ERROR_BIAS
        wall_xy = self.model.aorta.init_xy if self.rigid else None
        self._features = ContactFeatures(space, self.rings, wall_xy)
        if self._self_contact_begin is not None:  # the same feature rule on stent self-contact
            begin, pre = self._self_contact_begin, self._features.pre_solve
            space.on_collision(STENT_TYPE, STENT_TYPE, begin=begin, pre_solve=pre)

    def _set_velocities(self, v: np.ndarray, w: np.ndarray) -> None:
        rec = self._vrec
        rec[self.rows, self._ov : self._ov + 2] = v
        rec[self.rows, self._ow] = w
        self._vbuf.set_float_buf(rec.tobytes())
        set_space_bodies(self.space, _VW, self._vbuf)

    def _damp(self, v: np.ndarray, w: np.ndarray, v2: np.ndarray) -> tuple[np.ndarray, ...]:
        """Kinetic damping and the velocity cap of the step just taken; the speeds kept."""
        dt = self.dt
        ke = 0.5 * float(v2 @ self._m2 + (w * w) @ self.moment)
        if self.damper.peak(ke):
            self._after_reset = True
            v, w = np.zeros_like(v), np.zeros_like(w)
            self._set_velocities(v, w)
        elif 2.0 * float(v2.max()) * dt * dt > self.cap * self.cap:  # |v|^2 <= 2 max(v_i^2)
            s = float(np.sqrt(np.max(np.sum(v * v, axis=1)))) * dt
            self.max_step = max(self.max_step, s)
            if s > self.cap:
                v, w = v * (self.cap / s), w * (self.cap / s)
                self._set_velocities(v, w)
        return v, w

    def _one(self) -> None:
        """One relaxation step: only what the method needs per step (``docs/engines.md``).

        The lazy segment update, ``Space.step``, one batch read and the kinetic energy; the
        NaN, energy, side and residual checks every :data:`CHECK_EVERY` steps.
        """
        step, dt = self.steps + 1, self.dt
        self._advance(self.p, dt)
        self.steps = step
        p, v, ang, w = self._read()
        vf = v.ravel()
        v2 = vf * vf
        check = step % FULL_CHECK_EVERY == 0
        if self._after_reset:  # one step from rest: m v / dt is the net force (a proxy)
            self._after_reset = False
            proxy = float(np.sqrt(np.max(v2.reshape(-1, 2).sum(axis=1) * self._m2[::2] ** 2)))
            check |= proxy / dt <= self.tol * self._scale
        v, w = self._damp(v, w, v2)
        self.p, self.v, self.ang, self.w = p, v, ang, w
        if self.frames.every:
            self.frames.after(step, *self._split(p))
        if step % CHECK_EVERY == 0:
            self.guard.finite(step, p, v)
            if step % (CHECK_EVERY * 5) == 0:
                self.guard.energy_check(step)
                check_sides(*self._split(p), step * dt)
        if check and self._converged(step, p, v):
            self.status = "settled"
        self.done = self.status == "settled" or step >= self.n_max

    def _converged(self, step: int, p: np.ndarray, v: np.ndarray) -> bool:
        self.guard.finite(step, p, v)
        res = residual(self.source_model, *self._split(p), self.contact_gap, self._psys)
        self._scale = res.scale_mN
        return res.rel <= self.tol

    def _wall_force(self, res: Residual) -> np.ndarray:
        """The contact from the final residual's reactions (the relaxation has no window).

        The run's residual is on :func:`relaxation_model`, whose statics are the model's.
        """
        return res.wall_force_mN

    def finish(self) -> RawRun:
        """The record of the relaxation (see :class:`.base.Run`); contact from the reactions."""
        raw = super().finish()
        assert isinstance(raw.diagnostics, PymunkDiagnostics)  # made by the pymunk run
        diag = replace(raw.diagnostics, solver="quasi_static", kinetic_resets=self.damper.resets)
        return replace(raw, diagnostics=diag)


def start(model: Model, knobs: adapter.Preset | None = None) -> PymunkRelaxRun:
    """The quasi-static run (``knobs`` are the physical-time runs' and not used here)."""
    return PymunkRelaxRun(model, qs_flags(model.dt_user))
