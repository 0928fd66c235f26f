r"""A second worked system: relative degree 2 with one-dimensional zero dynamics.

The plant has order :math:`n = 3` and relative degree :math:`\rho = 2`; the
third state :math:`\xi` is not driven by the inputs, and its dynamics
(Assumption 4) must be ISS with respect to the chain states for the design
to apply:

.. math::

    \dot x_1 &= x_2 + a_1 x_1, \\
    \dot x_2 &= \xi + a_2 x_1 x_2 + b_1 \beta_1(x) u_1 + b_2 \beta_2(x) u_2
                + \eta(x, t), \\
    \dot \xi &= -\xi - a_2 \xi^3 + x_1 x_2,

that is :math:`\psi = -\xi + x_1 x_2` and :math:`\phi_\xi = [0, -\xi^3]`;
with :math:`\beta_1 = 2 + \cos x_1`, :math:`\beta_2 = 1 + x_2^2 / 4`,
:math:`b = [1, 0.8]` (signs known, values not), the unknown
:math:`a = [0.5, 1.0]` in the box :data:`A_BOX` :math:`a_1 \in [0, 1]`,
:math:`a_2 \in [0.5, 2]`, and the modelling error
:math:`\eta = 0.1\, x_1 \sin t \cos x_2`, bounded by
:math:`\delta = 0.05 (1 + x_1^2)` (since :math:`|x_1| \le (1 + x_1^2) / 2`).

The zero dynamics are ISS for every :math:`a_2 > 0`: with :math:`V = \xi^2`,

.. math::

    \dot V = -2 \xi^2 - 2 a_2 \xi^4 + 2 \xi x_1 x_2 \le -\xi^2 + (x_1 x_2)^2.

The SOS layer of :mod:`hysteresis_ftc.iss` finds and verifies such a
certificate for the whole box
(:func:`~hysteresis_ftc.systems.zero_dynamics_example.check`). The closed loop of
:func:`closed_loop_example` tracks :math:`y_r = 0.5 \sin 2t` with two
Bouc-Wen actuators, the second of which sticks at 0.5 from :math:`t = 1.5`
s (a total loss of effectiveness that leaves the first actuator alone,
Assumption 2).
"""

from __future__ import annotations

import functools
from typing import Any

import control as ct
import sympy as sp

from ..design import StrictFeedbackModel
from ..failures import Stuck
from ..iss import ISSReport
from ._closed_loop import closed_loop

__all__ = ["model", "A_BOX", "TRUTH", "PARAMETERS", "FAILURES", "check",
           "closed_loop_example"]

t = sp.Symbol("t")
x1, x2, xi = sp.symbols("x1 x2 xi")

_MODEL = StrictFeedbackModel(
    x=[x1, x2], phi=[[x1, 0], [0, x1 * x2]],
    beta=[2 + sp.cos(x1), 1 + x2**2 / 4], b_sign=[1, 1],
    phi0=xi, delta=sp.Rational(1, 20) * (1 + x1**2),
    xi=[xi], psi=[-xi + x1 * x2], phi_xi=[[0, -xi**3]], t=t,
    name="zero-dynamics example")

#: The box of the unknown ``a = (a1, a2)`` that the ISS check covers.
A_BOX = ((0.0, 1.0), (0.5, 2.0))

#: What only the plant knows.
TRUTH = dict(
    a=[0.5, 1.0], b=[1.0, 0.8],
    eta=sp.Rational(1, 10) * x1 * sp.sin(t) * sp.cos(x2),
)

#: Design values and initial conditions.
PARAMETERS = dict(
    c=[8.0, 8.0], Gamma=[5.0, 5.0], Gamma_k=0.5, a_hat0=[0.0, 0.0],
    k_hat0=[0.5, 0.0, 0.0], x0=[0.2, 0.0], xi0=[0.5],
    actuators=dict(mu1=1.0, mu2=0.5, chi1=1.0, chi2=0.2, L=1.0),
    reference=sp.Rational(1, 2) * sp.sin(2 * t),
)

#: Actuator 1 healthy; actuator 2 stuck at 0.5 from t = 1.5 s.
FAILURES = (None, Stuck(at=1.5, value=0.5))


def model() -> StrictFeedbackModel:
    """The plant class as the controller knows it.

    Returns
    -------
    StrictFeedbackModel
        ``rho = 2``, ``q = 2``, ``m = 2``, ``nz = 1``.

    Examples
    --------
    >>> from hysteresis_ftc.systems import zero_dynamics_example
    >>> model = zero_dynamics_example.model()
    >>> model.n, model.m, model.nz
    (3, 2, 1)
    """
    return _MODEL


def check(**options: Any) -> ISSReport:
    """The full ISS report of the zero dynamics over :data:`A_BOX`.

    Parameters
    ----------
    **options
        Keywords of :func:`hysteresis_ftc.iss.check_iss`.

    Returns
    -------
    hysteresis_ftc.iss.ISSReport
        Verdict ``"ISS"``, by a verified SOS certificate.

    Examples
    --------
    >>> from hysteresis_ftc.systems import zero_dynamics_example
    >>> zero_dynamics_example.check().verdict
    'ISS'
    """
    from ..iss import check_zero_dynamics

    return check_zero_dynamics(_MODEL, a_box=A_BOX, **options)


def closed_loop_example(*, failures: Any = FAILURES, gain: Any = "bounded",
                        **overrides: Any) -> ct.InterconnectedSystem:
    """The closed loop with Bouc-Wen actuators and the failure :data:`FAILURES`.

    Parameters
    ----------
    failures : sequence of 2 of None, PartialLoss or Stuck, default=FAILURES
        One entry per actuator.
    gain : HighGain or str, default="bounded"
        High-gain function; see :mod:`hysteresis_ftc.gains`.
    **overrides
        Any keyword of :func:`hysteresis_ftc.systems.closed_loop` to replace
        the values of :data:`TRUTH` and :data:`PARAMETERS`.

    Returns
    -------
    control.InterconnectedSystem
        As :func:`hysteresis_ftc.systems.closed_loop`; outputs include
        ``y``, ``e``, ``xi[0]`` and ``u[j]``.

    Examples
    --------
    >>> from hysteresis_ftc.systems import zero_dynamics_example
    >>> loop = zero_dynamics_example.closed_loop_example()
    >>> loop.output_labels[:4], loop.nstates
    (['y', 'y_r', 'e', 'x[0]'], 10)
    """
    kwargs: dict[str, Any] = dict(TRUTH, **PARAMETERS, failures=list(failures), gain=gain,
                                  name="zero_dynamics_example")
    kwargs.update(overrides)
    # A_BOX contains the true a, so the full report covers this plant.
    kwargs.setdefault("iss", _cached_check())
    return closed_loop(_MODEL, **kwargs)


@functools.lru_cache(maxsize=1)
def _cached_check():
    return check()
