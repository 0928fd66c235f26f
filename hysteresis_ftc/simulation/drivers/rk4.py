"""The classical Runge-Kutta method with a fixed step, as a driver.

A discontinuous controller (``sign(z_rho)``, the pure sign of
:func:`~hysteresis_ftc.blocks.sign_robust_controller`) switches at every
crossing of its surface; once the loop slides on it, a variable-step
method rejects every step that crosses the switch and stalls. A fixed
step ``h`` (``max_step``) is what a digital implementation of the sign
does anyway. ``simulate(method="RK4", max_step=h)`` takes this driver.
"""

from __future__ import annotations

from .solve_ivp import SolveIvpDriver

__all__ = ["Rk4Driver"]


class Rk4Driver(SolveIvpDriver):
    """RK4 with the fixed step ``max_step``
    (:class:`~hysteresis_ftc.simulation.FixedStepRK4`), every guard after
    every step."""

    name = "rk4"
    rank = 20
    methods = ("RK4",)
    default_method = "RK4"

    @classmethod
    def claims(cls, method, plan):
        """Only for ``method="RK4"``."""
        return method == "RK4"
