"""hysteresis-ftc: adaptive compensation of unknown failures of hysteretic actuators.

A python-control toolbox implementing, and going beyond, "Asymptotic
Tracking Control for a Class of Nonlinear Systems with Unknown Failures of
Hysteretic Actuators": an adaptive backstepping controller with three
high-gain terms for strict-feedback plants whose actuators have Bouc-Wen
hysteresis and fail (partial loss of effectiveness, stuck, floating).

Every name of the package loads the first time it is used (module
``__getattr__``, PEP 562): ``import hysteresis_ftc`` itself imports none
of its dependencies, so a new process (a command, a study's worker) pays
for sympy, numba, pandas and the rest only when it needs them.
``hysteresis_ftc.simulate``, ``hysteresis_ftc.systems`` and
``hysteresis_ftc.studies.paper`` all work after a bare
``import hysteresis_ftc``, as ``from hysteresis_ftc import simulate`` does.
"""

import importlib as _importlib

#: The package's names, by the module that defines them; loaded when first used.
_NAMES = {
    "StrictFeedbackModel": ".design",
    "BacksteppingDesign": ".design",
    "design_backstepping": ".design",
    "AlgebraicLoopError": ".codegen",
    "compile_loop": ".codegen",
    "initial_state": ".simulation",
    "SimulationError": ".simulation",
    "simulate": ".simulation",
}

#: Subpackages and modules loaded when first used.
_LAZY = ("blocks", "cache", "cli", "codegen", "declare", "design", "errors", "failures",
         "fmi", "gains", "iss", "sensing", "simulation", "studies", "systems")

__all__ = sorted([*_NAMES, *_LAZY])


def _package_version():
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("hysteresis-ftc")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "0+unknown"


def __getattr__(name):
    """The package's names and subpackages, imported when first used."""
    if name in _NAMES:
        value = getattr(_importlib.import_module(_NAMES[name], __name__), name)
    elif name == "__version__":
        value = _package_version()
    elif name in _LAZY:
        value = _importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__) | {"__version__"})
