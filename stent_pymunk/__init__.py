"""stent_pymunk: aortic stent-graft sizing for EVAR planning.

Static sizing criteria (report chapters 2-3) and a 2D simulation of a stent ring expanding
in an aorta cross-section (report chapter 4), with a numpy reference engine that follows
the report literally and a pymunk engine.
"""

from .errors import InputError, SimulationUnstable, StentPymunkError
from .params import AortaSpec, ModelParams, Scene, SimSettings, StentSpec
from .scenario import BUILTIN_SCENES, load_scene, scene_from_dict, scene_to_toml
from .simulation import SimulationResult, simulate, write_outputs

__all__ = [
    "BUILTIN_SCENES",
    "AortaSpec",
    "InputError",
    "ModelParams",
    "Scene",
    "SimSettings",
    "SimulationResult",
    "SimulationUnstable",
    "StentPymunkError",
    "StentSpec",
    "load_scene",
    "scene_from_dict",
    "scene_to_toml",
    "simulate",
    "write_outputs",
]

from ._version import __version__ as __version__
