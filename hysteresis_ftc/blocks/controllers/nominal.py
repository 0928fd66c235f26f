"""The paper's backstepping with adaptation off: a baseline."""

from __future__ import annotations

from typing import Any

import control as ct
import numpy as np

from ... import gains as _gains
from ...declare import Param, check_name, check_values, factory
from ...design import StrictFeedbackModel
from ._design_block import JACOBIAN, MODEL, NAME, PARAMS, check_model, controller_block

__all__ = ["nominal_controller"]

#: The nominal controller's parameters: the design gains and the frozen estimates.
NOMINAL = (
    PARAMS[0],
    Param("a_hat0", "The estimate ``a_hat``, frozen.", kind="vector",
          size=lambda model: model.q, fill=lambda model: np.zeros(model.q),
          default_doc="zeros"),
    Param("k_hat0", "The estimate ``k_hat = [k_1, k_21, ..., k_2m]``, frozen.",
          kind="vector", size=lambda model: model.m + 1,
          fill=lambda model: np.r_[1.0, np.zeros(model.m)], default_doc="[1, 0, ..., 0]"),
)


@factory(NOMINAL, before=[MODEL, NAME], after=[
    ("gain", "HighGain or str", "The high-gain function of (8); see :mod:`hysteresis_ftc.gains`."),
    JACOBIAN])
def nominal_controller(model: StrictFeedbackModel, *, name: str = "controller",
                       c: Any = None, a_hat0: Any = None, k_hat0: Any = None,
                       gain: Any = "bounded", jacobian: str = "auto") -> ct.NonlinearIOSystem:
    """The paper's backstepping with adaptation off: ``a_hat``, ``k_hat`` frozen.

    The design of :func:`backstepping_controller` with ``Gamma = 0``, so that
    the tuning functions carry no ``Gamma`` terms, and the estimates held at
    ``a_hat0`` and ``k_hat0`` with zero rates. The command (11) is then a
    fixed nonlinear feedback,

    .. math::

        u_{cj} = \\frac{\\mathrm{sign}(b_j)}{\\beta_j(x)}\\, k_0^T
                 [\\alpha_\\rho(x, \\hat a_0, t), \\beta_1, \\dots, \\beta_m]^T,

    with the high-gain terms of (8) kept. It is what adaptation buys: as
    ``Gamma`` and ``Gamma_k`` go to zero the paper's loop tends to this one.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        No state. Inputs ``x[i]``, ``xi[i]``, ``yr[k]`` and the rates
        ``x_dot[i]``, ``xi_dot[i]``; outputs ``uc[j]``, ``uc_dot[j]``,
        ``z[i]``, ``alpha_rho``. It gives no ``tau``, ``omega``, so
        :func:`~hysteresis_ftc.systems.closed_loop` wires no update laws.
    """
    caller = "nominal_controller"
    model, name = check_model(caller, model), check_name(caller, name)
    values = check_values(caller, NOMINAL, dict(c=c, a_hat0=a_hat0, k_hat0=k_hat0), model)
    gain = _gains.by_name(gain, caller=caller)
    rho, q, m = model.rho, model.q, model.m
    fixed = {f"a_hat[{i}]": v for i, v in enumerate(values["a_hat0"])}
    fixed.update({f"k_hat[{i}]": v for i, v in enumerate(values["k_hat0"])})
    fixed.update({f"a_hat_dot[{i}]": None for i in range(q)})
    fixed.update({f"k_hat_dot[{i}]": None for i in range(m + 1)})
    keep = list(range(2 * m + rho + 1))             # uc, uc_dot, z, alpha_rho
    return controller_block(model, name=name, factory=caller,
                            consts=[*values["c"], *np.zeros(q * q)], gain=gain,
                            jacobian=jacobian, fixed=fixed, keep=keep, info=values)
