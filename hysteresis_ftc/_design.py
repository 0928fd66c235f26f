"""Adaptive backstepping with tuning functions, derived symbolically.

The derivation follows (5)-(13) of the paper for any relative degree, with
the standard last step of Krstic, Kanellakopoulos and Kokotovic (1995) for
``rho >= 3`` (NOTES.md item 6). Design constants (``c``, ``Gamma``), the
high-gain value ``g = exp(f(t))`` and its rate are left symbolic, so one
derivation serves every tuning; the result is compiled once per model into
scalar Python code with common-subexpression elimination.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

__all__ = ["BacksteppingDesign", "design_backstepping"]


def _compile(args, exprs, vectorized=False):
    """Code for ``exprs`` with common subexpressions: one call, a list of values.

    Scalar code uses the ``math`` module (no numpy overhead on floats); the
    vectorised variant uses numpy and accepts arrays.
    """
    return sp.lambdify(args, list(exprs), modules="numpy" if vectorized else "math",
                       cse=True)


@dataclass(frozen=True, eq=False)
class BacksteppingDesign:
    """Result of the symbolic design for one :class:`StrictFeedbackModel`.

    Attributes
    ----------
    model : StrictFeedbackModel
    yr : tuple of sympy.Symbol
        ``y_r, y_r', ..., y_r^(rho+1)``.
    a_hat, k_hat : tuple of sympy.Symbol
        Estimates ``a_hat`` (q) and ``k_hat`` (m + 1) of (11)-(13).
    c : tuple of sympy.Symbol
        Design gains ``c_1 .. c_rho``.
    Gamma : sympy.Matrix
        Symbolic adaptation gain (q x q) used by the tuning functions.
    g, g_dot : sympy.Symbol
        The high-gain value ``exp(f(t))`` of (8) and its time derivative.
    z : list of sympy.Expr
        Error coordinates (5).
    alpha : list of sympy.Expr
        Stabilising functions (6) and (8); ``alpha[-1]`` is ``alpha_rho``.
    w : list of sympy.Matrix
        Regressors ``omega_i`` of (6) and (9) (q-vectors).
    tau : list of sympy.Matrix
        Tuning functions ``tau_i``; ``tau[-1]`` drives ``a_hat' = Gamma tau_rho`` (12).
    omega : sympy.Matrix
        ``[alpha_rho, beta_1, ..., beta_m]`` of (10).
    uc : list of sympy.Expr
        The control law (11).
    uc_dot : list of sympy.Expr
        Exact time derivative of (11) along the loop (NOTES.md item 5), in
        terms of the rate symbols ``x_dot``, ``xi_dot``, ``a_hat_dot``,
        ``k_hat_dot``.
    x_dot, xi_dot, a_hat_dot, k_hat_dot : tuple of sympy.Symbol
        Rate symbols.
    """

    model: object
    yr: tuple
    a_hat: tuple
    k_hat: tuple
    c: tuple
    Gamma: sp.Matrix
    g: sp.Symbol
    g_dot: sp.Symbol
    z: list
    alpha: list
    w: list
    tau: list
    omega: sp.Matrix
    uc: list
    uc_dot: list
    x_dot: tuple
    xi_dot: tuple
    a_hat_dot: tuple
    k_hat_dot: tuple

    @property
    def controller_args(self):
        """Flat argument list of the compiled functions.

        :attr:`input_symbols` (in the controller block's input order), then
        ``t, g, g_dot``, then ``c`` and ``Gamma`` (row-major).
        """
        return (self.input_symbols + [self.model.t, self.g, self.g_dot]
                + list(self.c) + list(self.Gamma))

    @functools.cached_property
    def controller_outputs(self):
        """Expressions ``uc, uc_dot, z, alpha_rho, tau_rho, omega``, flat."""
        return (list(self.uc) + list(self.uc_dot) + list(self.z)
                + [self.alpha[-1]] + list(self.tau[-1]) + list(self.omega))

    @functools.cached_property
    def command_outputs(self):
        """The outputs that do not depend on the rates: all but ``uc_dot``."""
        return (list(self.uc) + list(self.z) + [self.alpha[-1]]
                + list(self.tau[-1]) + list(self.omega))

    @functools.cached_property
    def command_function(self):
        """Compiled :attr:`command_outputs` of :attr:`controller_args`."""
        return _compile(self.controller_args, self.command_outputs)

    @functools.cached_property
    def rate_function(self):
        """Compiled ``uc_dot`` of :attr:`controller_args`."""
        return _compile(self.controller_args, self.uc_dot)

    @functools.cached_property
    def vectorized_functions(self):
        """numpy variants of (:attr:`command_function`, :attr:`rate_function`)."""
        return (_compile(self.controller_args, self.command_outputs, True),
                _compile(self.controller_args, self.uc_dot, True))

    @functools.cached_property
    def input_symbols(self):
        """The symbols of :attr:`controller_args` fed by the block's inputs."""
        m = self.model
        return (list(m.x) + list(m.xi) + list(self.a_hat) + list(self.k_hat)
                + list(self.yr) + list(self.x_dot) + list(self.xi_dot)
                + list(self.a_hat_dot) + list(self.k_hat_dot))

    @functools.cached_property
    def jacobian_function(self):
        """Compiled Jacobian of :attr:`controller_outputs` w.r.t. the inputs.

        Returns the flat row-major list of the ``(n_outputs, n_inputs)``
        matrix.
        """
        jac = sp.Matrix(self.controller_outputs).jacobian(self.input_symbols)
        return _compile(self.controller_args, list(jac))


def _grad(expr, symbols):
    return sp.Matrix([[sp.diff(expr, s) for s in symbols]])


@functools.lru_cache(maxsize=32)
def design_backstepping(model):
    """Derive the tuning-function design (5)-(13) for ``model``.

    Parameters
    ----------
    model : StrictFeedbackModel

    Returns
    -------
    BacksteppingDesign
        Symbolic expressions and compiled functions; cached per model.
    """
    rho, q, mm = model.rho, model.q, model.m
    x, xi, t = model.x, model.xi, model.t
    yr = sp.symbols(f"y_r0:{rho + 2}")
    a_hat = sp.symbols(f"a_hat1:{q + 1}")
    k_hat = sp.symbols(f"k_hat1:{mm + 2}")
    c = sp.symbols(f"c1:{rho + 1}", positive=True)
    Gamma = sp.Matrix(q, q, lambda i, j: sp.Symbol(f"Gamma_{i + 1}{j + 1}"))
    g, g_dot = sp.symbols("g g_dot")
    a_hat_v = sp.Matrix(a_hat)
    phi = [model.phi[i, :].T for i in range(rho)]

    z, alpha, w, tau = [], [], [], []
    for i in range(rho):  # step i + 1 of the paper
        if i == 0:
            z_i = x[0] - yr[0]
            w_i = phi[0]
            tau_i = w_i * z_i
            alpha_i = -c[0] * z_i - (w_i.T * a_hat_v)[0]
        else:
            prev = alpha[i - 1]
            z_i = x[i] - yr[i] - prev
            w_i = phi[i] - sum((sp.diff(prev, x[k]) * phi[k] for k in range(i)),
                               sp.zeros(q, 1))
            tau_i = tau[i - 1] + w_i * z_i
            dprev_da = _grad(prev, a_hat)
            alpha_i = (-z[i - 1] - c[i] * z_i - (w_i.T * a_hat_v)[0]
                       + sum(sp.diff(prev, x[k]) * x[k + 1]
                             + sp.diff(prev, yr[k]) * yr[k + 1] for k in range(i))
                       + (dprev_da * Gamma * tau_i)[0]
                       + sum(((z[k] * _grad(alpha[k - 1], a_hat) * Gamma * w_i)[0]
                              for k in range(1, i)), sp.Integer(0)))
        if i == rho - 1:
            beta_sq = sum(b**2 for b in model.beta)
            alpha_i = (alpha_i - model.phi0 + yr[rho]
                       - g * z_i - g * model.delta**2 * z_i - g * beta_sq * z_i)
        z.append(z_i)
        w.append(w_i)
        tau.append(tau_i)
        alpha.append(alpha_i)

    omega = sp.Matrix([alpha[-1], *model.beta])
    k_dot_omega = (sp.Matrix([k_hat]) * omega)[0]
    uc = [model.b_sign[j] / model.beta[j] * k_dot_omega for j in range(mm)]

    x_dot = sp.symbols(f"x_dot1:{rho + 1}")
    xi_dot = sp.symbols(f"xi_dot1:{model.nz + 1}") if model.nz else ()
    a_hat_dot = sp.symbols(f"a_hat_dot1:{q + 1}")
    k_hat_dot = sp.symbols(f"k_hat_dot1:{mm + 2}")
    chain = (list(zip(x, x_dot)) + list(zip(xi, xi_dot))
             + list(zip(a_hat, a_hat_dot)) + list(zip(k_hat, k_hat_dot))
             + [(yr[k], yr[k + 1]) for k in range(rho + 1)] + [(g, g_dot)])
    uc_dot = []
    for u in uc:
        total = sp.diff(u, t)
        for s, rate in chain:
            total += sp.diff(u, s) * rate
        uc_dot.append(total)

    return BacksteppingDesign(
        model=model, yr=yr, a_hat=a_hat, k_hat=k_hat, c=c, Gamma=Gamma, g=g,
        g_dot=g_dot, z=z, alpha=alpha, w=w, tau=tau, omega=omega, uc=uc,
        uc_dot=uc_dot, x_dot=x_dot, xi_dot=tuple(xi_dot), a_hat_dot=a_hat_dot,
        k_hat_dot=k_hat_dot)
