r"""Input-to-state stability of zero dynamics (Assumption 4 of the paper).

The whole design rests on the zero dynamics
:math:`\dot\xi = \psi(x, \xi) + \Phi(x, \xi)\, a` being input-to-state
stable (ISS) with respect to the chain states :math:`x`.
:func:`check_iss`          answers that question for any sympy field, and
:func:`check_zero_dynamics`  for a declared :class:`~hysteresis_ftc.StrictFeedbackModel`, in
layers that are each callable alone:

=========================  ====================================================
layer                      what its result is worth
=========================  ====================================================
:func:`linearization`      **proof** (exact Routh-Hurwitz in rationals) of local
                           ISS or of "not ISS"; over a box, sampled parameter
                           values are **evidence** only
:func:`robust_lmi`         **verified certificate** (rounded rational Lyapunov
                           matrix, checked exactly) of local ISS on the whole box
:func:`sos_certificate`    **verified certificate** (Gram eigenvalue margin
                           larger than the exact residual) or **numerical
                           certificate** of ISS; none found means "no certificate
                           at this degree", never "not ISS"
:func:`region_check`       **proof** (interval arithmetic) of ISS with a linear
                           gain, or of local ISS on an explicit region
:func:`falsify`            **evidence**: a simulated escape under a bounded
                           input, or an estimated asymptotic gain
=========================  ====================================================

Each returns a frozen evidence object with its ``result``, ``kind``,
one-sentence ``summary`` and ``wall_time``; :func:`check_iss` combines them
into an :class:`ISSReport` with a ``verdict`` and a ``guarantee``.
:func:`quick_check`        runs the cheap layers only,
:func:`budgeted_check`     adds the SOS layer under a time budget when they prove
only local ISS (what :func:`hysteresis_ftc.systems.closed_loop` runs by default),
and :func:`warn_unless_iss` raises an :class:`ISSWarning` saying whether ISS is
refuted or unproved.

cvxpy and Clarabel (the ``iss`` extra) are imported only by the LMI and SOS
layers.
"""

from ._check import (
    LAYERS as LAYERS,
    ISSWarning as ISSWarning,
    budgeted_check as budgeted_check,
    check_iss as check_iss,
    check_zero_dynamics as check_zero_dynamics,
    quick_check as quick_check,
    warn_unless_iss as warn_unless_iss,
)
from ._falsify import falsify as falsify
from ._linearization import linearization as linearization
from ._region import region_check as region_check
from ._report import (
    Counterexample as Counterexample,
    Evidence as Evidence,
    FalsificationEvidence as FalsificationEvidence,
    ISSReport as ISSReport,
    LinearizationEvidence as LinearizationEvidence,
    LinearPoint as LinearPoint,
    LMIEvidence as LMIEvidence,
    RegionEvidence as RegionEvidence,
    SOSAttempt as SOSAttempt,
    SOSEvidence as SOSEvidence,
)
from ._robust_lmi import robust_lmi as robust_lmi
from ._sos import sos_certificate as sos_certificate

__all__ = [
    "Counterexample",
    "Evidence",
    "FalsificationEvidence",
    "ISSReport",
    "ISSWarning",
    "LAYERS",
    "LMIEvidence",
    "LinearPoint",
    "LinearizationEvidence",
    "RegionEvidence",
    "SOSAttempt",
    "SOSEvidence",
    "budgeted_check",
    "check_iss",
    "check_zero_dynamics",
    "falsify",
    "linearization",
    "quick_check",
    "region_check",
    "robust_lmi",
    "sos_certificate",
    "warn_unless_iss",
]
