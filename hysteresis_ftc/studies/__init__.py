"""Studies: importable functions first, command-line second."""

from . import metrics as metrics
from . import paper as paper
from . import sweep as sweep
from . import actuator_lag, adaptation_gain, case3_robustness, gain_readings
from . import sampled_data as sampled_data

__all__ = ["metrics", "paper", "sweep", "actuator_lag", "adaptation_gain",
           "case3_robustness", "gain_readings", "sampled_data"]
