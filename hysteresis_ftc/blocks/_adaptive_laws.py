"""Parameter update laws (12) and (13)."""

from __future__ import annotations

import functools

import control as ct
import numpy as np
import sympy as sp

from .. import _kernel as cg
from .._kernel import Kernel, Stage
from .._meta import attach
from .._model import StrictFeedbackModel
from .._validation import check_name, check_spd, check_vector, fail

__all__ = ["adaptive_laws"]

_CALLER = "adaptive_laws"


def _symbolic_form(q, nk, pattern, pattern_k):
    """(12)-(13) for code generation.

    Parameters: the nonzero entries of ``Gamma`` and then of ``Gamma_k``,
    row-major, at the positions ``pattern`` and ``pattern_k``.
    """
    X, U = cg.state_symbols(q + nk), cg.input_symbols(q + nk + 1)
    P = iter(cg.param_symbols(len(pattern) + len(pattern_k)))
    G = sp.zeros(q, q)
    for i, j in pattern:
        G[i, j] = next(P)
    Gk = sp.zeros(nk, nk)
    for i, j in pattern_k:
        Gk[i, j] = next(P)
    tau, omega, z_rho = sp.Matrix(U[:q]), sp.Matrix(U[q:q + nk]), U[q + nk]
    rates = list(G * tau) + list(-z_rho * (Gk * omega))
    return list(X) + rates, rates


def adaptive_laws(model, *, name="adaptation", Gamma=1.0, Gamma_k=1.0,
                  a_hat0=None, k_hat0=None):
    """Update laws ``a_hat' = Gamma tau_rho`` (12), ``k_hat' = -Gamma_k omega z_rho`` (13).

    Parameters
    ----------
    model : StrictFeedbackModel
    name : str, default="adaptation"
    Gamma : float, q floats, or SPD (q, q) matrix, default=1.0
        Adaptation gain of ``a_hat``. The controller's tuning functions use
        the same matrix: give both blocks the same value (``closed_loop``
        does).
    Gamma_k : float, m + 1 floats, or SPD (m + 1, m + 1) matrix, default=1.0
        Adaptation gain of ``k_hat``.
    a_hat0 : sequence of q floats, default=zeros
        Initial ``a_hat``.
    k_hat0 : sequence of m + 1 floats, default=``[1, 0, ..., 0]``
        Initial ``k_hat = [k_1, k_21, ..., k_2m]``.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``tau[i]`` (q), ``omega[i]`` (m + 1), ``z_rho``; states and
        outputs ``a_hat[i]``, ``k_hat[i]``; outputs also ``a_hat_dot[i]``,
        ``k_hat_dot[i]``.
    """
    if not isinstance(model, StrictFeedbackModel):
        fail(_CALLER, "model", "a StrictFeedbackModel", model, TypeError)
    name = check_name(_CALLER, name)
    q, nk = model.q, model.m + 1
    Gamma = check_spd(_CALLER, "Gamma", Gamma, size=q)
    Gamma_k = check_spd(_CALLER, "Gamma_k", Gamma_k, size=nk)
    a_hat0 = (np.zeros(q) if a_hat0 is None
              else check_vector(_CALLER, "a_hat0", a_hat0, length=q))
    if k_hat0 is None:
        k_hat0 = np.r_[1.0, np.zeros(nk - 1)]
    else:
        k_hat0 = check_vector(_CALLER, "k_hat0", k_hat0, length=nk)

    G, Gk = Gamma.tolist(), Gamma_k.tolist()
    diagonal = (np.count_nonzero(Gamma - np.diag(np.diag(Gamma))) == 0
                and np.count_nonzero(Gamma_k - np.diag(np.diag(Gamma_k))) == 0)
    gd, gkd = np.diag(Gamma).tolist(), np.diag(Gamma_k).tolist()

    # Both forms are also correct on arrays over time points.
    if diagonal:
        def rates(t, xs, us):
            z_rho = us[q + nk]
            return ([g * v for g, v in zip(gd, us[:q])]
                    + [-z_rho * g * v for g, v in zip(gkd, us[q:q + nk])])
    else:
        def rates(t, xs, us):
            tau, omega, z_rho = us[:q], us[q:q + nk], us[q + nk]
            return ([sum(g * v for g, v in zip(row, tau)) for row in G]
                    + [-z_rho * sum(g * v for g, v in zip(row, omega)) for row in Gk])

    def estimates(t, xs, us):
        return list(xs)

    def update(t, x, u, params):
        return np.array(rates(t, x, u.tolist()))

    def output(t, x, u, params):
        return np.concatenate([x, rates(t, x, u.tolist())])

    n = q + nk

    Fx0, Hx0 = np.zeros((n, n)), np.vstack([np.eye(n), np.zeros((n, n))])
    Gamma_k_neg = -Gamma_k

    def jacobian(t, xs, us):
        Fu = np.zeros((n, n + 1))
        Fu[:q, :q] = Gamma
        Fu[q:, q:q + nk] = us[q + nk] * Gamma_k_neg
        Fu[q:, n] = Gamma_k_neg @ us[q:q + nk]
        Hu = np.zeros((2 * n, n + 1))
        Hu[n:] = Fu
        return Fx0, Fu, Hx0, Hu

    pattern = tuple(zip(*map(np.ndarray.tolist, np.nonzero(Gamma))))
    pattern_k = tuple(zip(*map(np.ndarray.tolist, np.nonzero(Gamma_k))))
    symbolic = cg.Symbolic(
        key=("adaptive_laws", q, nk, pattern, pattern_k),
        params=tuple(Gamma[i, j] for i, j in pattern)
        + tuple(Gamma_k[i, j] for i, j in pattern_k),
        build=functools.partial(_symbolic_form, q, nk, pattern, pattern_k))
    kernel = Kernel(stages=(Stage(tuple(range(n)), (), estimates, estimates),
                            Stage(tuple(range(n, 2 * n)), tuple(range(n + 1)), rates, rates)),
                    update=rates, jacobian=jacobian, name=name,
                    derivative_outputs=tuple(range(n, 2 * n)), symbolic=symbolic)

    states = [f"a_hat[{i}]" for i in range(q)] + [f"k_hat[{i}]" for i in range(nk)]
    sys = ct.nlsys(
        update, output, name=name,
        inputs=[f"tau[{i}]" for i in range(q)]
        + [f"omega[{i}]" for i in range(nk)] + ["z_rho"],
        outputs=states + [f"a_hat_dot[{i}]" for i in range(q)]
        + [f"k_hat_dot[{i}]" for i in range(nk)],
        states=states)
    return attach(sys, factory="adaptive_laws", kernel=kernel, x0=np.concatenate([a_hat0, k_hat0]),
                  params=dict(model=model, Gamma=Gamma, Gamma_k=Gamma_k,
                              a_hat0=a_hat0, k_hat0=k_hat0))
