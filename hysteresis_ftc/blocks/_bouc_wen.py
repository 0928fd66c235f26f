"""Bouc-Wen hysteretic actuator, equation (2) in its standard form."""

from __future__ import annotations

import functools

import control as ct
import numpy as np
import sympy as sp

from .. import _kernel as cg
from .._kernel import Kernel, Stage
from .._meta import attach
from .._validation import check_name, check_real

__all__ = ["bouc_wen_actuator", "bouc_wen_rate"]

_CALLER = "bouc_wen_actuator"


def bouc_wen_rate(zeta, uc_dot, chi1, chi2, L):
    """Right-hand side of the Bouc-Wen law (2), standard form.

    ``zeta' = uc' - chi1 |uc'| |zeta|^(L-1) zeta - chi2 uc' |zeta|^L``.

    The paper prints the second term without the factor ``zeta``
    (NOTES.md item 1); that form drifts without bound and is not used.
    """
    az = abs(zeta)
    if L == 1.0:
        return uc_dot - chi1 * abs(uc_dot) * zeta - chi2 * uc_dot * az
    return (uc_dot - chi1 * abs(uc_dot) * az ** (L - 1.0) * zeta
            - chi2 * uc_dot * az ** L)


def _symbolic_form(L):
    """The law (2) for code generation: parameters mu1, mu2, chi1, chi2 (, L)."""
    (zeta,), (uc, uc_dot) = cg.state_symbols(1), cg.input_symbols(2)
    P = cg.param_symbols(4 if L == 1.0 else 5)
    mu1, mu2, chi1, chi2 = P[:4]
    az = sp.Abs(zeta)
    if L == 1.0:
        rate = uc_dot - chi1 * sp.Abs(uc_dot) * zeta - chi2 * uc_dot * az
    else:
        rate = (uc_dot - chi1 * sp.Abs(uc_dot) * az ** (P[4] - 1) * zeta
                - chi2 * uc_dot * az ** P[4])
    return [mu1 * uc + mu2 * zeta], [rate]


def bouc_wen_actuator(*, name="actuator", mu1=1.0, mu2=1.0, chi1=1.0,
                      chi2=0.0, L=1.0, zeta0=0.0):
    """Bouc-Wen hysteretic actuator, equation (2).

    ``v = mu1 uc + mu2 zeta`` with
    ``zeta' = uc' - chi1 |uc'| |zeta|^(L-1) zeta - chi2 uc' |zeta|^L``.

    Parameters
    ----------
    name : str, default="actuator"
        Block name used in the interconnection.
    mu1 : float, > 0, default=1.0
        Linear weight ``mu_i1 = mu_i k_i`` of (2).
    mu2 : float, >= 0, default=1.0
        Hysteretic weight ``mu_i2 = (1 - mu_i) k_i`` of (2).
    chi1 : float, > 0, default=1.0
        Shape of the loop ``chi_i1``; must satisfy ``chi1 >= abs(chi2)``.
    chi2 : float, default=0.0
        Amplitude parameter ``chi_i2``; ``abs(chi2) <= chi1`` as in (2), and
        ``chi1 + chi2 > 0``, without which the bound on ``zeta`` is infinite
        and ``zeta`` grows with the input.
    L : float, >= 1, default=1.0
        Smoothness of the transition ``L_i``.
    zeta0 : float, default=0.0
        Initial hysteretic state.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``uc``, ``uc_dot``; output ``v``; state ``zeta``.

    Notes
    -----
    With ``chi1 > 0`` and ``chi1 >= |chi2|``, ``|zeta(t)| <= max(|zeta0|,
    (chi1 + chi2)**(-1/L))`` for every input (Ikhouane and Rodellar).

    Examples
    --------
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> act = bouc_wen_actuator(name="actuator1", chi1=1.0)
    >>> act.input_labels, act.output_labels, act.state_labels
    (['uc', 'uc_dot'], ['v'], ['zeta'])
    """
    name = check_name(_CALLER, name)
    mu1 = check_real(_CALLER, "mu1", mu1, low=0.0, closed="neither")
    mu2 = check_real(_CALLER, "mu2", mu2, low=0.0)
    chi1 = check_real(_CALLER, "chi1", chi1, low=0.0, closed="neither")
    chi2 = check_real(_CALLER, "chi2", chi2)
    if abs(chi2) > chi1 or chi1 + chi2 <= 0.0:
        raise ValueError(
            f"The 'chi2' parameter of {_CALLER} must satisfy abs(chi2) <= chi1 "
            f"= {chi1!r} and chi1 + chi2 > 0 (otherwise zeta is unbounded). "
            f"Got {chi2!r} instead.")
    L = check_real(_CALLER, "L", L, low=1.0)
    zeta0 = check_real(_CALLER, "zeta0", zeta0)

    def rate(t, xs, us):
        return [bouc_wen_rate(xs[0], us[1], chi1, chi2, L)]

    def v(t, xs, us):
        return [mu1 * us[0] + mu2 * xs[0]]

    def jacobian(t, xs, us):
        zeta, ud = xs[0], us[1]
        az = abs(zeta)
        pw = 1.0 if L == 1.0 else az ** (L - 1.0)
        sz = (zeta > 0) - (zeta < 0)
        su = (ud > 0) - (ud < 0)
        dz = -chi1 * abs(ud) * L * pw - chi2 * ud * L * pw * sz
        du = 1.0 - chi1 * su * pw * zeta - chi2 * az * pw
        return (np.array([[dz]]), np.array([[0.0, du]]), np.array([[mu2]]),
                np.array([[mu1, 0.0]]))

    def update(t, x, u, params):
        return np.array(rate(t, x, u))

    def output(t, x, u, params):
        return np.array(v(t, x, u))

    smooth = L == 1.0
    symbolic = cg.Symbolic(
        key=("bouc_wen", smooth),
        params=(mu1, mu2, chi1, chi2) if smooth else (mu1, mu2, chi1, chi2, L),
        build=functools.partial(_symbolic_form, 1.0 if smooth else None))
    kernel = Kernel(stages=(Stage((0,), (0,), v, v),), update=rate,
                    jacobian=jacobian, name=name, symbolic=symbolic)
    sys = ct.nlsys(update, output, name=name, inputs=["uc", "uc_dot"],
                   outputs=["v"], states=["zeta"])
    return attach(sys, factory="bouc_wen_actuator", x0=[zeta0], kernel=kernel,
                  params=dict(mu1=mu1, mu2=mu2, chi1=chi1, chi2=chi2, L=L,
                              zeta0=zeta0))
