"""Studies: importable functions first, command-line second."""

from . import metrics as metrics
from . import paper as paper

__all__ = ["metrics", "paper"]
