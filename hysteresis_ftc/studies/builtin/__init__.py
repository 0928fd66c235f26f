"""The built-in studies: each a study file in ``specs/`` and a module.

A built-in study is a study file (``specs/<name>.toml``, runnable as
``hysteresis-ftc sweep <name>``) and, for most, a module of the same name
with its ``run(...)`` and ``plot(result)`` and the metric functions its file
names. :func:`names` lists them, :func:`describe` gives each one's line.
The modules load when first used.
"""

import importlib

from ._registry import (
    describe as describe,
    load_builtin as load_builtin,
    names as names,
    run_builtin as run_builtin,
    spec_path as spec_path,
)

MODULES = ("actuator_lag", "adaptation_gain", "case3_robustness", "controller_comparison",
           "gain_readings", "hysteresis_models", "sampled_data")

__all__ = ["describe", "load_builtin", "names", "run_builtin", "spec_path", *MODULES]


def __getattr__(name):
    if name in MODULES:
        module = importlib.import_module(f"{__name__}.{name}")
        globals()[name] = module
        return module
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(MODULES))
