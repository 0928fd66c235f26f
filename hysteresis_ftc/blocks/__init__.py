"""Block factories: each returns a ``control.NonlinearIOSystem``.

=============================  ==========================  ==================
factory                        inputs                      outputs
=============================  ==========================  ==================
:func:`bouc_wen_actuator`      ``uc``, ``uc_dot``          ``v``
:func:`actuator_lag`           ``uc``                      ``w``, ``w_dot``
:func:`failure_switch`         ``v``                       ``u``
:func:`plant`                  ``u[j]``                    ``x[i]``, ``xi[i]``, ``y``, ``x_dot[i]``, ``xi_dot[i]``
:func:`backstepping_controller` states, estimates, ``yr``  ``uc[j]``, ``uc_dot[j]``, ``z[i]``, ...
:func:`adaptive_laws`          ``tau``, ``omega``, ``z_rho``  ``a_hat``, ``k_hat`` and rates
:func:`reference`              (none)                      ``yr[k]``
=============================  ==========================  ==================
"""

from ._actuator_lag import actuator_lag as actuator_lag
from ._adaptive_laws import adaptive_laws as adaptive_laws
from ._bouc_wen import bouc_wen_actuator as bouc_wen_actuator
from ._controller import backstepping_controller as backstepping_controller
from ._failure_switch import failure_switch as failure_switch
from ._plant import plant as plant
from ._reference import reference as reference
from ..failures import PartialLoss as PartialLoss, Stuck as Stuck

__all__ = [
    "actuator_lag",
    "adaptive_laws",
    "backstepping_controller",
    "bouc_wen_actuator",
    "failure_switch",
    "plant",
    "reference",
    "PartialLoss",
    "Stuck",
]
