"""Parameter update laws (12) and (13)."""

from __future__ import annotations

from typing import Any

import control as ct
import numpy as np
import sympy as sp

from ..declare import Law, Param, check_name, factory, fail
from ..design import StrictFeedbackModel

__all__ = ["adaptive_laws", "LAW"]


def _equations(t, x, u, p, structure):
    """(12) ``a_hat' = Gamma tau_rho`` and (13) ``k_hat' = -Gamma_k omega z_rho``."""
    q, nk = structure
    tau, omega, z_rho = sp.Matrix(u[:q]), sp.Matrix(u[q:q + nk]), u[q + nk]
    rates = list(p["Gamma"] * tau) + list(-z_rho * (p["Gamma_k"] * omega))
    return list(x) + rates, rates


def _ports(structure):
    q, nk = structure
    states = [f"a_hat[{i}]" for i in range(q)] + [f"k_hat[{i}]" for i in range(nk)]
    inputs = ([f"tau[{i}]" for i in range(q)] + [f"omega[{i}]" for i in range(nk)]
              + ["z_rho"])
    outputs = (states + [f"a_hat_dot[{i}]" for i in range(q)]
               + [f"k_hat_dot[{i}]" for i in range(nk)])
    return states, inputs, outputs


#: The declaration of the update laws (12)-(13); the structure is ``(q, m + 1)``.
LAW = Law(
    "adaptive_laws",
    params=[
        Param("Gamma", "Adaptation gain of ``a_hat`` in (12). The controller's tuning "
              "functions use the same matrix: give both blocks the same value "
              "(``closed_loop`` does).", kind="spd", size=lambda s: s[0]),
        Param("Gamma_k", "Adaptation gain of ``k_hat`` in (13).", kind="spd",
              size=lambda s: s[1]),
        Param("a_hat0", "Initial ``a_hat``.", kind="vector", size=lambda s: s[0],
              initial=True, fill=lambda s: np.zeros(s[0]), default_doc="zeros"),
        Param("k_hat0", "Initial ``k_hat = [k_1, k_21, ..., k_2m]``.", kind="vector",
              size=lambda s: s[1], initial=True,
              fill=lambda s: np.r_[1.0, np.zeros(s[1] - 1)], default_doc="[1, 0, ..., 0]"),
    ],
    ports=_ports,
    equations=_equations,
)


@factory(LAW.params, before=[
    ("model", "StrictFeedbackModel", "The declared plant class."),
    ("name", "str", "Block name used in the interconnection.")])
def adaptive_laws(model: StrictFeedbackModel, *, name: str = "adaptation", Gamma: Any = 1.0,
                  Gamma_k: Any = 1.0, a_hat0: Any = None,
                  k_hat0: Any = None) -> ct.NonlinearIOSystem:
    """Update laws ``a_hat' = Gamma tau_rho`` (12), ``k_hat' = -Gamma_k omega z_rho`` (13).

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``tau[i]`` (q), ``omega[i]`` (m + 1), ``z_rho``; states and
        outputs ``a_hat[i]``, ``k_hat[i]``; outputs also ``a_hat_dot[i]``,
        ``k_hat_dot[i]``.

    Examples
    --------
    >>> from hysteresis_ftc.blocks import adaptive_laws
    >>> from hysteresis_ftc.systems import paper
    >>> laws = adaptive_laws(paper.model(), Gamma=5e-4)
    >>> laws.input_labels
    ['tau[0]', 'omega[0]', 'omega[1]', 'omega[2]', 'z_rho']
    >>> laws.state_labels
    ['a_hat[0]', 'k_hat[0]', 'k_hat[1]', 'k_hat[2]']
    """
    if not isinstance(model, StrictFeedbackModel):
        fail(LAW.factory, "model", "a StrictFeedbackModel", model, TypeError)
    structure = (model.q, model.m + 1)
    values = LAW.check(locals(), structure)
    return LAW.build(check_name(LAW.factory, name), values, structure,
                     info=dict(model=model))
