r"""The simulation example of Section 5 of the paper, equations (25)-(26).

The plant (25), with :math:`\rho = 2`, :math:`m = 2`, :math:`q = 1`:

.. math::

    \dot x_1 = x_2 + (1 + x_1^2)\,\theta, \qquad
    \dot x_2 = (1 + \sin x_1)\,\theta + b_1 \beta_1 u_1 + b_2 \beta_2 u_2 + \eta,

with :math:`\beta_1 = 1.9 + 0.1 \sin x_1`, :math:`\beta_2 = e^{x_1}`,
:math:`\theta = 2`, :math:`b_1 = b_2 = 1` and
:math:`\eta = 0.1\, x_1^2 (1 + \sin t)(1 + \sin x_2)`, bounded by
:math:`\delta = 0.4\, x_1^2`; the reference is :math:`y_r = \sin 3t`.
Bouc-Wen actuators with :math:`\mu_{j1} = \mu_{j2} = 1`,
:math:`\chi_{j1} = 1`, :math:`\chi_{j2} = 0`, :math:`L_j = 1`; the design
values (26). The three failure cases:

1. no failure;
2. :math:`u_1` stuck at 45 from :math:`t = 3` s;
3. :math:`u_2` stuck at 40 from :math:`t = 3` s, and :math:`u_1` at 40 %
   effectiveness (:math:`\rho_1 = 0.4`) from :math:`t = 6` s.
"""

from __future__ import annotations

from typing import Any

import control as ct
import sympy as sp

from ..declare import fail
from ..design import StrictFeedbackModel
from ..failures import PartialLoss, Stuck
from ._closed_loop import adapts, closed_loop

__all__ = ["model", "PARAMETERS", "TRUTH", "CASES", "failures", "closed_loop_case",
           "case_keywords"]

t = sp.Symbol("t")
x1, x2 = sp.symbols("x1 x2")


def model() -> StrictFeedbackModel:
    """The plant class (25) as the controller knows it.

    Examples
    --------
    >>> from hysteresis_ftc.systems import paper
    >>> paper.model()
    StrictFeedbackModel(name='paper (25)', rho=2, q=1, m=2, nz=0)
    """
    return _MODEL


_MODEL = StrictFeedbackModel(
    x=[x1, x2], phi=[1 + x1**2, 1 + sp.sin(x1)],
    beta=[sp.Float(1.9) + sp.Float(0.1) * sp.sin(x1), sp.exp(x1)], b_sign=[1, 1],
    delta=sp.Float(0.4) * x1**2, t=t, name="paper (25)")

#: What only the plant knows: ``theta = 2``, ``b = [1, 1]`` and ``eta``.
TRUTH = dict(
    a=[2.0], b=[1.0, 1.0],
    eta=sp.Float(0.1) * x1**2 * (1 + sp.sin(t)) * (1 + sp.sin(x2)),
)

#: Design values and initial conditions (26).
PARAMETERS = dict(
    c=[60.0, 60.0], Gamma=0.0005, Gamma_k=0.0001, a_hat0=[1.5],
    k_hat0=[0.4, 0.0, 0.0], x0=[0.3, 0.0],
    actuators=dict(mu1=1.0, mu2=1.0, chi1=1.0, chi2=0.0, L=1.0),
    reference=sp.sin(3 * t),
)

#: Failure scenarios of Cases 1-3.
CASES = {
    1: (None, None),
    2: (Stuck(at=3.0, value=45.0), None),
    3: (PartialLoss(at=6.0, rho=0.4), Stuck(at=3.0, value=40.0)),
}


#: The keywords of closed_loop that a plant block given as ``plant=`` holds.
_TRUTH_KEYWORDS = ("a", "b", "eta", "d", "x0", "xi0")


def failures(case: int) -> list[Any]:
    """The failures of Case 1, 2 or 3, one entry per actuator.

    Examples
    --------
    >>> from hysteresis_ftc.systems import paper
    >>> paper.failures(3)
    [PartialLoss(at=6.0, rho=0.4), Stuck(at=3.0, value=40.0)]
    """
    if case not in CASES:
        fail("paper.failures", "case", f"one of {sorted(CASES)}", case)
    return list(CASES[case])


def closed_loop_case(case: int, *, gain: Any = "bounded",
                     **overrides: Any) -> ct.InterconnectedSystem:
    """The closed loop of Case ``case`` with the values (26) (see :ref:`paper-values`).

    Parameters
    ----------
    case : {1, 2, 3}
    gain : HighGain or str, default="bounded"
        High-gain reading; see :mod:`hysteresis_ftc.gains`.
    **overrides
        Any keyword of :func:`~hysteresis_ftc.systems.closed_loop` to replace the paper's value
        (for example ``Gamma=0.05`` or ``lag=1e-3``).

    Returns
    -------
    control.InterconnectedSystem

    Examples
    --------
    Case 3 with a 1 ms actuator lag in front of each actuator:

    >>> from hysteresis_ftc.systems import paper
    >>> loop = paper.closed_loop_case(3, lag=1e-3)
    >>> sorted(block.name for block in loop.syslist)  # doctest: +NORMALIZE_WHITESPACE
    ['actuator1', 'actuator2', 'adaptation', 'controller', 'failure1', 'failure2',
     'lag1', 'lag2', 'plant', 'reference']
    """
    kwargs = dict(TRUTH, **PARAMETERS, failures=failures(case), gain=gain,
                  name=f"paper_case{case}")
    kwargs.update(overrides)
    return closed_loop(_MODEL, **case_keywords(kwargs))


def case_keywords(kwargs: dict[str, Any],
                  model: StrictFeedbackModel | None = None) -> dict[str, Any]:
    """The keywords of ``closed_loop`` from ``kwargs``, for a controller block.

    When a ``controller`` block replaces the paper's, the paper controller's
    ``c`` and ``gain`` are dropped (they belong to the block's factory), and
    so are the update laws' ``Gamma``, ``Gamma_k``, ``a_hat0`` and ``k_hat0``
    when the block does not adapt (no update laws are wired). When a
    ``plant`` block replaces :func:`~hysteresis_ftc.blocks.plant` (an FMU,
    :func:`~hysteresis_ftc.blocks.fmu_block`), the plant's truth ``a``,
    ``b``, ``eta``, ``d`` and its initial state are dropped (the block holds
    them).

    Parameters
    ----------
    kwargs : dict
        Keywords of :func:`~hysteresis_ftc.systems.closed_loop`.
    model : StrictFeedbackModel, optional
        The loop's model; the paper's by default.

    Returns
    -------
    dict

    Examples
    --------
    >>> from hysteresis_ftc import blocks
    >>> from hysteresis_ftc.systems import paper
    >>> controller = blocks.sign_robust_controller(paper.model())
    >>> sorted(paper.case_keywords({"controller": controller, "c": [5, 5], "gain": "bounded"}))
    ['controller']
    """
    if kwargs.get("plant") is not None:  # a plant block holds its own truth
        kwargs = {k: v for k, v in kwargs.items() if k not in _TRUTH_KEYWORDS}
    ctrl = kwargs.get("controller")
    # anything but a block is left to closed_loop, which names what it expected
    if isinstance(ctrl, ct.NonlinearIOSystem):
        drop = {"c", "gain"}
        if not adapts(ctrl, _MODEL if model is None else model):
            drop |= {"Gamma", "Gamma_k", "a_hat0", "k_hat0"}
        kwargs = {k: v for k, v in kwargs.items() if k not in drop}
    return kwargs
