"""Prescribed performance: the paper's design on a transformed tracking error.

Prescribed performance control (Bechlioulis and Rovithakis, 2008) keeps the
tracking error ``e = y - y_r`` inside a funnel stated in advance,

.. math::

    -\\varrho(t) < e(t) < \\varrho(t), \\qquad
    \\varrho(t) = (\\varrho_0 - \\varrho_\\infty) e^{-l t} + \\varrho_\\infty,

by designing on the transformed error

.. math::

    \\varepsilon = T\\!\\left(\\frac{e}{\\varrho}\\right)
        = \\operatorname{artanh}\\frac{e}{\\varrho}, \\qquad
    \\dot\\varepsilon = r \\left(\\dot e - \\frac{\\dot\\varrho}{\\varrho} e\\right),
    \\qquad r = \\frac{1}{\\varrho (1 - e^2 / \\varrho^2)},

which is finite exactly while ``e`` is inside the funnel: a controller that
keeps ``epsilon`` bounded keeps the funnel. Here the first step of the
paper's tuning-function design (5)-(6) is taken on ``z_1 = epsilon``:

.. math::

    \\alpha_1 = -c_1 \\varepsilon - \\varphi_1^T \\hat a
        + \\frac{\\dot\\varrho}{\\varrho} e,
    \\qquad \\omega_1 = r \\varphi_1, \\qquad \\tau_1 = \\omega_1 \\varepsilon,

so that ``V_1 = epsilon^2 / 2`` has ``V_1' = -c_1 r epsilon^2 + r epsilon z_2
+ r epsilon a~^T phi_1``; step 2 cancels the cross term with ``-r z_1``
instead of ``-z_1``, and, since ``alpha_1`` depends on the time through
``rho(t)``, every later step adds the partial derivative
``d alpha_(i-1) / dt`` to the paper's terms. Steps 2 .. rho, the high-gain
terms of (8), the command (11) and the update laws (12)-(13) are the
paper's otherwise.
"""

from __future__ import annotations

import sympy as sp

from ._backstepping import (
    BacksteppingDesign,
    _command_rate,
    _derivation,
    _dot,
    _FirstStep,
    _program,
    _signed_command,
    _symbols,
    _tuning_steps,
    cached_design,
    source_digest,
)
from ._model import StrictFeedbackModel, require_known_signs

__all__ = ["design_prescribed_performance", "funnel_symbols"]

FAMILY = "prescribed_performance"
_CODE = source_digest(__file__)


def funnel_symbols() -> tuple[sp.Symbol, sp.Symbol, sp.Symbol]:
    """The funnel's parameters ``rho_0``, ``rho_inf`` and ``l`` as design symbols.

    Examples
    --------
    >>> from hysteresis_ftc.design import funnel_symbols
    >>> funnel_symbols()
    (rho_0, rho_inf, l_funnel)
    """
    return sp.symbols("rho_0 rho_inf l_funnel", positive=True)


def _first_step(P, model, S, phi):
    """Step 1 on the transformed error ``epsilon = artanh(e / rho(t))``."""
    rho0, rho_inf, l_f = funnel_symbols()
    t = model.t
    decay = P.let(sp.exp(-l_f * t), "funnel_decay")
    funnel = P.let((rho0 - rho_inf) * decay + rho_inf, "funnel")
    funnel_rate = P.let(-l_f * (rho0 - rho_inf) * decay, "funnel_rate")
    e = P.let(model.x[0] - S.yr[0], "e1")
    ratio = P.let(e / funnel, "e_over_funnel")
    eps = P.let(sp.atanh(ratio), "z1")
    r = P.let(1 / (funnel * (1 - ratio**2)), "r1")
    w1 = [P.let(r * phi[0][j], f"omega1_{j + 1}") for j in range(model.q)]
    alpha1 = -S.c[0] * eps - _dot(phi[0], S.a_hat) + funnel_rate * ratio
    return _FirstStep(z1=eps, w1=tuple(w1), alpha1=alpha1, coupling=r,
                      depends_on_t=True), funnel


def _derive(model):
    """The prescribed-performance design of ``model`` as a program."""
    S = _symbols(model, own=funnel_symbols())
    P, phi, beta = _program(model, S)
    first, funnel = _first_step(P, model, S, phi)
    z, alpha, w, tau, d_a = _tuning_steps(P, model, S, phi, beta, first=first)
    omega, uc = _signed_command(P, model, S, alpha[-1], beta)
    uc_dot = _command_rate(P, model, S, uc)
    named = dict(z=z, alpha=alpha, w=w, tau=tau, omega=omega, uc=uc, uc_dot=uc_dot,
                 dalpha_da=d_a, outputs={"funnel": funnel})
    return _derivation(S, P, named, extra=funnel_symbols())


def design_prescribed_performance(model: StrictFeedbackModel, *,
                                        cache: bool = True) -> BacksteppingDesign:
    """Derive the prescribed-performance design of ``model``.

    The paper's tuning-function design (5)-(13) with its first step on the
    transformed error ``epsilon = artanh(e / rho(t))`` of Bechlioulis and
    Rovithakis, which is finite exactly while ``-rho(t) < e < rho(t)``;
    the funnel's parameters ``rho_0``, ``rho_inf`` and ``l`` are symbols of
    the design (after ``c`` and ``Gamma`` in
    ``controller_args``). See the module's
    documentation for the equations.

    Parameters
    ----------
    model : StrictFeedbackModel
        A model with known control directions (``b_sign``).
    cache : bool, default=True
        As for :func:`~hysteresis_ftc.design_backstepping`.

    Returns
    -------
    BacksteppingDesign
        ``named["z"][0]`` is ``epsilon``; ``named["outputs"]["funnel"]`` is
        ``rho(t)``.

    Examples
    --------
    >>> from hysteresis_ftc.systems import paper
    >>> from hysteresis_ftc.design import design_prescribed_performance
    >>> design = design_prescribed_performance(paper.model())
    >>> [str(s) for s in design.extra]
    ['rho_0', 'rho_inf', 'l_funnel']
    """
    require_known_signs("design_prescribed_performance", model)
    return cached_design(model, family=FAMILY, derive=_derive, cache=cache, code=_CODE)
