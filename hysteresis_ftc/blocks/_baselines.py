"""Baseline controllers: the paper's design without one of its ingredients each.

The paper claims its compensation needs neither the sign function nor known
bounds of the control gains. These controllers, all derived from the same
program as :func:`backstepping_controller` (one module, since they differ
from it and from each other by a substitution or a last step only), let a
study measure what each ingredient buys:

* :func:`nominal_controller`: the same backstepping with adaptation off;
* :func:`no_high_gain_controller`: without the three high-gain terms of (8);
* :func:`sign_robust_controller`: the high-gain terms replaced by the robust
  term ``-K(x) sign(z_rho)`` of the designs the paper contrasts itself
  with, ``K`` built from the known bounds.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from .. import gains as _gains
from .._law import factory
from .._model import StrictFeedbackModel
from .._params import Param, check_values
from .._validation import check_name, fail
from ._controller import PARAMS, controller_block

__all__ = ["nominal_controller", "no_high_gain_controller", "sign_robust_controller",
           "ZERO_GAIN"]

#: ``g = 0``: the high-gain terms of (8) switched off. Built here because
#: :func:`hysteresis_ftc.gains.constant` refuses a gain of zero.
ZERO_GAIN = _gains.HighGain("zero", sp.Integer(0), True, False,
                            "no high-gain terms (g = 0)")

_MODEL = ("model", "StrictFeedbackModel", "The declared plant class.")
_NAME = ("name", "str", "Block name used in the interconnection.")
_JACOBIAN = ("jacobian", '{"auto", "symbolic", "differences"}',
             "How the block's Jacobian is formed; see :func:`backstepping_controller`.")


def _model(caller, model):
    if not isinstance(model, StrictFeedbackModel):
        fail(caller, "model", "a StrictFeedbackModel", model, TypeError)
    return model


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


@factory(NOMINAL, before=[_MODEL, _NAME], after=[
    ("gain", "HighGain or str", "The high-gain function of (8); see :mod:`hysteresis_ftc.gains`."),
    _JACOBIAN])
def nominal_controller(model, *, name="controller", c=None, a_hat0=None, k_hat0=None,
                       gain="bounded", jacobian="auto"):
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
    model, name = _model(caller, model), check_name(caller, name)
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


@factory(PARAMS, before=[_MODEL, _NAME], after=[_JACOBIAN])
def no_high_gain_controller(model, *, name="controller", c=None, Gamma=1.0,
                            jacobian="auto"):
    """The paper's adaptive backstepping without the three high-gain terms of (8).

    :func:`backstepping_controller` with the high-gain function ``g = 0``
    (:data:`ZERO_GAIN`): the last stabilising function keeps its adaptive
    and tuning-function terms but loses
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
    model, name = _model(caller, model), check_name(caller, name)
    values = check_values(caller, PARAMS, dict(c=c, Gamma=Gamma), model)
    return controller_block(model, name=name, factory=caller,
                            consts=[*values["c"], *values["Gamma"].reshape(-1)],
                            gain=ZERO_GAIN, jacobian=jacobian, info=values)


#: The robust controller's parameters.
ROBUST = PARAMS + (
    Param("K0", "Constant part ``K_0`` of the robust gain, against the disturbance "
          "``d`` and as a margin.", low=0.0),
    Param("hysteresis_bound", "The known bound ``H`` of ``|b_j mu_j2 zeta_j|``, the "
          "part of the hysteresis the nominal law does not cancel (Section 5: "
          "``b_j = mu_j2 = 1``, ``|zeta_j| <= 1``).", low=0.0),
    Param("boundary_layer", "The width ``epsilon`` of the boundary layer "
          "``sat(z_rho / epsilon)``; ``None`` is the pure sign.", low=0.0,
          closed="neither", optional=True, default_doc="None"),
)


@factory(ROBUST, before=[_MODEL, _NAME], after=[_JACOBIAN])
def sign_robust_controller(model, *, name="controller", c=None, Gamma=1.0, K0=1.0,
                           hysteresis_bound=1.0, boundary_layer=None, jacobian="auto"):
    """The paper's design with a discontinuous robust term instead of the high gain.

    The last stabilising function (8) loses its three high-gain terms and
    gets the robust term of the designs the paper contrasts itself with
    ([13]):

    .. math::

        -K(x)\\, \\mathrm{sign}(z_\\rho), \\qquad
        K(x) = K_0 + \\delta(x) + H \\sum_j |\\beta_j(x)|,

    built from the known bounds: ``delta`` of the modelling error, the
    ``beta_j`` and the hysteresis bound ``H``. No constant can dominate a
    growing ``beta_j`` (``beta_2 = exp(x_1)`` in Section 5): that is the
    paper's point against [13], and why ``K`` is a function of ``x``. With a
    ``boundary_layer`` ``epsilon``, ``sign(z_rho)`` becomes
    ``sat(z_rho / epsilon)``, as engineers use it. The adaptation and the
    failure compensation are the paper's.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        The ports of :func:`backstepping_controller`.

    Notes
    -----
    Without a boundary layer the command jumps whenever ``z_rho`` changes
    sign, so its rate is a Dirac impulse: ``uc_dot`` gives the rate between
    the jumps only, and :func:`~hysteresis_ftc.systems.closed_loop` refuses
    the loop unless a lag (``lag=tau``, a physical actuator bandwidth)
    stands between the command and every actuator that reads its rate.
    Simulate such a loop with a step limit: the sign makes the solver's
    steps as short as its tolerance allows.
    """
    caller = "sign_robust_controller"
    model, name = _model(caller, model), check_name(caller, name)
    values = check_values(caller, ROBUST, dict(c=c, Gamma=Gamma, K0=K0,
                                               hysteresis_bound=hysteresis_bound,
                                               boundary_layer=boundary_layer), model)
    eps = values["boundary_layer"]
    extra = [values["K0"], values["hysteresis_bound"]] + ([] if eps is None else [eps])
    gain = _gains.constant(1.0)  # unused: the robust variants have no g term
    return controller_block(model, name=name, factory=caller,
                            consts=[*values["c"], *values["Gamma"].reshape(-1), *extra],
                            gain=gain, jacobian=jacobian,
                            variant="sign" if eps is None else "saturation",
                            info={**values, "discontinuous": eps is None})
