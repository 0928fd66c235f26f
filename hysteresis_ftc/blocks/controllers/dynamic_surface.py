"""Dynamic surface control with the paper's failure compensation: first-order filters."""

from __future__ import annotations

from typing import Any

import control as ct
import numpy as np

from ... import gains as _gains
from ...declare import Param, check_name, check_values, factory
from ...design import StrictFeedbackModel, design_dynamic_surface
from ._design_block import JACOBIAN, MODEL, NAME, PARAMS, check_model, controller_block

__all__ = ["dynamic_surface_controller"]

_CALLER = "dynamic_surface_controller"

#: The filters' time constants.
FILTER = Param(
    "tau", "Time constants ``tau_1 .. tau_(rho-1)`` of the first-order filters "
    "``tau_i s_i' + s_i = alpha_i`` through which the virtual controls pass "
    "(Swaroop et al., 2000); one float is broadcast to every filter. Small "
    "against the loop's time scales (``1 / c_i``), so that the filtering error "
    "stays small.", low=0.0, closed="neither", kind="vector",
    size=lambda model: model.rho - 1, scalar_ok=True)


@factory((*PARAMS, FILTER), before=[MODEL, NAME], after=[
    ("gain", "HighGain or str", "The high-gain function ``exp(f(t))`` of (8); see "
     ":mod:`hysteresis_ftc.gains`."), JACOBIAN])
def dynamic_surface_controller(model: StrictFeedbackModel, *, name: str = "controller",
                               c: Any = None, Gamma: Any = 1.0, tau: Any = 0.005,
                               gain: Any = "bounded",
                               jacobian: str = "auto") -> ct.NonlinearIOSystem:
    """Dynamic surface control with the paper's failure compensation.

    After Swaroop, Hedrick, Yip and Gerdes (2000): the paper's design with the
    analytic derivatives of the virtual controls replaced by first-order
    filters: ``alpha_i`` (``i < rho``) passes through ``tau_i s_i' + s_i =
    alpha_i``, the next error is ``z_(i+1) = x_(i+1) - s_i`` and its target's
    derivative the filter's rate ``(alpha_i - s_i) / tau_i``. The regressors
    are the ``phi_i`` themselves (``tau_rho = sum_i phi_i z_i``); the last step
    keeps the three high-gain terms of (8), the command is (11) and the update
    laws (12)-(13) are unchanged (see
    :func:`~hysteresis_ftc.design.design_dynamic_surface` for the equations).
    The filters start at the virtual controls they filter, ``s_i(0) =
    alpha_i(0)``, which :func:`~hysteresis_ftc.systems.closed_loop` computes
    from the loop's initial state. No step differentiates an earlier one, so
    the design's program grows by the same few assignments per step.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        States ``s[i]``, the filters' outputs (``rho - 1`` of them). The
        inputs and outputs of :func:`backstepping_controller`; ``z[i]`` are
        the dynamic surfaces ``z_1 = x_1 - y_r``, ``z_i = x_i - s_(i-1)``.

    Examples
    --------
    >>> from hysteresis_ftc.blocks import dynamic_surface_controller
    >>> from hysteresis_ftc.systems import closed_loop, paper
    >>> ctrl = dynamic_surface_controller(paper.model(), c=60.0, Gamma=0.0005, tau=0.005)
    >>> ctrl.state_labels
    ['s[0]']
    >>> loop = closed_loop(paper.model(), controller=ctrl, **paper.TRUTH)
    """
    model, name = check_model(_CALLER, model), check_name(_CALLER, name)
    values = check_values(_CALLER, (*PARAMS, FILTER), dict(c=c, Gamma=Gamma, tau=tau),
                          model)
    gain = _gains.by_name(gain, caller=_CALLER)
    return controller_block(
        model, name=name, factory=_CALLER, gain=gain, jacobian=jacobian,
        consts=[*values["c"], *values["Gamma"].reshape(-1), *np.ravel(values["tau"])],
        design=design_dynamic_surface(model), info=values)
