"""The paper's adaptive backstepping without its high-gain terms: a baseline."""

from __future__ import annotations

from typing import Any

import control as ct
import sympy as sp

from ... import gains as _gains
from ...declare import check_name, check_values, factory
from ...design import StrictFeedbackModel
from ._design_block import JACOBIAN, MODEL, NAME, PARAMS, check_model, controller_block

__all__ = ["no_high_gain_controller", "ZERO_GAIN"]

#: ``g = 0``: the high-gain terms of (8) switched off. Built here because
#: :func:`hysteresis_ftc.gains.constant` refuses a gain of zero.
ZERO_GAIN = _gains.HighGain("zero", sp.Integer(0), True, False,
                            "no high-gain terms (g = 0)")

@factory(PARAMS, before=[MODEL, NAME], after=[JACOBIAN])
def no_high_gain_controller(model: StrictFeedbackModel, *, name: str = "controller",
                            c: Any = None, Gamma: Any = 1.0,
                            jacobian: str = "auto") -> ct.NonlinearIOSystem:
    """The paper's adaptive backstepping without the three high-gain terms of (8).

    :func:`backstepping_controller` with the high-gain function ``g = 0``
    (:data:`~hysteresis_ftc.blocks.controllers.no_high_gain.ZERO_GAIN`): the
    last stabilising function keeps its adaptive and tuning-function terms
    but loses
    ``-g (1 + delta^2 + sum_j beta_j^2) z_rho``, the paper's answer to the
    disturbance, the modelling error and the hysteresis. The update laws
    (12)-(13) stay.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        The ports of :func:`backstepping_controller`.
    """
    caller = "no_high_gain_controller"
    model, name = check_model(caller, model), check_name(caller, name)
    values = check_values(caller, PARAMS, dict(c=c, Gamma=Gamma), model)
    return controller_block(model, name=name, factory=caller,
                            consts=[*values["c"], *values["Gamma"].reshape(-1)],
                            gain=ZERO_GAIN, jacobian=jacobian, info=values)
