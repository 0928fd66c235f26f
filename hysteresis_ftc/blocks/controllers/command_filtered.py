"""Command-filtered backstepping with the paper's failure compensation."""

from __future__ import annotations

from typing import Any

import control as ct

from ... import gains as _gains
from ...declare import Param, check_name, check_values, factory
from ...design import StrictFeedbackModel, design_command_filtered
from ._design_block import JACOBIAN, MODEL, NAME, PARAMS, check_model, controller_block

__all__ = ["command_filtered_controller"]

_CALLER = "command_filtered_controller"

#: The second-order command filters' natural frequencies and dampings.
FILTERS = (
    Param("omega", "Natural frequencies ``omega_i`` (rad/s) of the second-order command "
          "filters ``x_c'' = -2 zeta_i omega_i x_c' - omega_i^2 (x_c - alpha_i)`` "
          "(Farrell et al., 2009), one per virtual control ``alpha_1 .. "
          "alpha_(rho-1)``; one float is broadcast. Fast against the loop "
          "(``omega_i >> c_i``).", low=0.0, closed="neither", kind="vector",
          size=lambda model: model.rho - 1, scalar_ok=True),
    Param("zeta", "Dampings ``zeta_i`` of the command filters (1 is critical "
          "damping); one float is broadcast.", low=0.0, closed="neither",
          kind="vector", size=lambda model: model.rho - 1, scalar_ok=True),
)


@factory((*PARAMS, *FILTERS), before=[MODEL, NAME], after=[
    ("gain", "HighGain or str", "The high-gain function ``exp(f(t))`` of (8); see "
     ":mod:`hysteresis_ftc.gains`."), JACOBIAN])
def command_filtered_controller(model: StrictFeedbackModel, *, name: str = "controller",
                                c: Any = None, Gamma: Any = 1.0, omega: Any = 500.0,
                                zeta: Any = 1.0, gain: Any = "bounded",
                                jacobian: str = "auto") -> ct.NonlinearIOSystem:
    """Command-filtered backstepping with the paper's failure compensation.

    After Farrell, Polycarpou, Sharma and Dong (2009): each virtual control
    ``alpha_i`` (``i < rho``) passes through a second-order command filter that
    gives the next command ``x_c`` and its rate at once, and compensating
    signals ``xi_i`` remove the filtering error from the errors the design
    adapts on: the compensated errors ``v_i = (x_i - x_i^c) - xi_i`` obey the
    ideal backstepping error equations whatever the filters do. The update laws
    (12)-(13) act on them (``tau_rho = sum_i phi_i v_i``), the last step keeps
    the three high-gain terms of (8) and the command is (11); see
    :func:`~hysteresis_ftc.design.design_command_filtered` for the equations.
    The filters start at rest at the virtual controls they filter (``x_c(0) =
    alpha(0)``, ``x_c'(0) = 0``, ``xi(0) = 0``), from the loop's initial state.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        States ``x_c[k]``, ``x_c_dot[k]`` (the command ``x_(k+2)^c`` and its
        rate) and ``xi_c[k]`` (``xi_(k+1)``), ``k = 0 .. rho - 2``. The inputs
        and outputs of :func:`backstepping_controller`; ``z[i]`` are the
        compensated errors ``v_i`` (``z[rho - 1]`` is ``x_rho - x_rho^c``).

    Examples
    --------
    >>> from hysteresis_ftc.blocks import command_filtered_controller
    >>> from hysteresis_ftc.systems import paper
    >>> ctrl = command_filtered_controller(paper.model(), c=60.0, Gamma=0.0005,
    ...                                    omega=500.0, zeta=1.0)
    >>> ctrl.state_labels
    ['x_c[0]', 'x_c_dot[0]', 'xi_c[0]']
    """
    model, name = check_model(_CALLER, model), check_name(_CALLER, name)
    values = check_values(_CALLER, (*PARAMS, *FILTERS),
                          dict(c=c, Gamma=Gamma, omega=omega, zeta=zeta), model)
    gain = _gains.by_name(gain, caller=_CALLER)
    return controller_block(
        model, name=name, factory=_CALLER, gain=gain, jacobian=jacobian,
        consts=[*values["c"], *values["Gamma"].reshape(-1), *values["omega"],
                *values["zeta"]],
        design=design_command_filtered(model), info=values)
