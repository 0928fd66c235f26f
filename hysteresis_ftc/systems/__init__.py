"""Worked systems: the closed loop and the paper's Section 5 example."""

from . import paper as paper, zero_dynamics_example as zero_dynamics_example
from ._closed_loop import actuator_block as actuator_block, closed_loop as closed_loop
from ._parameters import apply_parameters as apply_parameters, loop_parameters as loop_parameters

__all__ = ["closed_loop", "actuator_block", "loop_parameters", "apply_parameters",
           "paper", "zero_dynamics_example"]
