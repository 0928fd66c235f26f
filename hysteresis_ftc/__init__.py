"""hysteresis-ftc: adaptive compensation of unknown failures of hysteretic actuators.

A python-control toolbox implementing, and going beyond, "Asymptotic
Tracking Control for a Class of Nonlinear Systems with Unknown Failures of
Hysteretic Actuators": an adaptive backstepping controller with three
high-gain terms for strict-feedback plants whose actuators have Bouc-Wen
hysteresis and fail (partial loss of effectiveness, stuck, floating).

The subpackages ``blocks``, ``failures``, ``gains``, ``iss`` and ``systems``
load with the package; ``studies`` and ``sensing`` (whose dependencies,
pandas, SALib, filterpy, are heavier) load the first time they are used, so
``hysteresis_ftc.studies.paper`` works after a bare ``import hysteresis_ftc``
without slowing it.
"""

import importlib as _importlib
from importlib.metadata import PackageNotFoundError, version as _version

from ._model import StrictFeedbackModel as StrictFeedbackModel
from ._design import (BacksteppingDesign as BacksteppingDesign,
                      design_backstepping as design_backstepping)
from ._compile import (AlgebraicLoopError as AlgebraicLoopError,
                       compile_loop as compile_loop)
from ._initial_state import initial_state as initial_state
from ._simulate import SimulationError as SimulationError, simulate as simulate
from . import blocks as blocks
from . import failures as failures
from . import gains as gains
from . import iss as iss
from . import systems as systems

try:
    __version__ = _version("hysteresis-ftc")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

#: Subpackages loaded when first used (module ``__getattr__``, PEP 562).
_LAZY = ("sensing", "studies")

__all__ = [
    "AlgebraicLoopError",
    "BacksteppingDesign",
    "SimulationError",
    "StrictFeedbackModel",
    "blocks",
    "compile_loop",
    "design_backstepping",
    "failures",
    "gains",
    "initial_state",
    "iss",
    "sensing",
    "simulate",
    "studies",
    "systems",
]


def __getattr__(name):
    """``hysteresis_ftc.studies`` and ``hysteresis_ftc.sensing``, imported when first used."""
    if name in _LAZY:
        module = _importlib.import_module(f"{__name__}.{name}")
        globals()[name] = module
        return module
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
