"""Prescribed performance control: the paper's design inside a decaying funnel."""

from __future__ import annotations

from typing import Any

import control as ct
import numpy as np

from ... import gains as _gains
from ...declare import Constraint, Param, check_name, check_values, factory, fail
from ...design import StrictFeedbackModel, design_prescribed_performance
from ._design_block import JACOBIAN, MODEL, NAME, PARAMS, check_model, controller_block

__all__ = ["prescribed_performance_controller", "funnel"]

_CALLER = "prescribed_performance_controller"

#: The funnel ``rho(t) = (rho0 - rho_inf) exp(-l t) + rho_inf``.
FUNNEL = (
    Param("rho0", "The funnel's width at ``t = 0``; the loop's initial error "
          "``|y(0) - y_r(0)|`` must be below it.", low=0.0, closed="neither"),
    Param("rho_inf", "The funnel's final width: the bound ``|e| < rho_inf`` the "
          "design guarantees as ``t`` grows.", low=0.0, closed="neither"),
    Param("l", "The funnel's decay rate (1/s): ``rho`` reaches ``rho_inf + (rho0 - "
          "rho_inf) / e`` at ``t = 1 / l``.", low=0.0),
)

_WIDER = Constraint("rho0", "a float >= rho_inf = {rho_inf!r} (the funnel narrows)",
                    lambda v: v["rho0"] >= v["rho_inf"])


#: A typical block's keywords, a funnel narrowing to 0.01 (below the paper's floors):
#: ``prescribed_performance_controller(model, **EXAMPLE)``.
EXAMPLE = dict(rho0=1.0, rho_inf=0.01, l=1.0)


def funnel(t: Any, rho0: float, rho_inf: float, l: float) -> Any:  # noqa: E741
    """The funnel's half-width ``rho(t) = (rho0 - rho_inf) exp(-l t) + rho_inf``.

    Parameters
    ----------
    t : float or numpy.ndarray
    rho0, rho_inf, l : float

    Returns
    -------
    float or numpy.ndarray

    Examples
    --------
    >>> from hysteresis_ftc.blocks.controllers.prescribed_performance import funnel
    >>> funnel(0.0, 1.0, 0.01, 2.0), round(funnel(10.0, 1.0, 0.01, 2.0), 6)
    (1.0, 0.01)
    """
    width = (rho0 - rho_inf) * np.exp(-l * np.asarray(t, dtype=float)) + rho_inf
    return float(width) if np.ndim(width) == 0 else width


@factory((*PARAMS, *FUNNEL), before=[MODEL, NAME], after=[
    ("gain", "HighGain or str", "The high-gain function ``exp(f(t))`` of (8); see "
     ":mod:`hysteresis_ftc.gains`."), JACOBIAN])
def prescribed_performance_controller(model: StrictFeedbackModel, *,
                                      name: str = "controller", c: Any = None,
                                      Gamma: Any = 1.0, rho0: float, rho_inf: float,
                                      l: float, gain: Any = "bounded",  # noqa: E741
                                      jacobian: str = "auto") -> ct.NonlinearIOSystem:
    """Prescribed performance control with the paper's failure compensation.

    After Bechlioulis and Rovithakis (2008): the tracking error ``e = y - y_r``
    is kept inside the funnel ``-rho(t) < e(t) < rho(t)``, ``rho(t) = (rho0 -
    rho_inf) exp(-l t) + rho_inf``, by the paper's design taken on the
    transformed error ``epsilon = artanh(e / rho)``, which is finite exactly
    inside the funnel (see
    :func:`~hysteresis_ftc.design.design_prescribed_performance`). The
    transient after a failure and the final bound ``rho_inf`` are stated in
    advance instead of tuned; the high-gain terms of (8), the command (11) and
    the update laws (12)-(13) are the paper's. A loop whose initial error is
    outside the funnel (``|e(0)| >= rho0``) is refused by
    :func:`~hysteresis_ftc.systems.closed_loop`, naming ``rho0``; a run in
    which the error reaches the funnel's edge stops with a
    :class:`~hysteresis_ftc.SimulationError` (``epsilon`` is infinite there).

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        No state. The inputs and outputs of :func:`backstepping_controller`
        (``z[0]`` is ``epsilon``), and the output ``funnel``, ``rho(t)``,
        which :func:`~hysteresis_ftc.systems.closed_loop` gives as a loop
        output.

    Examples
    --------
    >>> from hysteresis_ftc.blocks import prescribed_performance_controller
    >>> from hysteresis_ftc.systems import paper
    >>> ctrl = prescribed_performance_controller(
    ...     paper.model(), c=60.0, Gamma=0.0005, rho0=1.0, rho_inf=0.01, l=1.0)
    >>> ctrl.output_labels[-1]
    'funnel'
    """
    model, name = check_model(_CALLER, model), check_name(_CALLER, name)
    values = check_values(_CALLER, (*PARAMS, *FUNNEL),
                          dict(c=c, Gamma=Gamma, rho0=rho0, rho_inf=rho_inf, l=l), model,
                          constraints=(_WIDER,))
    gain = _gains.by_name(gain, caller=_CALLER)
    width = values["rho0"]

    def check_start(start):
        """The funnel must hold the loop's initial error."""
        e0 = start.get("x[0]", 0.0) - start.get("yr[0]", 0.0)
        if not abs(e0) < width:
            fail(_CALLER, "rho0", f"a funnel that holds the loop's initial error: a "
                 f"float > |e(0)| = |y(0) - y_r(0)| = {abs(e0):.6g} (the error must start "
                 f"inside -rho(0) < e < rho(0))", width)

    return controller_block(
        model, name=name, factory=_CALLER, gain=gain, jacobian=jacobian,
        consts=[*values["c"], *values["Gamma"].reshape(-1), values["rho0"],
                values["rho_inf"], values["l"]],
        design=design_prescribed_performance(model), info=values, check_start=check_start)


