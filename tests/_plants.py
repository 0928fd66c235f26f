"""Small test plants of the class (1), declared twice: once in sympy for the
package, once in numpy for the tests' independent formulas.

Each :class:`TestPlant` holds the :class:`StrictFeedbackModel` (what the
controller knows), the truth only the plant knows (``a``, ``b``, ``eta``,
``d``), and hand-written numpy versions of ``beta_j(x)``, ``delta(x, t)``,
``eta(x, t)``, ``d(t)`` that the tests use instead of anything the package
derives. The zero dynamics are stable (``xi' = -xi + x1 + ...``), so
Assumption 4 holds.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from hysteresis_ftc import StrictFeedbackModel

t = sp.Symbol("t")
x1, x2, x3, x4, x5, x6 = sp.symbols("x1 x2 x3 x4 x5 x6")
w1 = sp.Symbol("w1")  # zero-dynamics state


@dataclass(frozen=True)
class TestPlant:
    """One test plant: its model, its truth, and numpy twins of its functions."""

    __test__ = False  # not a pytest class

    name: str
    model: StrictFeedbackModel
    a: tuple
    b: tuple
    eta: sp.Expr
    d: sp.Expr
    beta_np: object  # beta_np(x) -> array (m,)
    delta_np: object  # delta_np(x, t) -> float
    eta_np: object  # eta_np(x, t) -> float
    d_np: object  # d_np(t) -> float
    d_bound: float = 0.0  # sup |d(t)|, the D-bar of (22)
    x0: tuple = ()
    xi0: tuple = ()
    notes: str = field(default="", compare=False)

    @property
    def rho(self):
        return self.model.rho

    @property
    def m(self):
        return self.model.m

    @property
    def q(self):
        return self.model.q

    @property
    def nz(self):
        return self.model.nz

    def truth(self):
        """Keywords of ``closed_loop`` for the plant's truth."""
        return dict(a=list(self.a), b=list(self.b), eta=self.eta, d=self.d)


def rho1_zero_dynamics():
    """rho = 1, q = 2, m = 2, one zero-dynamics state.

    ``x1' = 0.3 sin(w) + a1 sin(x1) + a2 x1 + b1 (2 + cos x1) u1
    + b2 (1 + x1^2 / 2) u2 + d + eta``, ``w' = -w + x1 + 0.2 a2 cos(x1)``.
    """
    model = StrictFeedbackModel(
        x=[x1], xi=[w1], t=t,
        phi=[[sp.sin(x1), x1]],
        phi0=sp.Rational(3, 10) * sp.sin(w1),
        beta=[2 + sp.cos(x1), 1 + x1**2 / 2], b_sign=[1, -1],
        delta=sp.Rational(1, 2) * (1 + x1**2),
        psi=[-w1 + x1], phi_xi=[[0, sp.Rational(1, 5) * sp.cos(x1)]],
        name="rho1_zero_dynamics")
    return TestPlant(
        name=model.name, model=model, a=(1.2, -0.7), b=(1.5, -0.8),
        eta=sp.Rational(2, 5) * sp.sin(2 * t) * (1 + x1**2),
        d=sp.Rational(3, 10) * sp.cos(t),
        beta_np=lambda x: np.array([2 + np.cos(x[0]), 1 + x[0]**2 / 2]),
        delta_np=lambda x, tt: 0.5 * (1 + x[0]**2),
        eta_np=lambda x, tt: 0.4 * np.sin(2 * tt) * (1 + x[0]**2),
        d_np=lambda tt: 0.3 * np.cos(tt), d_bound=0.3,
        x0=(0.4,), xi0=(-0.5,))


def rho2_three_inputs():
    """rho = 2, q = 1, m = 3, no zero dynamics.

    ``x1' = x2 + a sin(x1)``,
    ``x2' = -x2/2 + a (cos x1 + x2/2) + sum_j b_j beta_j u_j + d + eta``.
    """
    model = StrictFeedbackModel(
        x=[x1, x2], t=t,
        phi=[sp.sin(x1), sp.cos(x1) + x2 / 2],
        phi0=-x2 / 2,
        beta=[sp.Rational(3, 2) + sp.sin(x1) / 2, 1 + x2**2 / 5,
              sp.Rational(4, 5) + sp.cos(x1 + x2) / 10],
        b_sign=[1, 1, -1],
        delta=(x1**2 + x2**2) / 5, name="rho2_three_inputs")
    return TestPlant(
        name=model.name, model=model, a=(1.5,), b=(1.0, 0.7, -1.2),
        eta=(x1**2 * sp.sin(t) + x2**2 * sp.cos(3 * t)) / 10,
        d=sp.sin(2 * t) / 5 + sp.Rational(1, 10),
        beta_np=lambda x: np.array([1.5 + np.sin(x[0]) / 2, 1 + x[1]**2 / 5,
                                    0.8 + np.cos(x[0] + x[1]) / 10]),
        delta_np=lambda x, tt: (x[0]**2 + x[1]**2) / 5,
        eta_np=lambda x, tt: (x[0]**2 * np.sin(tt) + x[1]**2 * np.cos(3 * tt)) / 10,
        d_np=lambda tt: np.sin(2 * tt) / 5 + 0.1, d_bound=0.3,
        x0=(0.3, -0.2))


