"""Command-filtered backstepping: second-order filters and compensated errors.

Command-filtered backstepping (Farrell, Polycarpou, Sharma and Dong, 2009)
passes each virtual control ``alpha_i`` (``i < rho``) through a
second-order filter that gives the next step's command ``x_(i+1)^c`` and
its derivative at once,

.. math::

    \\dot x^c_{i+1} = r_{i+1}, \\qquad
    \\dot r_{i+1} = -2 \\zeta_i \\omega_i r_{i+1}
        - \\omega_i^2 (x^c_{i+1} - \\alpha_i),

and removes the filtering error from the errors it adapts on: with the
tracking errors ``e_i = x_i - x_i^c`` (``x_1^c = y_r``) and the
compensating signals

.. math::

    \\dot \\xi_i = -c_i \\xi_i + (x^c_{i+1} - \\alpha_i) + \\xi_{i+1},
    \\qquad \\xi_\\rho = 0,

the compensated errors ``v_i = e_i - xi_i`` obey
``v_i' = -c_i v_i - v_(i-1) + v_(i+1) + a~^T phi_i`` exactly, whatever the
filters do. The virtual controls are

.. math::

    \\alpha_1 &= -c_1 e_1 - \\varphi_1^T \\hat a + \\dot y_r, \\\\
    \\alpha_i &= -v_{i-1} - c_i e_i - \\varphi_i^T \\hat a + \\dot x^c_i
        \\quad (2 \\le i < \\rho), \\\\
    \\alpha_\\rho &= -v_{\\rho-1} - c_\\rho e_\\rho - \\varphi_\\rho^T \\hat a
        - \\varphi_0 + \\dot x^c_\\rho
        - e^{f(t)} (1 + \\delta^2 + \\textstyle\\sum_j \\beta_j^2)\\, e_\\rho,

with the paper's command (11) and update laws (12)-(13) on the compensated
errors: ``tau_rho = sum_i phi_i v_i`` and ``z_rho = v_rho = e_rho``. The
block's outputs ``z[i]`` are the compensated errors ``v_i``. Like the
dynamic surface design, each step is a fixed handful of assignments and
the reference enters through ``y_r`` and ``y_r'`` only.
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

__all__ = ["design_command_filtered"]

FAMILY = "command_filtered"
_CODE = source_digest(__file__)


def _filter_symbols(model):
    """Natural frequencies, dampings, and the states ``x^c``, ``r``, ``xi``."""
    n = model.rho - 1
    if not n:
        return (), (), (), (), ()
    omega = tuple(sp.symbols(f"omega_f1:{n + 1}", positive=True))
    zeta = tuple(sp.symbols(f"zeta_f1:{n + 1}", positive=True))
    xc = tuple(sp.symbols(f"x_c2:{n + 2}", real=True))
    rc = tuple(sp.symbols(f"r_c2:{n + 2}", real=True))
    comp = tuple(sp.symbols(f"xi_c1:{n + 1}", real=True))
    return omega, zeta, xc, rc, comp


def _derive(model):
    """The command-filtered design of ``model`` as a program."""
    omega_f, zeta_f, xc, rc, comp = _filter_symbols(model)
    states = (*xc, *rc, *comp)
    S = _symbols(model, own=(*omega_f, *zeta_f, *states))
    P, phi, beta = _program(model, S, states=states)
    rho, q, x, yr, a_hat = model.rho, model.q, model.x, S.yr, S.a_hat
    e, v, alpha, tau = [], [], [], []
    for i in range(rho):
        if i == 0:
            e_i = P.let(x[0] - yr[0], "e1")
            command_rate, coupling = yr[1], 0
        else:
            e_i = P.let(x[i] - xc[i - 1], f"e{i + 1}")
            command_rate, coupling = rc[i - 1], v[i - 1]
        v_i = P.let(e_i - comp[i], f"z{i + 1}") if i < rho - 1 else e_i
        alpha_i = -coupling - S.c[i] * e_i - _dot(phi[i], a_hat) + command_rate
        if i == rho - 1:
            alpha_i = _last_step(P, model, S, alpha_i, beta, e_i)
        tau.append([P.let((tau[-1][j] if tau else 0) + phi[i][j] * v_i,
                          f"tau{i + 1}_{j + 1}") for j in range(q)])
        e.append(e_i)
        v.append(v_i)
        alpha.append(P.let(alpha_i, f"alpha{i + 1}"))
    n = rho - 1
    xc_dot = list(rc)
    rc_dot = [P.let(-2 * zeta_f[k] * omega_f[k] * rc[k]
                    - omega_f[k] ** 2 * (xc[k] - alpha[k]), f"r_dot{k + 2}")
              for k in range(n)]
    comp_dot = [P.let(-S.c[k] * comp[k] + (xc[k] - alpha[k])
                      + (comp[k + 1] if k + 1 < n else 0), f"xi_c_dot{k + 1}")
                for k in range(n)]
    omega, uc = _signed_command(P, model, S, alpha[-1], beta)
    rates = dict(zip(states, [*xc_dot, *rc_dot, *comp_dot]))
    uc_dot = _command_rate(P, model, S, uc, rates)
    named = dict(z=v, alpha=alpha, w=[list(p) for p in phi], tau=tau, omega=omega, uc=uc,
                 uc_dot=uc_dot, dalpha_da=[], e=e, state_dot=[*xc_dot, *rc_dot, *comp_dot],
                 start=[*alpha[:n], *[sp.Integer(0)] * (2 * n)])
    labels = ([f"x_c[{k}]" for k in range(n)] + [f"x_c_dot[{k}]" for k in range(n)]
              + [f"xi_c[{k}]" for k in range(n)])
    return _derivation(S, P, named, extra=(*omega_f, *zeta_f), states=states,
                       state_labels=labels)


def design_command_filtered(model: StrictFeedbackModel, *,
                                  cache: bool = True) -> BacksteppingDesign:
    """Derive the command-filtered backstepping design of ``model``.

    Each virtual control ``alpha_1 .. alpha_(rho-1)`` passes through a
    second-order filter (natural frequency ``omega_i``, damping ``zeta_i``)
    that gives the next command and its derivative, and the compensating
    signals ``xi_i`` remove the filtering error from the errors the design
    adapts on (Farrell, Polycarpou, Sharma and Dong, 2009); the last step
    keeps the three high-gain terms of (8), the command is (11) and the
    update laws (12)-(13) act on the compensated errors. See the module's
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
        With ``3 (rho - 1)`` states: the commands ``x_c[k]`` (``x_(k+2)^c``),
        their rates ``x_c_dot[k]`` and the compensating signals ``xi_c[k]``
        (``xi_(k+1)``); the natural frequencies then the dampings as
        ``extra``; ``named["z"]`` the compensated
        errors and ``named["e"]`` the tracking errors.

    Examples
    --------
    >>> from hysteresis_ftc.systems import paper
    >>> from hysteresis_ftc.design import design_command_filtered
    >>> design = design_command_filtered(paper.model())
    >>> design.state_labels
    ('x_c[0]', 'x_c_dot[0]', 'xi_c[0]')
    """
    require_known_signs("design_command_filtered", model)
    return cached_design(model, family=FAMILY, derive=_derive, cache=cache, code=_CODE)
