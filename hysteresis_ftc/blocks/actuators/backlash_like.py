"""Backlash-like hysteresis (Su, Stepanenko, Svoboda and Leung, 2000)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import sympy as sp

from ...declare import Constraint, Law, Param, check_name, factory

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    import control as ct

__all__ = ["backlash_like_actuator", "LAW", "EXAMPLE"]


def _equations(t, x, u, p, structure):
    """``v' = alpha |uc'| (c uc - v) + B1 uc'``; the output is the state ``v``."""
    (v,), (uc, uc_dot) = x, u
    return [v], [p["alpha"] * sp.Abs(uc_dot) * (p["c"] * uc - v) + p["B1"] * uc_dot]


#: The declaration of the backlash-like model.
LAW = Law(
    "backlash_like_actuator",
    params=[
        Param("alpha", "Rate ``alpha`` at which ``v`` approaches the line ``c uc``.",
              low=0.0, closed="neither"),
        Param("c", "Slope ``c`` of the line the branches approach.", low=0.0,
              closed="neither"),
        Param("B1", "Slope ``B1`` of a branch right after a reversal; ``B1 < c``."),
        Param("v0", "Initial output.", initial=True),
    ],
    constraints=[Constraint("B1", "less than c = {c!r} (with B1 >= c the branches do "
                            "not turn back: there is no hysteresis loop)",
                            lambda v: v["B1"] < v["c"])],
    ports=lambda structure: (["v"], ["uc", "uc_dot"], ["v"]),
    equations=_equations,
)


#: A typical block's keywords (Su et al.'s values): ``backlash_like_actuator(**EXAMPLE)``.
EXAMPLE = dict(alpha=1.0, c=3.1635, B1=0.345)


@factory(LAW.params, before=[("name", "str", "Block name used in the interconnection.")])
def backlash_like_actuator(*, name: str = "actuator", alpha: float, c: float, B1: float,
                           v0: float = 0.0) -> ct.NonlinearIOSystem:
    """Backlash-like hysteretic actuator of Su, Stepanenko, Svoboda and Leung.

    .. math::

        \\dot v = \\alpha |\\dot u_c| (c u_c - v) + B_1 \\dot u_c .

    Along a monotone input ``v`` approaches the line ``c uc`` at the rate
    ``alpha`` per unit of input travelled, with slope ``B1`` just after a
    reversal, so the loop has the shape of a smoothed backlash.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``uc``, ``uc_dot``; output ``v``; state ``v``.

    Notes
    -----
    The model is the Bouc-Wen law (2) with ``L = 1``, ``chi2 = 0``,
    ``chi1 = alpha``, ``mu1 = c`` and ``mu2 = B1 - c``: with
    ``v = c uc + (B1 - c) zeta`` and ``zeta' = uc' - alpha |uc'| zeta``,

    .. math::

        \\dot v = B_1 \\dot u_c - \\alpha |\\dot u_c| (B_1 - c) \\zeta
               = \\alpha |\\dot u_c| (c u_c - v) + B_1 \\dot u_c .

    Its ``mu2 = B1 - c`` is negative, outside the domain ``mu2 >= 0`` of
    :func:`bouc_wen_actuator`; that is why Section 5 of the paper calls its
    Bouc-Wen set "backlash-like" and why the models of its references
    [13]-[16] are special cases of (2). Along an increasing input from
    ``(u0, v0)``, ``v = c u + (v0 - c u0) e^{-alpha (u - u0)} + (B1 - c)
    (1 - e^{-alpha (u - u0)}) / alpha``, and the output stays within
    ``(c - B1) / alpha`` of the line ``c uc`` once the input has travelled
    a few ``1 / alpha``.

    References
    ----------
    C.-Y. Su, Y. Stepanenko, J. Svoboda and T. P. Leung, "Robust adaptive
    control of a class of nonlinear systems with unknown backlash-like
    hysteresis", IEEE Transactions on Automatic Control 45(12), 2000,
    pp. 2427-2432; their simulation uses ``alpha = 1``, ``c = 3.1635``,
    ``B1 = 0.345``.

    Examples
    --------
    >>> from hysteresis_ftc.blocks import backlash_like_actuator
    >>> act = backlash_like_actuator(name="actuator1", alpha=1.0, c=3.1635, B1=0.345)
    >>> act.input_labels, act.output_labels, act.state_labels
    (['uc', 'uc_dot'], ['v'], ['v'])
    """
    values = LAW.check(locals())
    return LAW.build(check_name(LAW.factory, name), values)
