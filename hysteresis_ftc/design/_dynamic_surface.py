"""Dynamic surface control: the virtual controls through first-order filters.

Dynamic surface control (Swaroop, Hedrick, Yip and Gerdes, 2000) answers
the explosion of complexity of backstepping by never differentiating a
virtual control: each ``alpha_i`` (``i < rho``) passes through a
first-order low-pass filter

.. math::

    \\tau_i \\dot s_i + s_i = \\alpha_i, \\qquad s_i(0) = \\alpha_i(0),

and the next step uses the filter's output ``s_i`` as its target and the
filter's rate ``s_i' = (alpha_i - s_i) / tau_i`` as the target's
derivative. With the paper's adaptation and failure compensation kept
(the Controllers page of the user guide derives it):

.. math::

    z_1 &= x_1 - y_r, \\qquad z_i = x_i - s_{i-1} \\quad (i \\ge 2), \\\\
    \\alpha_1 &= -c_1 z_1 - \\varphi_1^T \\hat a + \\dot y_r, \\\\
    \\alpha_i &= -z_{i-1} - c_i z_i - \\varphi_i^T \\hat a + \\dot s_{i-1}
        \\quad (2 \\le i < \\rho), \\\\
    \\alpha_\\rho &= -z_{\\rho-1} - c_\\rho z_\\rho - \\varphi_\\rho^T \\hat a
        - \\varphi_0 + \\dot s_{\\rho-1}
        - e^{f(t)} (1 + \\delta^2 + \\textstyle\\sum_j \\beta_j^2)\\, z_\\rho,

the command (11) and the update laws (12)-(13) with the tuning function
``tau_rho = sum_i phi_i z_i``: with ``V = sum z_i^2 / 2 + a~^T Gamma^-1 a~ / 2``
the ``a~`` terms cancel and the coupling terms ``z_i z_(i+1)`` too, leaving
the filter errors ``s_i - alpha_i``, which DSC's analysis bounds for small
``tau_i``. The reference enters through ``y_r`` and ``y_r'`` only. Each
step is a fixed handful of assignments of the design's :class:`Program`
(no partial derivative is taken), so the program grows linearly in
``rho`` and each step costs the same; the command rate ``uc'`` is one
forward sweep, the filters' rates being states' rates like any other.
"""

from __future__ import annotations

import sympy as sp

from ._backstepping import (
    BacksteppingDesign,
    _command_rate,
    _derivation,
    _dot,
    _last_step,
    _program,
    _signed_command,
    _symbols,
    cached_design,
    source_digest,
)
from ._model import StrictFeedbackModel, require_known_signs

__all__ = ["design_dynamic_surface"]

FAMILY = "dynamic_surface"
_CODE = source_digest(__file__)


def _filter_symbols(model):
    """The filters' time constants ``tau_1 .. tau_(rho-1)`` and states ``s_i``."""
    n = model.rho - 1
    tau = tuple(sp.symbols(f"tau_f1:{n + 1}", positive=True)) if n else ()
    s = tuple(sp.symbols(f"s_f1:{n + 1}", real=True)) if n else ()
    return tau, s


def _derive(model):
    """The dynamic surface design of ``model`` as a program."""
    tau_f, s = _filter_symbols(model)
    S = _symbols(model, own=(*tau_f, *s))
    P, phi, beta = _program(model, S, states=s)
    rho, q, x, yr, a_hat = model.rho, model.q, model.x, S.yr, S.a_hat
    z, alpha, tau, s_dot = [], [], [], []
    for i in range(rho):
        if i == 0:
            z_i = P.let(x[0] - yr[0], "z1")
            target_rate, coupling = yr[1], 0
        else:
            s_dot.append(P.let((alpha[i - 1] - s[i - 1]) / tau_f[i - 1], f"s_dot{i}"))
            z_i = P.let(x[i] - s[i - 1], f"z{i + 1}")
            target_rate, coupling = s_dot[-1], z[i - 1]
        alpha_i = -coupling - S.c[i] * z_i - _dot(phi[i], a_hat) + target_rate
        if i == rho - 1:
            alpha_i = _last_step(P, model, S, alpha_i, beta, z_i)
        tau.append([P.let((tau[-1][j] if tau else 0) + phi[i][j] * z_i,
                          f"tau{i + 1}_{j + 1}") for j in range(q)])
        z.append(z_i)
        alpha.append(P.let(alpha_i, f"alpha{i + 1}"))
    omega, uc = _signed_command(P, model, S, alpha[-1], beta)
    uc_dot = _command_rate(P, model, S, uc, dict(zip(s, s_dot)))
    named = dict(z=z, alpha=alpha, w=[list(p) for p in phi], tau=tau, omega=omega, uc=uc,
                 uc_dot=uc_dot, dalpha_da=[], state_dot=s_dot, start=alpha[:rho - 1])
    return _derivation(S, P, named, extra=tau_f, states=s,
                       state_labels=[f"s[{i}]" for i in range(rho - 1)])


def design_dynamic_surface(model: StrictFeedbackModel, *, cache: bool = True) -> BacksteppingDesign:
    """Derive the dynamic surface design of ``model``, with the paper's compensation.

    The virtual controls ``alpha_1 .. alpha_(rho-1)`` pass through
    first-order filters ``tau_i s_i' + s_i = alpha_i`` whose rates replace
    their analytic derivatives (Swaroop, Hedrick, Yip and Gerdes, 2000);
    the last step keeps the three high-gain terms of (8), the command is
    (11) and the update laws (12)-(13) take ``tau_rho = sum_i phi_i z_i``.
    See the module's documentation for the equations.

    Parameters
    ----------
    model : StrictFeedbackModel
        A model with known control directions (``b_sign``).
    cache : bool, default=True
        As for :func:`~hysteresis_ftc.design_backstepping`: derived at most
        once per structure, and kept on disk across processes.

    Returns
    -------
    BacksteppingDesign
        With ``rho - 1`` states ``s[i]`` (the filters' outputs), the
        filters' time constants as ``extra``, and
        ``named["start"]`` the filters' initial values ``alpha_i(0)``.

    Examples
    --------
    >>> from hysteresis_ftc.systems import paper
    >>> from hysteresis_ftc.design import design_dynamic_surface
    >>> design = design_dynamic_surface(paper.model())
    >>> design.state_labels, [str(s) for s in design.extra]
    (('s[0]',), ['tau_f1'])
    """
    require_known_signs("design_dynamic_surface", model)
    return cached_design(model, family=FAMILY, derive=_derive, cache=cache, code=_CODE)
