"""Block factories: each returns a :class:`control.NonlinearIOSystem`.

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
   * - :func:`dynamic_surface_controller`, :func:`command_filtered_controller`,
       :func:`prescribed_performance_controller`, :func:`nussbaum_controller`
     - as the controller
     - as the controller (the field's designs with the paper's compensation;
       the filtered ones have filter states, the prescribed-performance one
       also gives ``funnel``)
   * - :func:`adaptive_laws`
     - ``tau[i]``, ``omega[i]``, ``z_rho``
     - ``a_hat[i]``, ``k_hat[i]``, ``a_hat_dot[i]``, ``k_hat_dot[i]``
   * - :func:`reference`
     - (none)
     - ``yr[k]``
   * - :func:`equations_block`
     - yours
     - yours, from sympy equations
   * - :func:`fmu_block`
     - the FMU's inputs
     - the FMU's outputs (a Model Exchange FMU from another tool)
"""

from typing import Any

from ..failures import PartialLoss as PartialLoss, Stuck as Stuck
from ._actuator_lag import actuator_lag as actuator_lag
from ._adaptive_laws import adaptive_laws as adaptive_laws
from ._equations import equations_block as equations_block
from ._failure_switch import failure_switch as failure_switch
from ._fmu_block import fmu_block as fmu_block
from ._plant import plant as plant
from ._reference import reference as reference
from .actuators import MODELS as ACTUATOR_MODELS
from .controllers import CONTROLLERS as CONTROLLERS

#: The factories found in :mod:`.actuators` and :mod:`.controllers`.
_FOUND = {fn.__name__: fn for fn in (*ACTUATOR_MODELS.values(), *CONTROLLERS.values())}

__all__ = sorted(["actuator_lag", "adaptive_laws", "equations_block", "failure_switch",
                  "fmu_block", "plant", "reference", *_FOUND]) + [
    "ACTUATOR_MODELS", "CONTROLLERS", "PartialLoss", "Stuck"]


def __getattr__(name: str) -> Any:
    """The actuator and controller factories, found in their folders."""
    try:
        return _FOUND[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
