"""First-order actuator bandwidth in front of the hysteresis."""

from __future__ import annotations

import control as ct

from ..declare import Law, Param, check_name, factory

__all__ = ["actuator_lag", "LAW"]


def _equations(t, x, u, p, structure):
    """``tau w' = uc - w``; the outputs are ``w`` and ``w'``."""
    (w,), (uc,) = x, u
    rate = (uc - w) / p["tau"]
    return [w, rate], [rate]


#: The declaration of the first-order lag.
LAW = Law(
    "actuator_lag",
    params=[Param("tau", "Time constant in seconds.", low=0.0, closed="neither"),
            Param("w0", "Initial output.", initial=True)],
    ports=lambda structure: (["w"], ["uc"], ["w", "w_dot"]),
    equations=_equations,
)


@factory(LAW.params, before=[("name", "str", "Block name used in the interconnection.")])
def actuator_lag(*, name: str = "lag", tau: float = 0.01,
                 w0: float = 0.0) -> ct.NonlinearIOSystem:
    """First-order lag ``tau w' = uc - w`` (Theory, item 5).

    A physical alternative to the exact command derivative: the lag's
    output ``w`` and its derivative ``w_dot`` drive the Bouc-Wen actuator,
    and the loop tends to the exact-derivative loop as ``tau -> 0``.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        Input ``uc``; outputs ``w`` and ``w_dot``; state ``w``.

    Examples
    --------
    >>> import control as ct
    >>> import numpy as np
    >>> from hysteresis_ftc.blocks import actuator_lag
    >>> lag = actuator_lag(name="lag1", tau=0.01)
    >>> lag.input_labels, lag.output_labels, lag.params
    (['uc'], ['w', 'w_dot'], {'lag1.tau': 0.01})
    >>> t = np.linspace(0.0, 0.05, 6)
    >>> ct.input_output_response(lag, t, np.ones_like(t)).outputs[0].round(3).tolist()
    [0.0, 0.632, 0.865, 0.95, 0.982, 0.993]
    """
    values = LAW.check(locals())
    return LAW.build(check_name(LAW.factory, name), values)
