"""A Nussbaum gain in place of the known control directions (Ye and Jiang, 1998)."""

from __future__ import annotations

from typing import Any

import control as ct

from ... import gains as _gains
from ...declare import check_name, check_values, factory
from ...design import StrictFeedbackModel, design_nussbaum
from ._design_block import JACOBIAN, MODEL, NAME, PARAMS, check_model, controller_block

__all__ = ["nussbaum_controller"]

_CALLER = "nussbaum_controller"


@factory(PARAMS, before=[MODEL, NAME], after=[
    ("gain", "HighGain or str", "The high-gain function ``exp(f(t))`` of (8); see "
     ":mod:`hysteresis_ftc.gains`."), JACOBIAN])
def nussbaum_controller(model: StrictFeedbackModel, *, name: str = "controller",
                        c: Any = None, Gamma: Any = 1.0, gain: Any = "bounded",
                        jacobian: str = "auto") -> ct.NonlinearIOSystem:
    """The paper's design with a Nussbaum gain for unknown control directions.

    For a model declared with ``b_sign=None`` (the signs of the ``b_j`` are
    unknown; they must all be the same): the law (11) loses its
    ``sign(b_j)``, and the first entry of ``k_hat`` becomes the argument of
    the Nussbaum function ``N(k_1) = k_1^2 cos(k_1)`` (Nussbaum, 1983; Ye and
    Jiang, 1998),

    .. math::

        u_{cj} = \\frac{N(\\hat k_1)}{\\beta_j(x)}
            \\left(\\alpha_\\rho + \\hat k_2^T \\beta\\right), \\qquad
        \\omega = [\\alpha_\\rho + \\hat k_2^T \\beta, \\beta_1, \\dots, \\beta_m]^T,

    with the paper's steps (5)-(9), high-gain terms (8) and update laws
    (12)-(13) unchanged: ``k_1`` follows (13) with the rate
    ``Gamma_k[0, 0]`` of :func:`~hysteresis_ftc.blocks.adaptive_laws`, and
    swings ``N(k_1)`` to whichever sign the plant needs (see
    :func:`~hysteresis_ftc.design.design_nussbaum`). The same controller
    tracks a plant with ``b = [1, 1]`` and one with ``b = [-1, -1]``. A model
    with declared signs is taken too; the signs are not read.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        No state; the inputs and outputs of :func:`backstepping_controller`.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc import StrictFeedbackModel
    >>> from hysteresis_ftc.blocks import nussbaum_controller
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> model = StrictFeedbackModel(x=[x1, x2], phi=[1 + x1**2, 1 + sp.sin(x1)],
    ...                             beta=[1.9 + 0.1 * sp.sin(x1), sp.exp(x1)],
    ...                             b_sign=None, delta=0.4 * x1**2)
    >>> nussbaum_controller(model, c=60.0, Gamma=0.0005).output_labels[:2]
    ['uc[0]', 'uc[1]']
    """
    model = check_model(_CALLER, model, signs=False)
    name = check_name(_CALLER, name)
    values = check_values(_CALLER, PARAMS, dict(c=c, Gamma=Gamma), model)
    gain = _gains.by_name(gain, caller=_CALLER)
    return controller_block(
        model, name=name, factory=_CALLER, gain=gain, jacobian=jacobian,
        consts=[*values["c"], *values["Gamma"].reshape(-1)],
        design=design_nussbaum(model), info=values)
