"""Prandtl-Ishlinskii hysteresis: a weighted sum of play operators."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from ...declare import Law, Param, check_name, factory

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    import control as ct
    from numpy.typing import ArrayLike

__all__ = ["prandtl_ishlinskii_actuator", "play", "play_rate", "play_describing_function",
           "LAW", "EXAMPLE"]


def play(w: sp.Expr | float, u: sp.Expr | float, r: sp.Expr | float) -> sp.Expr:
    """The play operator's output ``max(u - r, min(u + r, w))`` as a sympy expression."""
    return sp.Piecewise((u - r, w < u - r), (u + r, w > u + r), (w, True))


def play_rate(w: sp.Expr | float, u: sp.Expr | float, u_dot: sp.Expr | float,
              r: sp.Expr | float) -> sp.Expr:
    """The rate of a play's memory ``w`` (its rate form), as a sympy expression.

    The memory moves with the input when it lies on the edge of the band
    ``[u - r, u + r]`` the input is moving towards, and stays otherwise:
    ``w' = u'`` if ``w <= u - r`` and ``u' > 0``, or ``w >= u + r`` and
    ``u' < 0``; else ``w' = 0``.
    """
    return sp.Piecewise((u_dot, (w <= u - r) & (u_dot > 0)),
                        (u_dot, (w >= u + r) & (u_dot < 0)), (sp.Integer(0), True))


def play_describing_function(A: float, r: float) -> complex:
    """The describing function of a play of threshold ``r`` at amplitude ``A``.

    On the steady cycle of ``u = A sin(theta)`` with ``A > r`` the play is
    ``A - r`` from the input's maximum (``theta = pi/2``) until the input has
    come down by ``2 r`` (``sin(theta) = 1 - 2 r / A =: beta``), then
    ``u + r``, and symmetrically on the way up. Its first harmonic
    ``(b_1 + j a_1) / A``, with ``b_1 = (1/pi) int F sin``, ``a_1 = (1/pi)
    int F cos``, is

    .. math::

        N_r(A) = \\frac{1}{\\pi}\\Bigl(\\frac{\\pi}{2} + \\arcsin\\beta
                 + \\beta\\sqrt{1 - \\beta^2}\\Bigr)
                 - j\\,\\frac{4 r}{\\pi A}\\Bigl(1 - \\frac{r}{A}\\Bigr),

    and ``0`` for ``A <= r``, where the play does not move; ``1`` for
    ``r = 0``. A play of threshold ``r`` is a backlash of width ``2 r``
    (Gelb and Vander Velde, 1968, #48).

    Parameters
    ----------
    A : float, >= 0
        The amplitude of the input.
    r : float, >= 0
        The threshold.

    Returns
    -------
    complex

    Examples
    --------
    >>> from hysteresis_ftc.blocks.actuators.prandtl_ishlinskii import (
    ...     play_describing_function)
    >>> play_describing_function(2.0, 0.0)
    (1+0j)
    >>> round(play_describing_function(2.0, 1.0).imag, 6)  # -(4 / pi)(1/2)(1/2)
    -0.31831
    """
    if r == 0.0:  # the identity
        return 1 + 0j
    if A <= r:
        return 0j
    beta = 1.0 - 2.0 * r / A
    real = (0.5 * math.pi + math.asin(beta) + beta * math.sqrt(1.0 - beta * beta)) / math.pi
    return complex(real, -4.0 * r / (math.pi * A) * (1.0 - r / A))


def _equations(t, x, u, p, n):
    """``v = p0 uc + sum_i p_i F_ri[uc]``; each memory's rate is its play's rate form."""
    (uc, uc_dot), r, weight = u, p["thresholds"], p["weights"]
    v = p["p0"] * uc + sum(weight[i] * play(x[i], uc, r[i]) for i in range(n))
    return [v], [play_rate(x[i], uc, uc_dot, r[i]) for i in range(n)]


def _memory(t, x, u, p, n):
    """Reversals are the extrema of ``uc``; each memory then takes its play's output."""
    (uc, _), r = u, p["thresholds"]
    return uc, [play(x[i], uc, r[i]) for i in range(n)]


def _describing(values):
    """``N(A) = p0 + sum_i p_i N_ri(A)``: the plays' describing functions, weighted."""
    p0 = float(values["p0"])
    plays = [(float(r), float(p)) for r, p in zip(values["thresholds"], values["weights"])]

    def describing(A):
        return p0 + sum(p * play_describing_function(A, r) for r, p in plays)

    return describing


#: The declaration of the Prandtl-Ishlinskii model; its structure is the
#: number of plays.
LAW = Law(
    "prandtl_ishlinskii_actuator",
    params=[
        Param("p0", "Weight ``p_0`` of the input itself.", low=0.0, closed="neither"),
        Param("thresholds", "Thresholds ``0 <= r_1 < r_2 < ...`` of the plays.",
              kind="vector", low=0.0, increasing=True),
        Param("weights", "Weights ``p_i > 0`` of the plays, one per threshold.",
              kind="vector", low=0.0, closed="neither", size=lambda n: n),
        Param("w0", "Initial memories ``w_i(0)`` of the plays (the play's output at "
              "``t = 0`` is that memory clamped to ``[uc(0) - r_i, uc(0) + r_i]``).",
              kind="vector", size=lambda n: n, initial=True,
              fill=lambda n: np.zeros(n), default_doc="zeros"),
    ],
    ports=lambda n: ([f"w[{i}]" for i in range(n)], ["uc", "uc_dot"], ["v"]),
    equations=_equations,
    memory=_memory,
    describing=_describing,
)


