"""The strict-feedback plant (1), with what only the plant knows."""

from __future__ import annotations

from typing import Any

import control as ct
import numpy as np
import sympy as sp
from sympy.utilities.lambdify import implemented_function

from ..declare import Law, Param, check_expr, check_name, factory, fail, record_of
from ..design import StrictFeedbackModel

__all__ = ["plant", "LAW"]

_CALLER = "plant"


def _time_function(name, value, allowed, what):
    """``eta`` or ``d`` as a sympy expression, or a callable kept as it is."""
    if value is None:
        return sp.Integer(0)
    if callable(value) and not isinstance(value, sp.Basic):
        return value
    expr = check_expr(_CALLER, name, value,
                      f"None, a sympy expression of {what} or a callable")
    extra = expr.free_symbols - set(allowed)
    if extra:
        fail(_CALLER, name, f"an expression of {what} only (it uses "
             f"{', '.join(sorted(map(str, extra)))})", value)
    return expr


def _applied(term, name, t, x):
    """A callable ``eta(t, x)`` or ``d(t)`` as a sympy function the code calls."""
    if isinstance(term, sp.Basic):
        return term
    if name == "d":
        def call(tt):
            if np.ndim(tt):
                return np.array([float(term(tk)) for tk in np.ravel(tt)])
            return float(term(tt))
        return implemented_function(sp.Function("d_user"), call)(t)

    def call_eta(tt, *xs):
        if np.ndim(tt) or any(np.ndim(v) for v in xs):
            T, *X = np.broadcast_arrays(tt, *xs)
            return np.array([float(term(tk, np.array([v[k] for v in X])))
                             for k, tk in enumerate(np.ravel(T))])
        return float(term(tt, np.array(xs)))
    return implemented_function(sp.Function("eta_user"), call_eta)(t, *x)


def _equations(t, x, u, p, structure):
    """(1): the chain, the last equation with the inputs, the zero dynamics."""
    model, eta, d = structure
    rho, m = model.rho, model.m
    X, XI = x[:rho], x[rho:]
    own = dict(zip([*model.x, *model.xi, model.t], [*X, *XI, t]))
    a = sp.Matrix(p["a"])

    def mine(e):
        return sp.sympify(e).xreplace(own)

    rhs = [X[i + 1] + mine((model.phi[i, :] * a)[0]) for i in range(rho - 1)]
    last = (model.phi0 + (model.phi[rho - 1, :] * a)[0]
            + sum(p["b"][j] * model.beta[j] * u[j] for j in range(m)))
    rhs.append(mine(last) + mine(_applied(eta, "eta", t, X)) + mine(_applied(d, "d", t, X)))
    rhs += [mine(e) for e in (model.psi + model.phi_xi * a)]
    return [*X, *XI, X[0], *rhs], rhs


def _ports(structure):
    model = structure[0]
    states = [f"x[{i}]" for i in range(model.rho)] + [f"xi[{i}]" for i in range(model.nz)]
    dots = ([f"x_dot[{i}]" for i in range(model.rho)]
            + [f"xi_dot[{i}]" for i in range(model.nz)])
    return states, [f"u[{j}]" for j in range(model.m)], states + ["y"] + dots


#: The declaration of the plant (1); its structure is the model with ``eta`` and ``d``.
LAW = Law(
    "plant",
    params=[
        Param("a", "True parameter vector ``a`` (unknown to the controller).",
              kind="vector", size=lambda s: s[0].q, fill=lambda s: np.zeros(s[0].q),
              default_doc="zeros"),
        Param("b", "True input gains ``b_j``, nonzero; their signs must be "
              "``model.b_sign`` (required when the model declares unknown control "
              "directions, ``b_sign=None``).", kind="vector", size=lambda s: s[0].m,
              fill=lambda s: np.array(s[0].b_sign, dtype=float),
              default_doc="model.b_sign"),
        Param("x0", "Initial chain state.", kind="vector", size=lambda s: s[0].rho,
              initial=True, fill=lambda s: np.zeros(s[0].rho), default_doc="zeros"),
        Param("xi0", "Initial zero-dynamics state.", kind="vector",
              size=lambda s: s[0].nz, min_size=0, initial=True,
              fill=lambda s: np.zeros(s[0].nz), default_doc="zeros"),
    ],
    ports=_ports,
    equations=_equations,
)


@factory(LAW.params, before=[
    ("model", "StrictFeedbackModel", "The declared plant class."),
    ("name", "str", "Block name used in the interconnection.")], after=[
    ("eta", "None, sympy expression of ``x, xi, t``, or callable ``eta(t, x)``",
     "Modelling error in the last equation; the controller only knows the bound "
     "``model.delta``."),
    ("d", "None, sympy expression of ``t``, or callable ``d(t)``",
     "Bounded disturbance in the last equation.")])
def plant(model: StrictFeedbackModel, *, name: str = "plant", a: Any = None, b: Any = None,
          eta: Any = None, d: Any = None, x0: Any = None,
          xi0: Any = None) -> ct.NonlinearIOSystem:
    """The plant (1) of ``model`` with its true parameters.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``u[j]``; states ``x[i]``, ``xi[i]``; outputs ``x[i]``,
        ``xi[i]``, ``y`` and the state derivative ``x_dot[i]``, ``xi_dot[i]``
        (from which the exact command derivative is formed without an
        algebraic loop: Theory, item 5). With a callable ``eta`` or ``d``
        the block has no symbolic form and runs on the ``"python"`` back
        end.

    Examples
    --------
    >>> from hysteresis_ftc.blocks import plant
    >>> from hysteresis_ftc.systems import paper
    >>> block = plant(paper.model(), a=[2.0], b=[1.0, 1.0], x0=[0.3, 0.0])
    >>> block.input_labels, block.output_labels
    (['u[0]', 'u[1]'], ['x[0]', 'x[1]', 'y', 'x_dot[0]', 'x_dot[1]'])
    >>> block.dynamics(0.0, [0.3, 0.0], [1.0, 1.0]).round(4).tolist()
    [2.18, 5.8705]
    """
    if not isinstance(model, StrictFeedbackModel):
        fail(_CALLER, "model", "a StrictFeedbackModel", model, TypeError)
    name = check_name(_CALLER, name)
    eta_term = _time_function("eta", eta, (*model.x, *model.xi, model.t), "x, xi and t")
    d_term = _time_function("d", d, (model.t,), "t")
    structure = (model, eta_term, d_term)
    if b is None and model.b_sign is None:
        fail(_CALLER, "b", f"a sequence of m = {model.m} nonzero floats: the model "
             "declares unknown control directions (b_sign=None), so the true b has no "
             "default", b)
    values = LAW.check(dict(a=a, b=b, x0=x0, xi0=xi0), structure)
    if model.b_sign is None:
        if np.any(values["b"] == 0):
            fail(_CALLER, "b", f"a sequence of m = {model.m} nonzero floats", b)
    elif np.any(np.sign(values["b"]) != np.array(model.b_sign)):
        fail(_CALLER, "b", f"nonzero with the model's signs {list(model.b_sign)}", b)
    sys = LAW.build(name, values, structure, info=dict(model=model, eta=eta, d=d))
    record_of(sys).guards = (model.beta_guard(),)  # simulate stops as beta_j -> 0
    return sys
