"""The strict-feedback plant (1), with what only the plant knows."""

from __future__ import annotations

import functools

import control as ct
import numpy as np
import sympy as sp

from .. import _kernel as cg
from .._kernel import Kernel, Stage
from .._meta import attach
from .._model import StrictFeedbackModel
from .._validation import check_expr, check_name, check_vector, fail

__all__ = ["plant"]

_CALLER = "plant"


def _time_function(name, value, model, allowed, what):
    """Turn ``eta`` or ``d`` into (sympy expression or None, callable or None)."""
    if value is None:
        return sp.Integer(0), None
    if callable(value) and not isinstance(value, sp.Basic):
        return sp.Integer(0), value
    expr = check_expr(_CALLER, name, value,
                      f"None, a sympy expression of {what} or a callable")
    extra = expr.free_symbols - set(allowed)
    if extra:
        fail(_CALLER, name, f"an expression of {what} only (it uses "
             f"{', '.join(sorted(map(str, extra)))})", value)
    return expr, None


class _PlantCode:
    """Compiled right-hand side of (1) for one model, ``eta`` and ``d``.

    Arguments of every function: ``t, x..., xi..., u..., a..., b...``.
    Cached per (model, eta, d), so rebuilding a loop for each run of a
    study does not compile again.
    """

    def __init__(self, model, eta_expr, d_expr):
        t, rho, m = model.t, model.rho, model.m
        u_sym = sp.symbols(f"u1:{m + 1}")
        a_vec = sp.Matrix(model.a_symbols)
        b_sym = sp.symbols(f"b1:{m + 1}")
        rhs = [model.x[i + 1] + (model.phi[i, :] * a_vec)[0] for i in range(rho - 1)]
        rhs.append(model.phi0 + (model.phi[rho - 1, :] * a_vec)[0]
                   + sum(b_sym[j] * model.beta[j] * u_sym[j] for j in range(m))
                   + eta_expr + d_expr)
        rhs += list(model.psi + model.phi_xi * a_vec)
        self.rhs = rhs
        self.args = [t, *model.x, *model.xi, *u_sym, *model.a_symbols, *b_sym]
        self.wrt = [*model.x, *model.xi, *u_sym]
        self.m = m
        self.scalar = sp.lambdify(self.args, rhs, modules="math", cse=True)

    def symbolic_form(self):
        """(1) for code generation: parameters ``a`` then ``b``."""
        n, m = len(self.wrt) - self.m, self.m
        X, U = cg.state_symbols(n), cg.input_symbols(m)
        P = cg.param_symbols(len(self.args) - 1 - n - m)
        canon = dict(zip(self.args, (cg.T, *X, *U, *P)))
        rhs = [sp.sympify(e).xreplace(canon) for e in self.rhs]
        return [*X, X[0], *rhs], rhs

    @functools.cached_property
    def vectorized(self):
        return sp.lambdify(self.args, self.rhs, modules="numpy", cse=True)

    @functools.cached_property
    def jacobian(self):
        J = sp.Matrix(self.rhs).jacobian(self.wrt)
        return sp.lambdify(self.args, list(J), modules="math", cse=True)


@functools.lru_cache(maxsize=64)
def _plant_code(model, eta_expr, d_expr):
    return _PlantCode(model, eta_expr, d_expr)


