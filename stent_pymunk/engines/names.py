"""Engine names, quality presets and solvers: the one home of these facts.

A leaf module (it imports nothing), so that :mod:`stent_pymunk.params` can check a scene's
names without importing the engines package's registry.
"""

from __future__ import annotations

__all__ = ["ENGINES", "DEFAULT_ENGINE", "QUALITIES", "DEFAULT_QUALITY", "SOLVERS"]

#: Engine names, in the order a user sees them.
ENGINES: tuple[str, ...] = ("reference", "pymunk")
#: The engine of a scene that names none.
DEFAULT_ENGINE: str = "pymunk"
#: Quality presets (each engine maps them onto its own knobs: ``reference.DT_FRACTION``,
#: ``adapter.PRESETS``; the settle threshold factor ``model.SETTLE_FACTOR`` is shared).
QUALITIES: tuple[str, ...] = ("fast", "balanced", "accurate")
#: The quality of a scene that names none.
DEFAULT_QUALITY: str = "balanced"
#: Solvers: physical-time dynamics, or the static equilibrium by dynamic relaxation.
SOLVERS: tuple[str, ...] = ("dynamic", "quasi_static")
