"""Block factories: each returns a ``control.NonlinearIOSystem``.

.. list-table::
   :header-rows: 1

   * - factory
     - inputs
     - outputs
   * - :func:`bouc_wen_actuator`
     - ``uc``, ``uc_dot``
     - ``v``
   * - :func:`backlash_like_actuator`
     - ``uc``, ``uc_dot``
     - ``v``
   * - :func:`prandtl_ishlinskii_actuator`
     - ``uc``
     - ``v``
   * - :func:`actuator_lag`
     - ``uc``
     - ``w``, ``w_dot``
   * - :func:`failure_switch`
     - ``v``
     - ``u``
   * - :func:`plant`
     - ``u[j]``
     - ``x[i]``, ``xi[i]``, ``y``, ``x_dot[i]``, ``xi_dot[i]``
   * - :func:`backstepping_controller`
     - states, estimates and their rates, ``yr[k]``
     - ``uc[j]``, ``uc_dot[j]``, ``z[i]``, ``alpha_rho``, ``tau[i]``, ``omega[i]``
   * - :func:`nominal_controller`, :func:`no_high_gain_controller`,
       :func:`sign_robust_controller`
     - as the controller (the nominal one without estimates)
     - ``uc[j]``, ``uc_dot[j]``, ... (baselines; the nominal one gives no
       ``tau``, ``omega``)
   * - :func:`adaptive_laws`
     - ``tau[i]``, ``omega[i]``, ``z_rho``
     - ``a_hat[i]``, ``k_hat[i]``, ``a_hat_dot[i]``, ``k_hat_dot[i]``
   * - :func:`reference`
     - (none)
     - ``yr[k]``
   * - :func:`equations_block`
     - yours
     - yours, from sympy equations
"""

from ..failures import PartialLoss as PartialLoss, Stuck as Stuck
from ._actuator_lag import actuator_lag as actuator_lag
from ._adaptive_laws import adaptive_laws as adaptive_laws
from ._backlash_like import backlash_like_actuator as backlash_like_actuator
from ._baselines import (
    no_high_gain_controller as no_high_gain_controller,
    nominal_controller as nominal_controller,
    sign_robust_controller as sign_robust_controller,
)
from ._bouc_wen import bouc_wen_actuator as bouc_wen_actuator
from ._controller import backstepping_controller as backstepping_controller
from ._equations import equations_block as equations_block
from ._failure_switch import failure_switch as failure_switch
from ._plant import plant as plant
from ._prandtl_ishlinskii import prandtl_ishlinskii_actuator as prandtl_ishlinskii_actuator
from ._reference import reference as reference

__all__ = [
    "actuator_lag",
    "adaptive_laws",
    "backlash_like_actuator",
    "backstepping_controller",
    "bouc_wen_actuator",
    "equations_block",
    "failure_switch",
    "no_high_gain_controller",
    "nominal_controller",
    "plant",
    "prandtl_ishlinskii_actuator",
    "sign_robust_controller",
    "reference",
    "PartialLoss",
    "Stuck",
]
