"""Bouc-Wen hysteretic actuator, equation (2) in its standard form."""

from __future__ import annotations

from typing import TYPE_CHECKING

import sympy as sp

from ...declare import Constraint, Law, Param, check_name, factory

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    import control as ct

__all__ = ["bouc_wen_actuator", "LAW"]


def _equations(t, x, u, p, smooth):
    """(2): ``v = mu1 uc + mu2 zeta``,
    ``zeta' = uc' - chi1 |uc'| |zeta|^(L-1) zeta - chi2 uc' |zeta|^L``.

    The paper prints the second term without the factor ``zeta`` (Theory,
    item 1); that form drifts without bound and is not used. With ``L = 1``
    (``smooth``) the powers are left out of the code.
    """
    (zeta,), (uc, uc_dot) = x, u
    chi1, chi2 = p["chi1"], p["chi2"]
    az = sp.Abs(zeta)
    if smooth:
        rate = uc_dot - chi1 * sp.Abs(uc_dot) * zeta - chi2 * uc_dot * az
    else:
        L = p["L"]
        rate = (uc_dot - chi1 * sp.Abs(uc_dot) * az ** (L - 1) * zeta
                - chi2 * uc_dot * az ** L)
    return [p["mu1"] * uc + p["mu2"] * zeta], [rate]


#: The declaration of the Bouc-Wen actuator (2).
LAW = Law(
    "bouc_wen_actuator",
    params=[
        Param("mu1", "Linear weight ``mu_i1 = mu_i k_i`` of (2).", low=0.0,
              closed="neither"),
        Param("mu2", "Hysteretic weight ``mu_i2 = (1 - mu_i) k_i`` of (2).", low=0.0),
        Param("chi1", "Shape of the loop ``chi_i1``; must satisfy ``chi1 >= abs(chi2)``.",
              low=0.0, closed="neither"),
        Param("chi2", "Amplitude parameter ``chi_i2``; ``abs(chi2) <= chi1`` as in (2), "
              "and ``chi1 + chi2 > 0``, without which the bound on ``zeta`` is "
              "infinite and ``zeta`` grows with the input."),
        Param("L", "Smoothness of the transition ``L_i``.", low=1.0),
        Param("zeta0", "Initial hysteretic state.", initial=True),
    ],
    constraints=[Constraint(
        "chi2", "abs(chi2) <= chi1 = {chi1!r} and chi1 + chi2 > 0 (otherwise zeta is "
        "unbounded)", lambda v: abs(v["chi2"]) <= v["chi1"] and v["chi1"] + v["chi2"] > 0)],
    ports=lambda smooth: (["zeta"], ["uc", "uc_dot"], ["v"]),
    equations=_equations,
)


@factory(LAW.params, before=[("name", "str", "Block name used in the interconnection.")])
def bouc_wen_actuator(*, name: str = "actuator", mu1: float = 1.0, mu2: float = 1.0,
                      chi1: float = 1.0, chi2: float = 0.0, L: float = 1.0,
                      zeta0: float = 0.0) -> ct.NonlinearIOSystem:
    """Bouc-Wen hysteretic actuator, equation (2).

    .. math::

        v = \\mu_1 u_c + \\mu_2 \\zeta, \\qquad
        \\dot\\zeta = \\dot u_c - \\chi_1 |\\dot u_c| |\\zeta|^{L-1} \\zeta
                     - \\chi_2 \\dot u_c |\\zeta|^L.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``uc``, ``uc_dot``; output ``v``; state ``zeta``.

    Notes
    -----
    With ``chi1 > 0`` and ``chi1 >= |chi2|``, ``|zeta(t)| <= max(|zeta0|,
    (chi1 + chi2)**(-1/L))`` for every input (Ikhouane and Rodellar). The
    models of the paper's references [13]-[16] are special cases; the
    backlash-like model of Su et al. is (2) with ``L = 1``, ``chi2 = 0`` and
    a negative ``mu2`` (see :func:`backlash_like_actuator`).

    Examples
    --------
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> act = bouc_wen_actuator(name="actuator1", chi1=1.0)
    >>> act.input_labels, act.output_labels, act.state_labels
    (['uc', 'uc_dot'], ['v'], ['zeta'])
    """
    values = LAW.check(locals())
    return LAW.build(check_name(LAW.factory, name), values, values["L"] == 1.0)