def plant(model, *, name="plant", a=None, b=None, eta=None, d=None, x0=None,
          xi0=None):
    """The plant (1) of ``model`` with its true parameters.

    Parameters
    ----------
    model : StrictFeedbackModel
        The declared plant class.
    name : str, default="plant"
    a : sequence of q floats, default=zeros
        True parameter vector ``a`` (unknown to the controller).
    b : sequence of m floats, default=``model.b_sign``
        True input gains ``b_j``; their signs must be ``model.b_sign``.
    eta : None, sympy expression of ``x, xi, t``, or callable ``eta(t, x)``
        Modelling error in the last equation; the controller only knows
        the bound ``model.delta``.
    d : None, sympy expression of ``t``, or callable ``d(t)``
        Bounded disturbance in the last equation.
    x0 : sequence of rho floats, default=zeros
        Initial chain state.
    xi0 : sequence of nz floats, default=zeros
        Initial zero-dynamics state.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``u[j]``; states ``x[i]``, ``xi[i]``; outputs ``x[i]``,
        ``xi[i]``, ``y`` and the state derivative ``x_dot[i]``, ``xi_dot[i]``
        (from which the exact command derivative is formed without an
        algebraic loop: NOTES.md item 5).
    """
    if not isinstance(model, StrictFeedbackModel):
        fail(_CALLER, "model", "a StrictFeedbackModel", model, TypeError)
    name = check_name(_CALLER, name)
    rho, q, m, nz = model.rho, model.q, model.m, model.nz
    a = np.zeros(q) if a is None else check_vector(_CALLER, "a", a, length=q)
    if b is None:
        b = np.array(model.b_sign, dtype=float)
    else:
        b = check_vector(_CALLER, "b", b, length=m)
        if np.any(np.sign(b) != np.array(model.b_sign)):
            fail(_CALLER, "b", f"nonzero with the model's signs {list(model.b_sign)}", b)
    x0 = np.zeros(rho) if x0 is None else check_vector(_CALLER, "x0", x0, length=rho)
    xi0 = np.zeros(nz) if xi0 is None else check_vector(_CALLER, "xi0", xi0, length=nz)

    t = model.t
    eta_expr, eta_fun = _time_function("eta", eta, model, model.x + model.xi + (t,),
                                       "x, xi and t")
    d_expr, d_fun = _time_function("d", d, model, (t,), "t")

    code = _plant_code(model, eta_expr, d_expr)
    fun = code.scalar
    consts = [*a.tolist(), *b.tolist()]
    n = rho + nz

    def derivative(t, xs, us):
        dx = fun(t, *xs, *us, *consts)
        if eta_fun is not None:
            dx[rho - 1] += float(eta_fun(t, np.asarray(xs[:rho])))
        if d_fun is not None:
            dx[rho - 1] += float(d_fun(t))
        return dx

    def derivative_vectorized(t, xs, us):
        dx = [np.broadcast_to(v, t.shape).astype(float)
              for v in code.vectorized(t, *xs, *us, *consts)]
        if eta_fun is not None:
            X = np.array(xs[:rho])
            dx[rho - 1] = dx[rho - 1] + np.array(
                [float(eta_fun(tk, X[:, k])) for k, tk in enumerate(t)])
        if d_fun is not None:
            dx[rho - 1] = dx[rho - 1] + np.array([float(d_fun(tk)) for tk in t])
        return dx

    def state_outputs(t, xs, us):
        return [*xs, xs[0]]

    def jacobian(t, xs, us):
        J = np.array(code.jacobian(t, *xs, *us, *consts), dtype=float).reshape(n, n + m)
        Hx = np.zeros((2 * n + 1, n))
        Hx[:n] = np.eye(n)
        Hx[n, 0] = 1.0
        Hx[n + 1:] = J[:, :n]
        Hu = np.zeros((2 * n + 1, m))
        Hu[n + 1:] = J[:, n:]
        return J[:, :n], J[:, n:], Hx, Hu

    exact = eta_fun is None and d_fun is None
    symbolic = (cg.Symbolic(key=("plant", model, eta_expr, d_expr), params=tuple(consts),
                            build=code.symbolic_form) if exact else None)
    kernel = Kernel(
        stages=(Stage(tuple(range(n + 1)), (), state_outputs, state_outputs),
                Stage(tuple(range(n + 1, 2 * n + 1)), tuple(range(m)), derivative,
                      derivative_vectorized)),
        update=derivative, jacobian=jacobian if exact else None, name=name,
        derivative_outputs=tuple(range(n + 1, 2 * n + 1)), symbolic=symbolic)

    def update(t, x, u, params):
        return np.array(derivative(t, x.tolist(), u.tolist()))

    def output(t, x, u, params):
        out = np.empty(2 * n + 1)
        out[:n] = x
        out[n] = x[0]
        out[n + 1:] = derivative(t, x.tolist(), u.tolist())
        return out

    x_names = [f"x[{i}]" for i in range(rho)] + [f"xi[{i}]" for i in range(nz)]
    dot_names = ([f"x_dot[{i}]" for i in range(rho)]
                 + [f"xi_dot[{i}]" for i in range(nz)])
    sys = ct.nlsys(update, output, name=name,
                   inputs=[f"u[{j}]" for j in range(m)],
                   outputs=x_names + ["y"] + dot_names, states=x_names)
    return attach(sys, factory="plant", kernel=kernel, x0=np.concatenate([x0, xi0]),
                  params=dict(model=model, a=a, b=b, eta=eta, d=d, x0=x0, xi0=xi0),
                  guards=(model.beta_guard(),))
