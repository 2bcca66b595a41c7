"""Quasi-static solve by dynamic relaxation: the pieces both engines share.

A sizing run needs only the final pose, the static equilibrium of the ring model, which
does not depend on the masses or the dampers. Dynamic relaxation ([Underwood1983],
[Papadrakakis1981], [Barnes1999]) finds it with an explicit pseudo-dynamic iteration whose
masses and damping are chosen for speed, not physics:

* **Mass scaling** (:func:`relaxation_masses`): node ``i`` gets the fictitious mass
  ``m_i = S dt^2 G_i / 4`` with ``G_i`` the Gershgorin bound of its row of the stiffness
  matrix (``4 k_edge + 16 k_ang / L^2 + k_tissue``, the bound of eq. 4.8 in
  :func:`.reference.stability_dt`) and a safety factor ``S`` = :data:`MASS_SAFETY`, so that
  every node has the same stable step ``dt`` ([Underwood1983], eq. 26: central differences
  are stable for ``omega dt <= 2``, and ``omega_i^2 <= G_i / m_i = 4 / (S dt^2)``).
  The step is then a fixed pseudo-time :data:`DT`, and the number of steps to converge
  grows with the square root of the stiffness matrix's condition number (about ``N``
  for a ring of ``N`` nodes), not with the physical step's ``N^-3.9``.
* **Kinetic damping** (:class:`KineticDamper`, [Barnes1999] section 3): no viscous
  damping; the kinetic energy is watched every step and all velocities are set to zero
  when it passes a peak (the pose is then near a minimum of the energy along the path).
* **Convergence on the residual force** (:func:`.equilibrium.residual`), relative to the
  largest spring force, checked every :data:`CHECK_EVERY` steps, below :data:`TOL`; not on
  a speed threshold.
* **A step-length cap**: contacts are found after each step, so no node may move more than
  a fraction of the contact thickness (pymunk) or of an edge (reference engine) in one
  step; faster steps are scaled down (all velocities by one factor), which changes the
  path only.
"""

from __future__ import annotations

import numpy as np

from ..geometry import edge_lengths
from .model import Ring

__all__ = [
    "DT",
    "MASS_SAFETY",
    "TOL",
    "CHECK_EVERY",
    "MAX_STEPS",
    "QS_TOL",
    "QS_MAX_ITER",
    "QS_MAX_STEPS",
    "QS_STEPS_NODES",
    "qs_max_steps",
    "CAP_GAP",
    "JOINT_ERROR_BIAS",
    "FULL_CHECK_EVERY",
    "SEGMENT_TOLERANCE",
    "ITERATIONS",
    "TISSUE_ARM_FACTOR",
    "gershgorin",
    "relaxation_masses",
    "KineticDamper",
]

#: Pseudo time step of the relaxation, s (a fixed number: the masses are scaled to it).
DT = 1.0
#: Safety factor on the fictitious masses (``omega dt <= 2 / sqrt(S)``).
MASS_SAFETY = 2.0
#: Convergence tolerance on the relative residual force (the ``balanced`` preset's).
TOL = 2e-3
#: Residual tolerance of the quasi-static solve per quality preset (both engines):
#: ``fast`` and ``balanced`` are the sizing solves, ``accurate`` the tight one.
QS_TOL: dict[str, float] = {"fast": 5e-3, "balanced": TOL, "accurate": 1e-5}
#: Pseudo-time steps after which the pymunk engine's relaxation stops, per preset, up to
#: :data:`QS_STEPS_NODES` nodes (:func:`qs_max_steps` above).
QS_MAX_STEPS: dict[str, int] = {"fast": 5_000, "balanced": 10_000, "accurate": 20_000}
#: Node count (both rings) up to which :data:`QS_MAX_STEPS` holds as it is.
QS_STEPS_NODES = 250


def qs_max_steps(quality: str, n_nodes: int) -> int:
    """Step budget of the pymunk relaxation: :data:`QS_MAX_STEPS` times ``(N / 250)^2`` above 250.

    The steps to convergence grow as ``N^2`` at large ``N`` (``benchmarks/scaling.py``, round
    scene, hard tissue, ``balanced``: 3344 steps at 250 nodes, 13184 at 500, which the fixed
    budget of 10000 cut off), as kinetic damping's do for a bending-dominated chain
    ([Barnes1999]: steps ~ the square root of the stiffness matrix's condition number).
    """
    return int(QS_MAX_STEPS[quality] * max(1.0, n_nodes / QS_STEPS_NODES) ** 2)


#: ``Constraint.error_bias`` of the pymunk relaxation: the fraction of a joint's error left
#: after one pseudo step (``dt = 1``).
JOINT_ERROR_BIAS = 0.5
#: Steps between two unconditional residual checks of the pymunk engine's relaxation.
FULL_CHECK_EVERY = 200
#: Contact segments of the pymunk relaxation are re-set when their length moved by more
#: than this many segment radii (``pymunk_engine._Segments``).
SEGMENT_TOLERANCE = 0.1
#: ``space.iterations`` of the pymunk relaxation (pymunk's default is 10).
ITERATIONS = 50
#: Tissue-spring anchors of the pymunk relaxation sit this many ring circumferences away
#: (the dynamic runs' ``adapter.TISSUE_ARM_FACTOR`` is 100).
TISSUE_ARM_FACTOR = 1e4
#: Largest node displacement of a relaxation step in the pymunk engine, as a fraction of
#: its contact thickness ``r_s + r_w`` (no continuous collision detection).
CAP_GAP = 0.5
#: Newton iterations of the reference engine's quasi-static solve per preset.
QS_MAX_ITER: dict[str, int] = {"fast": 600, "balanced": 600, "accurate": 800}
#: Steps between two residual checks.
CHECK_EVERY = 20
#: Steps after which an unconverged relaxation stops (status ``time_limit``).
MAX_STEPS = 20_000


def gershgorin(ring: Ring) -> np.ndarray:
    """Gershgorin bound of every node's stiffness row, mN/mm (the eq. 4.8 ``K``)."""
    L_init = edge_lengths(ring.init_xy)
    L = np.minimum(np.minimum(L_init, np.roll(L_init, 1)), ring.rest_length)
    L = np.minimum(L, np.roll(ring.rest_length, 1))
    k_e = np.maximum(ring.k_edge, np.roll(ring.k_edge, 1))
    return 4 * k_e + 16 * ring.k_ang / L**2 + ring.k_tissue


def relaxation_masses(ring: Ring, dt: float = DT, contact_g: float = 0.0) -> np.ndarray:
    """Fictitious node masses ``S dt^2 max(G_i, G_c) / 4``, kg (module docstring).

    ``contact_g`` is the largest Gershgorin bound of the other ring: a node in contact is
    tied to the other ring's nodes, so it must be as heavy as they are for the coupled
    pair to keep the common stable step. A node without stiffness gets 1.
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
