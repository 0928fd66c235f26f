"""Initial states by name instead of by index."""

from __future__ import annotations

from typing import Any

import control as ct
import numpy as np

from ..codegen import CompiledLoop
from ..declare import block_info, fail, kernel_of

__all__ = ["initial_state"]

_CALLER = "initial_state"


def _defaults(system):
    info = block_info(system)
    if info is not None and info.x0.size == system.nstates:
        return info.x0.copy()
    if isinstance(system, ct.InterconnectedSystem):
        return np.concatenate([_defaults(s) for s in system.syslist] or [np.zeros(0)])
    return np.zeros(system.nstates)


def initial_state(system: ct.NonlinearIOSystem,
                  values: dict[str, Any] | None = None) -> np.ndarray:
    """The initial state vector of ``system``, with values given by name.

    Defaults come from the blocks themselves (``x0`` of the plant,
    ``zeta0`` of each actuator, ``a_hat0`` and ``k_hat0`` of the update
    laws); ``values`` overrides any of them. In a loop without inputs, the
    memories of a memory block (the plays of a Prandtl-Ishlinskii
    actuator) are then projected at ``t = 0``, as
    :func:`~hysteresis_ftc.simulate` projects them when it starts: each
    memory is clamped to its play's band around the block's input at
    ``t = 0``, which is the play's own condition on its initial state and
    what python-control's integrators need of it
    (``control.input_output_response(loop, T, 0, X0=initial_state(loop))``
    is then the operator's, to the solver's tolerance).

    Parameters
    ----------
    system : control.NonlinearIOSystem
        A block or a block diagram built from the package's blocks.
    values : dict, optional
        Keys are state names, either as ``"block.state"`` (``"plant.x[0]"``,
        ``"actuator1.zeta"``), as a vector base name (``"adaptation.k_hat"``
        for all ``k_hat[i]``), or as the system's own state label
        (``"plant_x[0]"``). Values are floats, or sequences for a base name.

    Returns
    -------
    numpy.ndarray
        The state vector, ordered as ``system.state_labels``.

    Examples
    --------
    >>> from hysteresis_ftc import initial_state
    >>> from hysteresis_ftc.systems import paper
    >>> loop = paper.closed_loop_case(1)
    >>> x0 = initial_state(loop, {"plant.x": [0.3, 0.0], "adaptation.a_hat[0]": 1.5})
    """
    x0 = _defaults(system)
    if values is None:
        return _projected(system, x0)
    if not isinstance(values, dict):
        fail(_CALLER, "values", "a dict of state names to values", values, TypeError)
    labels = list(system.state_labels)
    index = {lab: i for i, lab in enumerate(labels)}
    sep = "_" if isinstance(system, ct.InterconnectedSystem) else None
    for key, value in values.items():
        if not isinstance(key, str):
            fail(_CALLER, "values", f"a dict whose keys are state names (a key is {key!r})",
                 values, TypeError)
        label = key
        if sep and "." in key:
            block, state = key.split(".", 1)
            label = f"{block}{sep}{state}"
        elif sep is None and "." in key:
            label = key.split(".", 1)[1]
        if label in index:
            targets = [index[label]]
        else:
            targets = [i for i, lab in enumerate(labels)
                       if lab.startswith(label + "[") and lab.endswith("]")]
        if not targets:
            fail(_CALLER, "values", f"a dict of the states of {system.name}; it names the "
                 f"state {key!r}, which {system.name} does not have. Its states are "
                 f"{labels}", values)
        vals = np.atleast_1d(np.asarray(value, dtype=float)) if not isinstance(
            value, (str, bytes)) else None
        if vals is None or vals.ndim != 1 or (vals.size != len(targets) and vals.size != 1):
            fail(_CALLER, "values", f"a dict whose value of {key!r} is {len(targets)} "
                 "float(s)", values)
        if not np.all(np.isfinite(vals)):
            fail(_CALLER, "values", f"a dict whose value of {key!r} is finite", values)
        x0[targets] = vals if vals.size == len(targets) else vals[0]
    return _projected(system, x0)


def _projected(system, x0):
    """``x0`` with the memories of a closed loop's memory blocks projected at ``t = 0``."""
    if not isinstance(system, ct.InterconnectedSystem) or system.ninputs:
        return x0
    if all(kernel_of(s).event is None for s in system.syslist):
        return x0
    plan = CompiledLoop(system, "python")
    return np.asarray(plan.memory(0.0, x0), dtype=float)
