"""The plant class and the adaptive backstepping designs derived for it.

:class:`~hysteresis_ftc.StrictFeedbackModel` declares the plant class (1) symbolically;
:func:`~hysteresis_ftc.design_backstepping` derives the tuning-function design (5)-(13)
for it as a straight-line :class:`Program`, once per model structure
(cached on disk under :func:`hysteresis_ftc.cache.cache_dir`). The designs
of the field beside the paper's are programs of the same kind, with the
paper's failure compensation kept: :func:`design_dynamic_surface`
(first-order filters instead of the virtual controls' derivatives),
:func:`design_command_filtered` (second-order filters and compensated
errors), :func:`design_prescribed_performance` (a funnel on the tracking
error) and :func:`design_nussbaum` (a Nussbaum gain for unknown control
directions).
"""

from ._backstepping import (
    VARIANTS as VARIANTS,
    BacksteppingDesign as BacksteppingDesign,
    Program as Program,
    design_backstepping as design_backstepping,
)
from ._command_filtered import design_command_filtered as design_command_filtered
from ._dynamic_surface import design_dynamic_surface as design_dynamic_surface
from ._model import (
    BETA_FLOOR as BETA_FLOOR,
    StrictFeedbackModel as StrictFeedbackModel,
    require_known_signs as require_known_signs,
)
from ._nussbaum import design_nussbaum as design_nussbaum, nussbaum_function as nussbaum_function
from ._prescribed_performance import (
    design_prescribed_performance as design_prescribed_performance,
    funnel_symbols as funnel_symbols,
)
from ._quantities import equation_of as equation_of

__all__ = ["StrictFeedbackModel", "BETA_FLOOR", "design_backstepping",
           "BacksteppingDesign", "Program", "VARIANTS", "equation_of", "require_known_signs",
           "design_dynamic_surface", "design_command_filtered",
           "design_prescribed_performance", "design_nussbaum", "nussbaum_function",
           "funnel_symbols"]
