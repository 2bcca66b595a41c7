"""Compatibility shim re-exporting the wall presets and the ring relations.

The wall presets moved to :mod:`stent_pymunk.laws.aorta` and the ring
relations to :mod:`stent_pymunk.laws.ring`. Import from there; this module only re-exports.
"""

from .laws.aorta import *  # noqa: F403
from .laws.aorta import __all__ as _a1
from .laws.ring import *  # noqa: F403
from .laws.ring import __all__ as _a2

__all__ = [*_a1, *_a2]
