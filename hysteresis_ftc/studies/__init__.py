"""Studies: importable functions first, command-line second."""

from . import metrics as metrics
from . import paper as paper
from . import sweep as sweep

__all__ = ["metrics", "paper", "sweep"]
