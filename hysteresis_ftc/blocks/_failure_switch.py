"""Actuator failure switch, the failure model (3) with Remark 1."""

from __future__ import annotations

import control as ct
import numpy as np
import sympy as sp

from .. import _kernel as cg
from .._kernel import Kernel, Stage
from .._meta import attach
from .._validation import check_name
from ..failures import check_failure

__all__ = ["failure_switch"]

_CALLER = "failure_switch"


def _symbolic_form():
    """(3) for code generation: parameters ``t_F`` (inf if healthy), rho, u_k."""
    (v,), (at, rho, uk) = cg.input_symbols(1), cg.param_symbols(3)
    return [sp.Piecewise((v, cg.T < at), (rho * v + uk, True))], None


def failure_switch(*, name="failure", failure=None):
    """Actuator failure switch: ``u = rho v + u_k`` after ``t_F`` (3).

    Parameters
    ----------
    name : str, default="failure"
    failure : None, PartialLoss or Stuck, default=None
        ``None`` is a healthy actuator (``u = v``). ``PartialLoss(at, rho)``
        gives ``u = rho v`` for ``t >= at``; ``Stuck(at, value)`` gives
        ``u = value`` for ``t >= at`` (``value = 0``: floating). One failure
        at most, never a recovery (Remark 1).

    Returns
    -------
    control.NonlinearIOSystem
        Input ``v``; output ``u``; no state. Its failure instant is a
        discontinuity that :func:`hysteresis_ftc.simulate` integrates across
        segment by segment.

    Examples
    --------
    >>> from hysteresis_ftc.blocks import failure_switch
    >>> from hysteresis_ftc.failures import Stuck
    >>> sw = failure_switch(name="failure1", failure=Stuck(at=3.0, value=45.0))
    >>> float(sw.output(2.9, [], [10.0])[0]), float(sw.output(3.0, [], [10.0])[0])
    (10.0, 45.0)
    """
    name = check_name(_CALLER, name)
    failure = check_failure(_CALLER, "failure", failure)
    if failure is None:
        at, rho, uk, events = np.inf, 1.0, 0.0, ()
    else:
        at, rho, uk = failure.at, failure.effectiveness, failure.stuck_value
        events = (at,)

    def u(t, xs, us):
        return [us[0]] if t < at else [rho * us[0] + uk]

    def u_vectorized(t, xs, us):
        return [np.where(t < at, us[0], rho * us[0] + uk)]

    def output(t, x, v, params):
        return np.array(u(t, x, v))

    def jacobian(t, xs, us):
        gain = 1.0 if t < at else rho
        return (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
                np.array([[gain]]))

    symbolic = cg.Symbolic(key=("failure_switch",), params=(at, rho, uk),
                           build=_symbolic_form)
    kernel = Kernel(stages=(Stage((0,), (0,), u, u_vectorized),), jacobian=jacobian,
                    name=name, symbolic=symbolic)
    sys = ct.nlsys(None, output, name=name, inputs=["v"], outputs=["u"])
    return attach(sys, factory="failure_switch", events=events, kernel=kernel,
                  params=dict(failure=failure))
