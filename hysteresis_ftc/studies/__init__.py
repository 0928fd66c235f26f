"""Studies: importable functions first, command line second.

* :mod:`~hysteresis_ftc.studies.paper` -- the paper's Cases 1-3, their
  figures and metrics (``hysteresis-ftc reproduce``);
* :mod:`~hysteresis_ftc.studies.sweep` -- the study engine: loops
  rebuilt by parameter name, designs (one at a time, grids, local, Morris,
  Sobol, FAST), engines (serial, joblib, Dask), results that survive
  interruption, study files (``hysteresis-ftc sweep``);
* :mod:`~hysteresis_ftc.studies.builtin` -- the built-in studies made with
  that engine;
* :mod:`~hysteresis_ftc.studies.metrics` -- the metrics of a response.

Subpackages and modules load when first used, so ``import hysteresis_ftc``
does not pay for the study engine's dependencies.
"""

import importlib

_SUBMODULES = ("builtin", "metrics", "paper", "sweep")

__all__ = list(_SUBMODULES)


def __getattr__(name):
    """The submodules, and the built-in studies' modules (``studies.actuator_lag``)."""
    if name in _SUBMODULES:
        module = importlib.import_module(f"{__name__}.{name}")
    elif not name.startswith("_"):
        try:
            module = getattr(importlib.import_module(f"{__name__}.builtin"), name)
        except AttributeError:
            raise AttributeError(
                f"module {__name__!r} has no attribute {name!r}") from None
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = module
    return module


def __dir__():
    from . import builtin

    return sorted(set(globals()) | set(__all__) | set(builtin.MODULES))