def rho3_zero_dynamics():
    """rho = 3, q = 2, m = 2, one zero-dynamics state.

    ``x1' = x2 + a1 sin(x1)``, ``x2' = x3 + a2 sin(x2) + a1 x1 / 2``,
    ``x3' = 0.3 sin(w) + a1 cos(x1) + a2 x3 / 2 + b1 (1 + cos^2 x1 / 2) u1
    + b2 (2 + sin x3) u2 + d + eta``, ``w' = -w + x1 + 0.1 a2 cos(x2)``.
    The regressor ``phi_1`` is nonzero, so the last step carries the
    ``z_2 d(alpha_1)/d(a_hat) Gamma omega_3`` term of Theory, item 6.
    """
    model = StrictFeedbackModel(
        x=[x1, x2, x3], xi=[w1], t=t,
        phi=[[sp.sin(x1), 0], [x1 / 2, sp.sin(x2)], [sp.cos(x1), x3 / 2]],
        phi0=sp.Rational(3, 10) * sp.sin(w1),
        beta=[1 + sp.cos(x1)**2 / 2, 2 + sp.sin(x3)], b_sign=[-1, 1],
        delta=sp.Rational(3, 10) * (1 + x1**2),
        psi=[-w1 + x1], phi_xi=[[0, sp.Rational(1, 10) * sp.cos(x2)]],
        name="rho3_zero_dynamics")
    return TestPlant(
        name=model.name, model=model, a=(0.8, -0.5), b=(-1.3, 0.9),
        eta=sp.Rational(3, 10) * sp.sin(t) * x1**2,
        d=sp.sin(3 * t) / 5,
        beta_np=lambda x: np.array([1 + np.cos(x[0])**2 / 2, 2 + np.sin(x[2])]),
        delta_np=lambda x, tt: 0.3 * (1 + x[0]**2),
        eta_np=lambda x, tt: 0.3 * np.sin(tt) * x[0]**2,
        d_np=lambda tt: np.sin(3 * tt) / 5, d_bound=0.2,
        x0=(0.2, 0.0, 0.0), xi0=(0.3,))


def rho4_chain():
    """rho = 4, q = 1, m = 2, no zero dynamics.

    ``x1' = x2 + a sin(x1)``, ``x2' = x3 + a x1 x2 / 4``,
    ``x3' = x4 + a cos(x2)``, ``x4' = a x4 / 3 + b1 (1 + x1^2/4) u1
    + b2 (2 + cos x3) u2 + d + eta``. Two terms in the sum of Theory, item 6,
    and the ``z_2`` term already in ``alpha_3``.
    """
    model = StrictFeedbackModel(
        x=[x1, x2, x3, x4], t=t,
        phi=[sp.sin(x1), x1 * x2 / 4, sp.cos(x2), x4 / 3],
        beta=[1 + x1**2 / 4, 2 + sp.cos(x3)], b_sign=[1, 1],
        delta=(1 + x2**2) / 4, name="rho4_chain")
    return TestPlant(
        name=model.name, model=model, a=(0.7,), b=(1.0, 0.5),
        eta=sp.cos(2 * t) * (1 + x2**2) / 5, d=sp.Rational(1, 4),
        beta_np=lambda x: np.array([1 + x[0]**2 / 4, 2 + np.cos(x[2])]),
        delta_np=lambda x, tt: (1 + x[1]**2) / 4,
        eta_np=lambda x, tt: np.cos(2 * tt) * (1 + x[1]**2) / 5,
        d_np=lambda tt: 0.25, d_bound=0.25,
        x0=(0.1, 0.0, 0.0, 0.0))


