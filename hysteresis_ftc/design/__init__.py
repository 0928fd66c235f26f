"""The plant class and the adaptive backstepping design derived for it.

:class:`~hysteresis_ftc.StrictFeedbackModel` declares the plant class (1) symbolically;
:func:`~hysteresis_ftc.design_backstepping` derives the tuning-function design (5)-(13)
for it as a straight-line :class:`Program`, once per model structure
(cached on disk under :func:`hysteresis_ftc.cache.cache_dir`).
"""

from ._backstepping import (
    VARIANTS as VARIANTS,
    BacksteppingDesign as BacksteppingDesign,
    Program as Program,
    design_backstepping as design_backstepping,
)
from ._model import BETA_FLOOR as BETA_FLOOR, StrictFeedbackModel as StrictFeedbackModel
from ._quantities import equation_of as equation_of

__all__ = ["StrictFeedbackModel", "BETA_FLOOR", "design_backstepping",
           "BacksteppingDesign", "Program", "VARIANTS", "equation_of"]
