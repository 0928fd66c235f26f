"""The paper's design with the sign-function robust term of [13]: a baseline."""

from __future__ import annotations

from typing import Any

import control as ct

from ... import gains as _gains
from ...declare import Param, check_name, check_values, factory
from ...design import StrictFeedbackModel
from ._design_block import JACOBIAN, MODEL, NAME, PARAMS, check_model, controller_block

__all__ = ["sign_robust_controller"]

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


@factory(ROBUST, before=[MODEL, NAME], after=[JACOBIAN])
def sign_robust_controller(model: StrictFeedbackModel, *, name: str = "controller",
                           c: Any = None, Gamma: Any = 1.0, K0: float = 1.0,
                           hysteresis_bound: float = 1.0, boundary_layer: float | None = None,
                           jacobian: str = "auto") -> ct.NonlinearIOSystem:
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
    model, name = check_model(caller, model), check_name(caller, name)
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
