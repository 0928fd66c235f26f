"""The controllers, one module each: the paper's and the baselines.

Each module builds one controller block for a
:class:`~hysteresis_ftc.StrictFeedbackModel` with the factory
``<module>_controller(model, *, name="controller", ...)``; the module's
name is the controller's name in study files (``model = "nominal"``). The
controllers derived from a design's program share one
block builder, so a baseline is a few lines.

* :mod:`~hysteresis_ftc.blocks.controllers.backstepping` -- the paper's
  controller, (5)-(11), with its three high-gain terms;
* :mod:`~hysteresis_ftc.blocks.controllers.nominal` -- adaptation off;
* :mod:`~hysteresis_ftc.blocks.controllers.no_high_gain` -- without the
  high-gain terms;
* :mod:`~hysteresis_ftc.blocks.controllers.sign_robust` -- the robust term
  ``-K(x) sign(z_rho)`` of the designs the paper contrasts itself with;

and the designs of the field beside the paper's, each with the paper's
failure compensation kept:

* :mod:`~hysteresis_ftc.blocks.controllers.dynamic_surface` -- first-order
  filters instead of the virtual controls' derivatives;
* :mod:`~hysteresis_ftc.blocks.controllers.command_filtered` --
  second-order command filters and compensated errors;
* :mod:`~hysteresis_ftc.blocks.controllers.prescribed_performance` -- the
  error kept inside a decaying funnel;
* :mod:`~hysteresis_ftc.blocks.controllers.nussbaum` -- a Nussbaum gain for
  unknown control directions.

A new controller is a new module here (see the Controllers page of the
user guide).
"""

from typing import Any

from .._registry import discover as _discover, examples as _examples

#: The controller factories, by name (the module's name).
CONTROLLERS = _discover(__name__, __path__, "_controller")
_BY_NAME = {fn.__name__: fn for fn in CONTROLLERS.values()}
#: The keywords of a typical block of each, beyond the factory's defaults
#: (a module's ``EXAMPLE``).
EXAMPLES = _examples(__name__, list(CONTROLLERS))

__all__ = ["CONTROLLERS", "EXAMPLES", *sorted(fn.__name__ for fn in CONTROLLERS.values())]


def __getattr__(name: str) -> Any:
    """The factories of this folder's modules, by name."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
