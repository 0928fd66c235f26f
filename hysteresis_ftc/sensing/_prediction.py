"""The filters' one-period plant prediction, printed for numba.

:meth:`DiscreteModel.predict <hysteresis_ftc.sensing._discrete.DiscreteModel.predict>`
integrates every sigma point of a filter (or of a bank of filters) over a
period with classical Runge-Kutta steps, the actuator outputs along the
lag's path given. With numpy, each of its four stages a step is a dozen
small array operations; here the same steps are one compiled loop over the
rows, the plant's rate printed from the same expressions the numpy path
evaluates (the declared plant (1) with the nominal ``a`` and ``b``, built
once in ``DiscreteModel``). Everything else of the filters -- the sigma
points, the unscented transform, the update, the multiple-model mixing --
stays filterpy's.

``plant_rk4(X, n, V, mode, coef, h, S)``
    advances the first ``n`` columns of the rows of ``X`` in place by ``S``
    steps of length ``h``; ``V[j, k]`` is actuator ``j``'s output at the
    half step ``k`` (``2 S + 1`` of them), and the plant input ``j`` of row
    ``r`` is ``V[j, k]`` (``mode[r, j] == 0``), ``coef[r, j] * V[j, k]``
    (``1``, a partial loss of effectiveness) or ``coef[r, j]`` (``2``, a
    stuck actuator), as :class:`InputMap` says.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
from sympy.printing.pycode import pycode

__all__ = ["InputMap", "plant_rk4", "prediction_source"]


@dataclass(frozen=True)
class InputMap:
    """Each sigma point's plant inputs from the actuator outputs ``v``.

    Attributes
    ----------
    mode : numpy.ndarray of int64, shape (N, m)
        ``0``: the input is ``v``; ``1``: ``coef * v``; ``2``: ``coef``.
    coef : numpy.ndarray, shape (N, m)
    """

    mode: np.ndarray
    coef: np.ndarray

    @classmethod
    def healthy(cls, rows: int, m: int) -> InputMap:
        """Every input is its actuator's output."""
        return cls(np.zeros((rows, m), dtype=np.int64), np.ones((rows, m)))

    def __call__(self, v: np.ndarray, X: np.ndarray) -> np.ndarray:
        """The plant inputs ``(N, m)`` under the actuator outputs ``v`` ``(m,)``."""
        v = np.broadcast_to(v, self.coef.shape)
        return np.where(self.mode == 2, self.coef,
                        np.where(self.mode == 1, self.coef * v, v))


def prediction_source(states, inputs, rates) -> str:
    """The numba source of ``plant_rk4`` for the rate ``rates(states, inputs)``.

    Parameters
    ----------
    states, inputs : sequence of sympy.Symbol
        The plant state ``[x, xi]`` and the plant inputs.
    rates : sequence of sympy expressions
        The rate of each state.

    Returns
    -------
    str
    """
    names = {s: sp.Symbol(f"_x{i}") for i, s in enumerate(states)}
    names.update({s: sp.Symbol(f"_u{j}") for j, s in enumerate(inputs)})
    common, reduced = sp.cse([sp.sympify(r).xreplace(names) for r in rates],
                             symbols=sp.numbered_symbols("_c"))
    body = [f"    _x{i} = x[{i}]" for i in range(len(states))]
    body += [f"    _u{j} = u[{j}]" for j in range(len(inputs))]
    body += [f"    {c} = {pycode(e, fully_qualified_modules=True)}" for c, e in common]
    body += [f"    out[{i}] = {pycode(e, fully_qualified_modules=True)}"
             for i, e in enumerate(reduced)]
    return "\n".join([
        "import math", "", "import numpy as np", "",
        "",
        "@jit('void(float64[::1], float64[::1], float64[::1])')",
        "def plant_rate(x, u, out):",
        "    # the declared plant (1), nominal a and b",
        *body, "",
        "",
        "@jit('void(int64, int64, float64[:, ::1], int64[:, ::1], float64[:, ::1], "
        "float64[::1])')",
        "def _inputs(r, k, V, mode, coef, u):",
        "    for j in range(u.shape[0]):",
        "        if mode[r, j] == 2:",
        "            u[j] = coef[r, j]",
        "        elif mode[r, j] == 1:",
        "            u[j] = coef[r, j] * V[j, k]",
        "        else:",
        "            u[j] = V[j, k]",
        "",
        "",
        "@jit('void(float64[:, ::1], int64, float64[:, ::1], int64[:, ::1], "
        "float64[:, ::1], float64, int64)')",
        "def plant_rk4(X, n, V, mode, coef, h, S):",
        "    x = np.empty(n)",
        "    xs = np.empty(n)",
        "    k1 = np.empty(n)",
        "    k2 = np.empty(n)",
        "    k3 = np.empty(n)",
        "    k4 = np.empty(n)",
        "    u = np.empty(V.shape[0])",
        "    for r in range(X.shape[0]):",
        "        for i in range(n):",
        "            x[i] = X[r, i]",
        "        for s in range(S):",
        "            _inputs(r, 2 * s, V, mode, coef, u)",
        "            plant_rate(x, u, k1)",
        "            _inputs(r, 2 * s + 1, V, mode, coef, u)",
        "            for i in range(n):",
        "                xs[i] = x[i] + 0.5 * h * k1[i]",
        "            plant_rate(xs, u, k2)",
        "            for i in range(n):",
        "                xs[i] = x[i] + 0.5 * h * k2[i]",
        "            plant_rate(xs, u, k3)",
        "            _inputs(r, 2 * s + 2, V, mode, coef, u)",
        "            for i in range(n):",
        "                xs[i] = x[i] + h * k3[i]",
        "            plant_rate(xs, u, k4)",
        "            for i in range(n):",
        "                x[i] = x[i] + h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i])",
        "        for i in range(n):",
        "            X[r, i] = x[i]",
        ""])


def plant_rk4(states, inputs, rates):
    """The compiled ``plant_rk4`` of a plant, or ``None`` without numba.

    Parameters
    ----------
    states, inputs, rates
        As for :func:`prediction_source`.

    Returns
    -------
    callable or None
    """
    from ..codegen import load, numba_available

    if not numba_available():
        return None
    source = prediction_source(states, inputs, rates)
    return load(source, "numba", names=("plant_rk4",))["plant_rk4"]
