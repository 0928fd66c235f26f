"""First-order actuator bandwidth in front of the hysteresis."""

from __future__ import annotations

import control as ct
import numpy as np

from .. import _kernel as cg
from .._kernel import Kernel, Stage
from .._meta import attach
from .._validation import check_name, check_real

__all__ = ["actuator_lag"]

_CALLER = "actuator_lag"


def _symbolic_form():
    """``tau w' = uc - w`` for code generation: parameter tau."""
    (w,), (uc,), (tau,) = cg.state_symbols(1), cg.input_symbols(1), cg.param_symbols(1)
    return [w, (uc - w) / tau], [(uc - w) / tau]


def actuator_lag(*, name="lag", tau=0.01, w0=0.0):
    """First-order lag ``tau w' = uc - w`` (NOTES.md item 5).

    A physical alternative to the exact command derivative: the lag's
    output ``w`` and its derivative ``w_dot`` drive the Bouc-Wen actuator,
    and the loop tends to the exact-derivative loop as ``tau -> 0``.

    Parameters
    ----------
    name : str, default="lag"
    tau : float, > 0, default=0.01
        Time constant in seconds.
    w0 : float, default=0.0
        Initial output.

    Returns
    -------
    control.NonlinearIOSystem
        Input ``uc``; outputs ``w`` and ``w_dot``; state ``w``.
    """
    name = check_name(_CALLER, name)
    tau = check_real(_CALLER, "tau", tau, low=0.0, closed="neither")
    w0 = check_real(_CALLER, "w0", w0)

    def rate(t, xs, us):
        return [(us[0] - xs[0]) / tau]

    def state(t, xs, us):
        return [xs[0]]

    def update(t, x, u, params):
        return np.array(rate(t, x, u))

    def output(t, x, u, params):
        return np.array([x[0], (u[0] - x[0]) / tau])

    def jacobian(t, xs, us):
        return (np.array([[-1.0 / tau]]), np.array([[1.0 / tau]]),
                np.array([[1.0], [-1.0 / tau]]), np.array([[0.0], [1.0 / tau]]))

    kernel = Kernel(stages=(Stage((0,), (), state, state), Stage((1,), (0,), rate, rate)),
                    update=rate, jacobian=jacobian, name=name,
                    derivative_outputs=(1,),
                    symbolic=cg.Symbolic(key=("actuator_lag",), params=(tau,),
                                         build=_symbolic_form))
    sys = ct.nlsys(update, output, name=name, inputs=["uc"],
                   outputs=["w", "w_dot"], states=["w"])
    return attach(sys, factory="actuator_lag", x0=[w0], kernel=kernel,
                  params=dict(tau=tau, w0=w0))
