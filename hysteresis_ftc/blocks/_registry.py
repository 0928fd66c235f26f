"""Block factories found by being in a folder: one module, one factory.

The folders :mod:`~hysteresis_ftc.blocks.actuators` and
:mod:`~hysteresis_ftc.blocks.controllers` hold one module per actuator
model or controller. :func:`discover` imports every public module of such
a folder and takes from it the factory named ``<module><suffix>``
(``bouc_wen`` -> ``bouc_wen_actuator``): adding a model is adding its
module, and it is then a name of :mod:`hysteresis_ftc.blocks`, a model a
study file names (``model = "bouc_wen"``), an entry of the API docs and
a case of the contract tests, with no other file edited.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from typing import Any

__all__ = ["discover", "examples"]


def discover(package: str, path: list[str], suffix: str) -> dict[str, Callable[..., Any]]:
    """``{name: factory}`` of the modules of a package, sorted by name.

    A module may also define ``EXAMPLE``, the keywords of a typical block
    beyond the factory's defaults (the required ones); see :func:`examples`.

    Parameters
    ----------
    package : str
        The package's name (its ``__name__``).
    path : list of str
        Its ``__path__``; each public module there (a name that does not
        start with ``_``) defines a factory ``<module name><suffix>``.
    suffix : str
        ``"_actuator"`` or ``"_controller"``.

    Raises
    ------
    ImportError
        Naming the module that lacks its factory.
    """
    found = {}
    for info in sorted(pkgutil.iter_modules(path), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{package}.{info.name}")
        fn = getattr(module, info.name + suffix, None)
        if not callable(fn):
            raise ImportError(
                f"the module {module.__name__} must define a factory named "
                f"{info.name + suffix!r} (a module of {package} is one "
                f"{suffix[1:]} and names its factory after itself)")
        found[info.name] = fn
    return found


def examples(package: str, names: list[str]) -> dict[str, dict[str, Any]]:
    """``{name: keywords}``: each module's ``EXAMPLE`` (``{}`` when it has none).

    The keywords make a typical block with the factory (the ones it requires
    and does not default), which the contract tests, the study-file and
    sensing tests build every found model with.
    """
    return {name: dict(getattr(importlib.import_module(f"{package}.{name}"), "EXAMPLE", {}))
            for name in names}
