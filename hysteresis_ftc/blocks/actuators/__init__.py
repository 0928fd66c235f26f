"""The hysteresis models, one module each.

Each module declares one actuator model: its
:class:`~hysteresis_ftc.declare.Law` (parameters with their domains, ports
``uc`` and, if its law reads the command rate, ``uc_dot``, output ``v``,
equations) and the factory ``<module>_actuator`` that builds it. The
module's name is the model's name in study files (``model =
"backlash_like"``); a module whose factory requires keywords (no default)
gives a typical set as ``EXAMPLE``, with which the contract tests build it.
A new model is a new module here: it is then a name of
:mod:`hysteresis_ftc.blocks`, usable in
:func:`~hysteresis_ftc.systems.closed_loop`, study files, sensing, the API
reference and the contract tests, with no other file edited (see the
Extending page of the user guide).

* :mod:`~hysteresis_ftc.blocks.actuators.bouc_wen` -- the Bouc-Wen law (2);
* :mod:`~hysteresis_ftc.blocks.actuators.backlash_like` -- the backlash-like
  model of Su et al.;
* :mod:`~hysteresis_ftc.blocks.actuators.prandtl_ishlinskii` -- a weighted sum
  of play operators.
"""

from typing import Any

from .._registry import discover as _discover, examples as _examples

#: The actuator factories, by model name (the module's name).
MODELS = _discover(__name__, __path__, "_actuator")
_BY_NAME = {fn.__name__: fn for fn in MODELS.values()}
#: The keywords of a typical block of each, beyond the factory's defaults
#: (a module's ``EXAMPLE``).
EXAMPLES = _examples(__name__, list(MODELS))

__all__ = ["MODELS", "EXAMPLES", *sorted(fn.__name__ for fn in MODELS.values())]


def __getattr__(name: str) -> Any:
    """The factories of this folder's modules, by name."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