def rho5_chain():
    """rho = 5, q = 1, m = 2, no zero dynamics.

    ``x1' = x2 + a sin(x1)``, ``x2' = x3 + a x1 x2 / 4``,
    ``x3' = x4 + a cos(x2)``, ``x4' = x5 + a sin(x3) x4 / 3``,
    ``x5' = a x5 / 3 + b1 (1 + x1^2/4) u1 + b2 (2 + cos x3) u2 + d + eta``.
    """
    model = StrictFeedbackModel(
        x=[x1, x2, x3, x4, x5], t=t,
        phi=[sp.sin(x1), x1 * x2 / 4, sp.cos(x2), sp.sin(x3) * x4 / 3, x5 / 3],
        beta=[1 + x1**2 / 4, 2 + sp.cos(x3)], b_sign=[1, 1],
        delta=(1 + x2**2) / 4, name="rho5_chain")
    return TestPlant(
        name=model.name, model=model, a=(0.7,), b=(1.0, 0.5),
        eta=sp.cos(2 * t) * (1 + x2**2) / 5, d=sp.Rational(1, 4),
        beta_np=lambda x: np.array([1 + x[0]**2 / 4, 2 + np.cos(x[2])]),
        delta_np=lambda x, tt: (1 + x[1]**2) / 4,
        eta_np=lambda x, tt: np.cos(2 * tt) * (1 + x[1]**2) / 5,
        d_np=lambda tt: 0.25, d_bound=0.25,
        x0=(0.1, 0.0, 0.0, 0.0, 0.0))


def rho6_zero_dynamics():
    """rho = 6, q = 2, m = 2, one zero-dynamics state; bounded regressors.

    ``x_i' = x_(i+1) + a^T phi_i`` with ``phi_1 = [sin x1, 0]``,
    ``phi_2 = [0, sin x2 / 2]``, ``phi_3 = [cos(x1) / 2, 0]``,
    ``phi_4 = [sin(x3) / 3, sin(x4) / 2]``, ``phi_5 = [0, cos(x4) / 3]``,
    ``x6' = 0.3 sin(w) + a^T [sin(x6) / 3, cos(x2) / 2] + b1 (1 + cos^2 x1 / 2)
    u1 + b2 (2 + sin x3) u2 + d + eta``, ``w' = -w + x1 + 0.1 a2 cos(x2)``.
    The nested terms of a rho = 6 design grow fast with the states (a
    product of regressors per step); bounded regressors keep them within
    what a difference quotient in double precision resolves.
    """
    model = StrictFeedbackModel(
        x=[x1, x2, x3, x4, x5, x6], xi=[w1], t=t,
        phi=[[sp.sin(x1), 0], [0, sp.sin(x2) / 2], [sp.cos(x1) / 2, 0],
             [sp.sin(x3) / 3, sp.sin(x4) / 2], [0, sp.cos(x4) / 3],
             [sp.sin(x6) / 3, sp.cos(x2) / 2]],
        phi0=sp.Rational(3, 10) * sp.sin(w1),
        beta=[1 + sp.cos(x1)**2 / 2, 2 + sp.sin(x3)], b_sign=[-1, 1],
        delta=sp.Rational(3, 10) * (1 + x1**2),
        psi=[-w1 + x1], phi_xi=[[0, sp.Rational(1, 10) * sp.cos(x2)]],
        name="rho6_zero_dynamics")
    return TestPlant(
        name=model.name, model=model, a=(0.8, -0.5), b=(-1.3, 0.9),
        eta=sp.Rational(3, 10) * sp.sin(t) * x1**2,
        d=sp.sin(3 * t) / 5,
        beta_np=lambda x: np.array([1 + np.cos(x[0])**2 / 2, 2 + np.sin(x[2])]),
        delta_np=lambda x, tt: 0.3 * (1 + x[0]**2),
        eta_np=lambda x, tt: 0.3 * np.sin(tt) * x[0]**2,
        d_np=lambda tt: np.sin(3 * tt) / 5, d_bound=0.2,
        x0=(0.2, 0.0, 0.0, 0.0, 0.0, 0.0), xi0=(0.3,))


PLANTS = {f.__name__: f for f in (rho1_zero_dynamics, rho2_three_inputs,
                                  rho3_zero_dynamics, rho4_chain, rho5_chain,
                                  rho6_zero_dynamics)}


@functools.cache
def get(name):
    """The plant ``name``, built once per session (the design is cached per model)."""
    return PLANTS[name]()