#: A typical block's keywords, three plays: ``prandtl_ishlinskii_actuator(**EXAMPLE)``.
EXAMPLE = dict(p0=1.0, thresholds=[0.0, 1.0, 2.0], weights=[0.5, 0.3, 0.2])


@factory(LAW.params, before=[("name", "str", "Block name used in the interconnection.")])
def prandtl_ishlinskii_actuator(*, name: str = "actuator", p0: float, thresholds: ArrayLike,
                                weights: ArrayLike,
                                w0: ArrayLike | None = None) -> ct.NonlinearIOSystem:
    r"""Prandtl-Ishlinskii hysteretic actuator: a weighted sum of plays.

    .. math::

        v(t) = p_0 u_c(t) + \sum_{i=1}^n p_i F_{r_i}[u_c](t), \qquad
        F_r[u](t) = \max\bigl(u(t) - r, \min(u(t) + r, F_r[u](t^-))\bigr).

    Unlike the Bouc-Wen law (2) this model is not a differential equation:
    it is rate independent, not smooth, and has as many thresholds as plays.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``uc``, ``uc_dot``; output ``v``; states ``w[i]``, the plays'
        memories.

    Notes
    -----
    Along a monotone input a play is exactly ``clamp(w, u - r, u + r)``,
    with ``w`` its memory at the last reversal of the input, so the block
    computes ``v`` from its memories in closed form. Two simulators keep
    the memories right:

    * python-control's own (``control.input_output_response``,
      ``linearize``, ``find_eqpt``) integrates them in the play's *rate
      form*
      (:func:`~hysteresis_ftc.blocks.actuators.prandtl_ishlinskii.play_rate`):
      a memory moves with the input, ``w' = uc'``, while it lies on the
      edge of the band ``[uc - r, uc + r]`` the input moves towards, and
      stays otherwise. That is why the block reads
      ``uc_dot``. The output is the operator's to the solver's tolerance,
      provided the memories start in the band, ``|w_i(0) - uc(0)| <= r_i``
      (the play's own condition on its initial state):
      :func:`hysteresis_ftc.initial_state` gives a loop such a state, and
      the default ``w0 = 0`` is one for an input that starts at 0; a start
      outside the band is refused with an error naming the memories
      expected;
    * :func:`hysteresis_ftc.simulate` holds the memories beside its solver
      instead, and at every reversal of ``uc`` (a local extremum, which it
      finds on each solver step's interpolant), and at the start of every
      segment, each memory takes its play's output (the block's *memory*,
      see :doc:`/user_guide/hysteresis`). The plays then follow
      the operator exactly between reversals, never drift off a play's
      boundary and never chatter; the only error is that of locating the
      reversals, and since the input is stationary there it enters the
      output to second order. Driven alone by a signal of time (no state
      of the loop moves), the solver's steps are those of the output grid
      unless ``max_step`` is given; keep them shorter than half the
      signal's shortest swing, so that each step sees the reversals in it.

    Its describing function is the weighted sum of the plays' (a play of
    threshold ``r`` is a backlash of width ``2 r``; see
    :func:`~hysteresis_ftc.blocks.actuators.prandtl_ishlinskii.play_describing_function` and
    :func:`hysteresis_ftc.blocks.describing_function`),

    .. math::

        N(A) = p_0 + \sum_i p_i N_{r_i}(A).

    With :math:`p_0 > 0` and positive weights the output is bounded by
    :math:`|v| \le p_0 |u_c| + \sum_i p_i (|u_c| + r_i)` once every play has been
    reached by the input (with :math:`\max(|w_i|, \dots)` in place of
    :math:`|u_c| + r_i` before), and the loops are counterclockwise: on a
    branch the slope grows from :math:`p_0` at the reversal to
    :math:`p_0 + \sum_i p_i` once every play moves again.

    References
    ----------
    M. Brokate and J. Sprekels, *Hysteresis and Phase Transitions*,
    Springer, 1996 (the play and Prandtl-Ishlinskii operators);
    P. Krejci and K. Kuhnen, "Inverse control of systems with hysteresis
    and creep", IEE Proceedings - Control Theory and Applications 148(3),
    2001 (its use as an actuator model).

    Examples
    --------
    >>> from hysteresis_ftc.blocks import prandtl_ishlinskii_actuator
    >>> act = prandtl_ishlinskii_actuator(name="actuator1", p0=1.0,
    ...                                   thresholds=[0.0, 1.0], weights=[0.5, 0.3])
    >>> act.input_labels, act.output_labels, act.state_labels
    (['uc', 'uc_dot'], ['v'], ['w[0]', 'w[1]'])
    """
    name = check_name(LAW.factory, name)
    n = LAW.params[1].check(LAW.factory, thresholds).size
    values = LAW.check(dict(p0=p0, thresholds=thresholds, weights=weights, w0=w0), n)
    return LAW.build(name, values, n)
