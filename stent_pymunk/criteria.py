"""Compatibility shim re-exporting the static sizing and the stent law.

The static sizing moved to :mod:`stent_pymunk.sizing` and the stent law
to :mod:`stent_pymunk.laws.stent`. Import from there; this module only re-exports.
"""

from .laws.stent import *  # noqa: F403
from .laws.stent import __all__ as _a1
from .sizing.criteria import *  # noqa: F403
from .sizing.criteria import __all__ as _a2
from .sizing.formulas import *  # noqa: F403
from .sizing.formulas import __all__ as _a3
from .sizing.verdicts import *  # noqa: F403
from .sizing.verdicts import __all__ as _a4

__all__ = [*_a1, *_a2, *_a3, *_a4]
