"""Prandtl-Ishlinskii hysteresis: a weighted sum of play operators."""

from __future__ import annotations

import numpy as np
import sympy as sp

from ...declare import Law, Param, check_name, factory

__all__ = ["prandtl_ishlinskii_actuator", "play", "LAW", "EXAMPLE"]


def play(w, u, r):
    """The play operator's output ``max(u - r, min(u + r, w))`` as a sympy expression."""
    return sp.Piecewise((u - r, w < u - r), (u + r, w > u + r), (w, True))


def _equations(t, x, u, p, n):
    """``v = p0 uc + sum_i p_i F_ri[uc]``; the memories do not move between reversals."""
    (uc,), r, weight = u, p["thresholds"], p["weights"]
    v = p["p0"] * uc + sum(weight[i] * play(x[i], uc, r[i]) for i in range(n))
    return [v], [sp.Integer(0)] * n


def _memory(t, x, u, p, n):
    """Reversals are the extrema of ``uc``; each memory then takes its play's output."""
    (uc,), r = u, p["thresholds"]
    return uc, [play(x[i], uc, r[i]) for i in range(n)]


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
    ports=lambda n: ([f"w[{i}]" for i in range(n)], ["uc"], ["v"]),
    equations=_equations,
    memory=_memory,
)


#: A typical block's keywords, three plays: ``prandtl_ishlinskii_actuator(**EXAMPLE)``.
EXAMPLE = dict(p0=1.0, thresholds=[0.0, 1.0, 2.0], weights=[0.5, 0.3, 0.2])


@factory(LAW.params, before=[("name", "str", "Block name used in the interconnection.")])
def prandtl_ishlinskii_actuator(*, name="actuator", p0, thresholds, weights, w0=None):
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
        Input ``uc``; output ``v``; states ``w[i]``, the plays' memories.

    Notes
    -----
    Along a monotone input a play is exactly ``clamp(w, u - r, u + r)``,
    with ``w`` its memory at the last reversal of the input, so the block
    holds the memories as states that do not move, computes ``v`` from
    them in closed form, and declares a *memory*: at every reversal of
    ``uc`` (a local extremum, which :func:`hysteresis_ftc.simulate` finds
    on each solver step's interpolant) each memory takes its play's output
    (see :doc:`/user_guide/hysteresis`).
    The plays follow the operator exactly between reversals, never drift
    off a play's boundary and never chatter; the only error is that of
    locating the reversals, and since the input is stationary there it
    enters the output to second order. The model needs no command rate, so
    the loop does not connect ``uc_dot`` to it. Driven alone by a signal of
    time (no state of the loop moves), give :func:`~hysteresis_ftc.simulate`
    a ``max_step`` shorter than half the signal's shortest swing, so that
    each solver step sees the reversals in it.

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
    (['uc'], ['v'], ['w[0]', 'w[1]'])
    """
    name = check_name(LAW.factory, name)
    n = LAW.params[1].check(LAW.factory, thresholds).size
    values = LAW.check(dict(p0=p0, thresholds=thresholds, weights=weights, w0=w0), n)
    return LAW.build(name, values, n)
