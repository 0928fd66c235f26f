"""Actuators and failures written in a study file, made into the toolbox's objects.

A study file names an actuator by its *model*, a factory of
:mod:`hysteresis_ftc.blocks` without the ``_actuator`` suffix (``"bouc_wen"``,
``"backlash_like"``, ``"prandtl_ishlinskii"``) or a ``"module:function"``
that makes a block, and gives the factory's keywords beside it::

    actuators = { model = "backlash_like", alpha = 1.0, c = 3.1635, B1 = 0.345 }

A failure is a table whose ``kind`` is a class of :mod:`hysteresis_ftc.failures`
with its fields (``{ kind = "Stuck", at = 3.0, value = 40.0 }``; a drifting
``rho`` is an expression of ``t`` in a string; an ``Intermittent`` holds its
``failure`` as a table), ``"none"`` is a healthy actuator, and an array of
tables is a sequence. The models and kinds are read from the packages, so a
new actuator model or failure class is usable here without a line added.
"""

from __future__ import annotations

import importlib

from ... import blocks, failures as _failures

__all__ = ["MODELS", "CONTROLLERS", "KINDS", "import_ref", "actuator_from_spec",
           "actuators_from_spec", "controller_from_spec", "failures_from_spec"]

#: Actuator models of the hysteresis library, by the name a study file uses
#: (the name of the model's module in :mod:`hysteresis_ftc.blocks.actuators`).
MODELS = blocks.ACTUATOR_MODELS
#: Controllers (the paper's and the baselines), by the name a study file uses
#: (the module's name in :mod:`hysteresis_ftc.blocks.controllers`).
CONTROLLERS = blocks.CONTROLLERS
#: Failure classes, by the name a study file uses (every class of
#: :mod:`hysteresis_ftc.failures`, found in its modules).
KINDS = _failures.KINDS


def import_ref(ref, what):
    """The object a ``"module:qualified.name"`` string names.

    Raises
    ------
    ValueError
        Saying that ``what`` (``"the metric function"``) cannot be imported.
    """
    mod, _, attr = ref.partition(":")
    try:
        obj = importlib.import_module(mod)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"{what} {ref!r} cannot be imported: {exc}") from exc
    return obj


def _factory(model):
    if isinstance(model, str) and model in MODELS:
        return MODELS[model]
    if isinstance(model, str) and ":" in model:
        return import_ref(model, "the actuator model")
    raise ValueError(f"the actuator model must be one of {sorted(MODELS)} or a "
                     f"'module:function' (a string); got {model!r}")


def actuator_from_spec(spec, j):
    """Actuator ``j`` (0-based) from a table ``{model = ..., <keywords>}``."""
    if not isinstance(spec, dict) or "model" not in spec:
        raise ValueError(f"an actuator must be a table with a 'model' key and the "
                         f"model's keywords; got {spec!r}")
    kwargs = {k: v for k, v in spec.items() if k != "model"}
    return _factory(spec["model"])(name=f"actuator{j + 1}", **kwargs)


def actuators_from_spec(spec, m):
    """The ``m`` actuators of one table (for all) or an array of ``m`` tables."""
    if isinstance(spec, dict):
        return [actuator_from_spec(spec, j) for j in range(m)]
    if not isinstance(spec, list) or len(spec) != m:
        raise ValueError(f"actuators must be a table or an array of m = {m} tables; "
                         f"got {spec!r}")
    return [actuator_from_spec(s, j) for j, s in enumerate(spec)]


def controller_from_spec(spec, model):
    """The controller block of a table ``{model = ..., <keywords>}``.

    ``model`` is a controller of :mod:`hysteresis_ftc.blocks` without its
    ``_controller`` suffix (``"backstepping"``, the paper's; ``"nominal"``,
    ``"no_high_gain"``, ``"sign_robust"``) or a ``"module:function"`` called
    with the plant model and ``name="controller"``.
    """
    if not isinstance(spec, dict) or "model" not in spec:
        raise ValueError(f"a controller must be a table with a 'model' key and the "
                         f"controller's keywords; got {spec!r}")
    kind = spec["model"]
    if isinstance(kind, str) and kind in CONTROLLERS:
        make = CONTROLLERS[kind]
    elif isinstance(kind, str) and ":" in kind:
        make = import_ref(kind, "the controller")
    else:
        raise ValueError(f"the controller must be one of {sorted(CONTROLLERS)} or a "
                         f"'module:function' (a string); got {kind!r}")
    kwargs = {k: v for k, v in spec.items() if k != "model"}
    return make(model, name="controller", **kwargs)


def _failure(spec):
    """One actuator's pattern: :func:`hysteresis_ftc.failures.from_spec`."""
    return _failures.from_spec(spec)


def failures_from_spec(spec, m):
    """The failure patterns of the ``m`` actuators from an array of ``m`` entries."""
    if not isinstance(spec, list) or len(spec) != m:
        raise ValueError(f"failures must be an array of m = {m} entries (\"none\", a "
                         f"failure table, or an array of them); got {spec!r}")
    return [_failure(s) for s in spec]
