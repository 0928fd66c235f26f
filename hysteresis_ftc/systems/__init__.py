"""Worked systems: the closed loop and the paper's Section 5 example."""

from ._closed_loop import closed_loop as closed_loop
from . import paper as paper
from . import zero_dynamics_example as zero_dynamics_example

__all__ = ["closed_loop", "paper", "zero_dynamics_example"]
