"""fpjax: planning multi-robot collaborative fiber placement in JAX.

Stage 1 splits and orders the tool-paths among the AIRs (NSGA-II); Stage 2 plans their coordinated
poses. This package's top level holds the part model: the Instance and the built-in parts.
"""

__version__ = "0.1.0"

from fpjax.errors import InputError
from fpjax.instance import Instance, ToolPath, build_instance
from fpjax.instance_file import load_instance, save_instance
from fpjax.surfaces import curved_surface, dome
from fpjax.toolpaths import toolpaths_from_mesh

__all__ = [
    "InputError",
    "Instance",
    "ToolPath",
    "build_instance",
    "load_instance",
    "save_instance",
    "curved_surface",
    "dome",
    "toolpaths_from_mesh",
    "__version__",
]
