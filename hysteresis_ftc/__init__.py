"""hysteresis-ftc: adaptive compensation of unknown failures of hysteretic actuators.

A python-control toolbox implementing, and going beyond, "Asymptotic
Tracking Control for a Class of Nonlinear Systems with Unknown Failures of
Hysteretic Actuators": an adaptive backstepping controller with three
high-gain terms for strict-feedback plants whose actuators have Bouc-Wen
hysteresis and fail (partial loss of effectiveness, stuck, floating).
"""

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
    "simulate",
    "systems",
]
