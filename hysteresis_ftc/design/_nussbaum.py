"""A Nussbaum gain for unknown control directions, on the paper's design.

The paper's law (11) multiplies by ``sign(b_j)``, known in advance. A
Nussbaum-type gain (Nussbaum, 1983; in adaptive backstepping, Ye and Jiang,
1998) finds the direction instead: a function ``N`` whose running integral
swings unboundedly to both signs,

.. math::

    N(\\kappa) = \\kappa^2 \\cos\\kappa, \\qquad
    \\sup_{k} \\frac{1}{k}\\int_0^k N = +\\infty, \\quad
    \\inf_{k} \\frac{1}{k}\\int_0^k N = -\\infty,

of an adapted argument ``kappa``. With all ``b_j`` of one (unknown) sign,
the steps (5)-(9) and the high-gain terms of (8) are the paper's, and

.. math::

    \\bar\\alpha = \\alpha_\\rho + \\hat k_2^T \\beta, \\qquad
    u_{cj} = \\frac{N(\\hat k_1)}{\\beta_j(x)}\\, \\bar\\alpha, \\qquad
    \\omega = [\\bar\\alpha, \\beta_1, \\dots, \\beta_m]^T,

so that ``sum_j b_j beta_j u_j = b N(k_1) alpha_bar + ...`` with
``b = sum_j b_j rho_j mu_j1``, of either sign. The update laws are the
paper's (12)-(13) unchanged: ``k_1' = -Gamma_k1 alpha_bar z_rho`` is Ye and
Jiang's law for the Nussbaum argument ``kappa = k_1`` (the paper's
``k_1`` estimates ``1 / sum |b_j| rho_j``; here its place holds the gain
that also finds the sign), and ``k_2' = -Gamma_k2 beta z_rho`` estimates
the stuck actuators' contribution ``-b_j u_kj`` as the paper's ``k_2``
does. Along the loop ``V' <= -c V + (1 - b N(k_1)) k_1' / Gamma_k1 +
(bounded)``, which Nussbaum's lemma turns into bounded ``V`` and ``k_1``.
"""

from __future__ import annotations

from typing import Any

import sympy as sp

from ._backstepping import (
    BacksteppingDesign,
    _command_rate,
    _derivation,
    _dot,
    _program,
    _symbols,
    _tuning_steps,
    cached_design,
    source_digest,
)
from ._model import StrictFeedbackModel

__all__ = ["design_nussbaum", "nussbaum_function"]

FAMILY = "nussbaum"
_CODE = source_digest(__file__)


def nussbaum_function(kappa: Any) -> Any:
    """The Nussbaum function ``N(kappa) = kappa^2 cos(kappa)`` (a sympy expression).

    Parameters
    ----------
    kappa : sympy.Expr or float

    Returns
    -------
    sympy.Expr

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.design import nussbaum_function
    >>> nussbaum_function(sp.pi)
    -pi**2
    """
    kappa = sp.sympify(kappa)
    return kappa**2 * sp.cos(kappa)


def _derive(model):
    """The paper's design with the Nussbaum command, as a program."""
    S = _symbols(model)
    P, phi, beta = _program(model, S)
    z, alpha, w, tau, d_a = _tuning_steps(P, model, S, phi, beta)
    alpha_bar = P.let(alpha[-1] + _dot(S.k_hat[1:], beta), "alpha_bar")
    gain = P.let(nussbaum_function(S.k_hat[0]), "nussbaum")
    uc = [P.let(gain * alpha_bar / beta[j], f"uc{j + 1}") for j in range(model.m)]
    uc_dot = _command_rate(P, model, S, uc)
    omega = [alpha_bar, *beta]
    named = dict(z=z, alpha=alpha, w=w, tau=tau, omega=omega, uc=uc, uc_dot=uc_dot,
                 dalpha_da=d_a)
    return _derivation(S, P, named)


def design_nussbaum(model: StrictFeedbackModel, *, cache: bool = True) -> BacksteppingDesign:
    """Derive the paper's design with a Nussbaum gain in place of the known signs.

    For a model with unknown control directions (``b_sign=None``), or one
    whose declared signs the controller is not to use: all ``b_j`` must
    share one sign, which the Nussbaum gain ``N(k_1) = k_1^2 cos(k_1)``
    finds. See the module's documentation for the equations.

    Parameters
    ----------
    model : StrictFeedbackModel
        Any model; ``b_sign`` is not read.
    cache : bool, default=True
        As for :func:`~hysteresis_ftc.design_backstepping`.

    Returns
    -------
    BacksteppingDesign
        ``named["omega"]`` is ``[alpha_bar, beta_1, ..., beta_m]``.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc import StrictFeedbackModel
    >>> from hysteresis_ftc.design import design_nussbaum
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> model = StrictFeedbackModel(x=[x1, x2], phi=[1 + x1**2, 1 + sp.sin(x1)],
    ...                             beta=[1.9 + 0.1 * sp.sin(x1), sp.exp(x1)],
    ...                             b_sign=None, delta=0.4 * x1**2)
    >>> design_nussbaum(model).family
    'nussbaum'
    """
    return cached_design(model, family=FAMILY, derive=_derive, cache=cache, code=_CODE)
