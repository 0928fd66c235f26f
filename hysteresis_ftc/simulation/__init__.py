"""Simulation of closed loops: segments across failures, drivers, guards.

:func:`~hysteresis_ftc.simulate` integrates a loop segment by segment across the
instants its blocks declare, on SUNDIALS CVODE or ``solve_ivp`` (with the
fixed-step :class:`FixedStepRK4` among its methods), and raises
:class:`~hysteresis_ftc.SimulationError`, with the response so far, when a run stops.
:func:`~hysteresis_ftc.initial_state` reads a loop's initial state off its blocks.
"""

from ..errors import SimulationError as SimulationError
from ._budget import (
    available_memory as available_memory,
    format_bytes as format_bytes,
    grid_bytes as grid_bytes,
)
from ._initial_state import initial_state as initial_state
from ._memory import MemoryTrack as MemoryTrack
from ._rk4 import FixedStepRK4 as FixedStepRK4
from ._run import Outcome as Outcome, Run as Run, StepChecks as StepChecks
from ._simulate import (
    check_horizon as check_horizon,
    check_run_options as check_run_options,
    check_solver_options as check_solver_options,
    event_times as event_times,
    simulate as simulate,
)
from ._solver_names import (
    DRIVERS as DRIVERS,
    METHODS as METHODS,
    SCIPY_METHODS as SCIPY_METHODS,
    method_conflict as method_conflict,
)
from .drivers import DRIVERS as DRIVER_CLASSES, Driver as Driver
from .drivers.cvode import available as cvode_available

__all__ = ["simulate", "SimulationError", "initial_state", "event_times", "check_horizon",
           "check_solver_options", "check_run_options", "FixedStepRK4", "DRIVERS", "METHODS",
           "SCIPY_METHODS", "method_conflict", "cvode_available", "Driver", "DRIVER_CLASSES",
           "Run", "Outcome", "StepChecks", "MemoryTrack", "available_memory", "grid_bytes",
           "format_bytes"]
