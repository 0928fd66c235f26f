"""What each layer found, and what the combination of them is worth.

Four kinds of result, from strongest to weakest:

``"proof"``
    Exact computation: rational arithmetic in sympy (the linearisation), or
    interval arithmetic with outward rounding (the region check). No
    floating-point step can change the conclusion.
``"verified certificate"``
    A floating-point solver found a certificate and an a-posteriori check
    confirmed it: the LMI's Lyapunov matrix is rounded to rationals and the
    vertex inequalities are checked exactly; each SOS Gram matrix keeps a
    positive eigenvalue margin larger than the exact residual of its
    coefficient match (so a nearby Gram matrix matches exactly and is still
    positive semidefinite). A proof, up to the standard backward-error
    bound of the symmetric eigenvalue routine.
``"numerical certificate"``
    A solver's answer that was not (or could not be) checked: trustworthy
    to the solver's tolerance, not a proof. A solver's report of
    infeasibility is of this kind too.
``"evidence"``
    Sampling or simulation: eigenvalues at a few parameter values, a
    simulated escape, an estimated gain. It can refute ISS convincingly or
    suggest it, never prove it.
"""

from __future__ import annotations

from dataclasses import dataclass, field as dc_field
from typing import Any

import numpy as np

__all__ = [
    "RESULTS", "KINDS", "Evidence", "LinearPoint", "LinearizationEvidence",
    "LMIEvidence", "SOSAttempt", "SOSEvidence", "RegionEvidence",
    "Counterexample", "FalsificationEvidence", "ISSReport",
]

RESULTS = ("ISS", "locally ISS", "not ISS", "inconclusive")
KINDS = ("proof", "verified certificate", "numerical certificate", "evidence")


@dataclass(frozen=True, eq=False)
class Evidence:
    """Common fields of every layer's result.

    Attributes
    ----------
    result : {"ISS", "locally ISS", "not ISS", "inconclusive"}
        What this layer alone establishes.
    kind : {"proof", "verified certificate", "numerical certificate", "evidence"}
        What ``result`` is worth (see the module docstring). For an
        ``"inconclusive"`` result, the kind of the computation that came
        up empty.
    summary : str
        One sentence saying what was found.
    wall_time : float
        Seconds spent in the layer.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import Evidence, linearization
    >>> xi, x = sp.symbols("xi x")
    >>> evidence = linearization(-2 * xi + x, [xi], [x])
    >>> isinstance(evidence, Evidence), evidence.result, evidence.kind
    (True, 'ISS', 'proof')
    """

    result: str
    kind: str
    summary: str
    wall_time: float

    layer = "evidence"

    def __post_init__(self):
        if self.result not in RESULTS:
            raise ValueError(f"result must be one of {RESULTS}; got {self.result!r}")
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}; got {self.kind!r}")


@dataclass(frozen=True, eq=False)
class LinearPoint:
    """The linearisation at one parameter value.

    Attributes
    ----------
    parameters : dict
        ``{a_k: value}`` (sympy numbers); empty without parameters.
    jacobian : sympy.Matrix
        ``df/dxi`` at the equilibrium and ``x = 0``.
    eigenvalues : numpy.ndarray of complex
        Its eigenvalues, in floating point (for display).
    stability : {"stable", "unstable", "critical"}
        All eigenvalues in the open left half-plane; one in the open right
        half-plane; none on the right but some on the imaginary axis.
    exact : bool
        Whether ``stability`` was decided in exact rational arithmetic
        (Routh-Hurwitz on the characteristic polynomial, with the
        imaginary-axis roots split off by a gcd) rather than from
        floating-point eigenvalues.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import linearization
    >>> xi, x = sp.symbols("xi x")
    >>> point = linearization(-xi**3 + x, [xi], [x]).points[0]
    >>> point.jacobian, point.stability, point.exact
    (Matrix([[0]]), 'critical', True)
    """

    parameters: dict
    jacobian: object
    eigenvalues: np.ndarray
    stability: str
    exact: bool


@dataclass(frozen=True, eq=False)
class LinearizationEvidence(Evidence):
    """Layer 1: the Jacobian at the equilibrium.

    Hurwitz at a single parameter value proves local ISS (a C^1 field with
    a locally exponentially stable unforced equilibrium is locally ISS);
    for a field affine in ``(xi, x)`` it proves ISS. An eigenvalue with
    positive real part proves "not ISS". Over a box the sampled values are
    evidence only: eigenvalues at vertices do not bound those inside.

    Attributes
    ----------
    points : tuple of LinearPoint
    covers_box : bool
        True only when there is no parameter range to cover.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import linearization
    >>> xi, x = sp.symbols("xi x")
    >>> evidence = linearization(-2 * xi + x, [xi], [x])  # affine: Hurwitz proves ISS
    >>> evidence.layer, evidence.result, evidence.points[0].stability, evidence.covers_box
    ('linearization', 'ISS', 'stable', True)
    """

    points: tuple = ()
    covers_box: bool = True

    layer = "linearization"


@dataclass(frozen=True, eq=False)
class LMIEvidence(Evidence):
    """Layer 2: one Lyapunov matrix for the Jacobians at all box vertices.

    ``A_k^T P + P A_k < 0`` at every vertex, with the Jacobian multi-affine
    in the parameters, makes ``P`` a Lyapunov matrix for every Jacobian in
    the box, hence local ISS for every parameter in it (ISS for a linear
    field). "verified certificate" when the rounded rational ``P`` passes
    the exact check.

    Attributes
    ----------
    P : numpy.ndarray or None
        The common Lyapunov matrix.
    vertices : tuple of dict
        The parameter vertices used.
    margin : float
        ``min_k lambda_min(-(A_k^T P + P A_k)) / lambda_max(P)``: a lower
        bound on the exponential decay rate of ``V = e^T P e`` of the
        linearisation (that of ``|e|`` is half of it).
    status : str
        The solver's status.

    Examples
    --------
    >>> from hysteresis_ftc.iss import check_zero_dynamics
    >>> from hysteresis_ftc.systems import zero_dynamics_example as example
    >>> report = check_zero_dynamics(example.model(), a_box=example.A_BOX)
    >>> lmi = next(layer for layer in report.layers if layer.layer == "lmi")
    >>> lmi.result, lmi.kind, len(lmi.vertices), round(lmi.margin, 3)
    ('locally ISS', 'verified certificate', 2, 2.0)
    """

    P: object = None
    vertices: tuple = ()
    margin: float = float("nan")
    status: str = ""

    layer = "lmi"


@dataclass(frozen=True, eq=False)
class SOSAttempt:
    """One degree of the SOS search.

    Attributes
    ----------
    degree : int
        Degree of ``V``.
    outcome : str
        ``"verified certificate"``, ``"numerical certificate"``, ``"no
        certificate at this degree"`` or ``"solver failure: ..."``.
    margin, residual : float
        Smallest Gram eigenvalue (after the float error bound) and largest
        Frobenius norm of the exact residual of a coefficient match;
        verified when ``margin > residual`` for every Gram matrix.
    gram_sizes : tuple of int
        Sizes of the Gram matrices after the Newton-polytope and zero-
        diagonal reductions.
    wall_time : float

    Examples
    --------
    >>> from hysteresis_ftc.iss import check_zero_dynamics
    >>> from hysteresis_ftc.systems import zero_dynamics_example as example
    >>> report = check_zero_dynamics(example.model(), a_box=example.A_BOX)
    >>> sos = next(layer for layer in report.layers if layer.layer == "sos")
    >>> [(attempt.degree, attempt.outcome) for attempt in sos.attempts]
    [(2, 'verified certificate')]
    """

    degree: int
    outcome: str
    margin: float = float("nan")
    residual: float = float("nan")
    gram_sizes: tuple = ()
    wall_time: float = 0.0


@dataclass(frozen=True, eq=False)
class SOSEvidence(Evidence):
    """Layer 3: a polynomial ISS-Lyapunov function in dissipation form.

    ``V - v(xi)`` SOS, ``sigma(x)`` SOS with ``sigma(0) = 0``, and
    ``-dV/dxi . f(xi, x, a) + sigma(x) - l(xi)`` SOS at every vertex of the
    box, where ``v`` and ``l`` are nonnegative combinations of
    ``(xi_i - xi*_i)^(2j)`` with a positive weight on each coordinate
    (hence positive definite and radially unbounded). Then
    ``dV/dt <= -l(xi) + sigma(x)`` for every parameter in the box
    (the condition is affine in each parameter), which makes ``V`` an
    ISS-Lyapunov function (Sontag and Wang, 1995): ISS. An infeasible
    program means "no certificate at this degree", never "not ISS".

    Attributes
    ----------
    V, sigma, l : sympy.Expr or None
        The certificate, in the original ``xi`` and ``x`` (``None`` when
        none was found), with coefficients rounded to 12 digits for
        display; the verified polynomials are the exact rationals behind
        them, so the rounded ones satisfy the dissipation inequality only
        up to that rounding.
    degree : int or None
        Degree of ``V``.
    attempts : tuple of SOSAttempt

    Examples
    --------
    >>> from hysteresis_ftc.iss import check_zero_dynamics
    >>> from hysteresis_ftc.systems import zero_dynamics_example as example
    >>> report = check_zero_dynamics(example.model(), a_box=example.A_BOX)
    >>> sos = next(layer for layer in report.layers if layer.layer == "sos")
    >>> sos.result, sos.kind, sos.degree
    ('ISS', 'verified certificate', 2)
    """

    V: object = None
    sigma: object = None
    l: object = None  # noqa: E741 - the multiplier's name in the SOS conditions
    degree: object = None
    attempts: tuple = ()

    layer = "sos"


@dataclass(frozen=True, eq=False)
class RegionEvidence(Evidence):
    """Layer 4: a contraction test in interval arithmetic.

    With ``M`` the Metzler majorant of the Jacobian ``df/dxi`` over the
    region (diagonal: upper bounds; off-diagonal: bounds on the magnitude),
    a weight ``d > 0`` with ``(M d)_i <= -c d_i`` bounds the matrix measure
    in the weighted max-norm ``|e|_d = max_i |e_i| / d_i`` by ``-c``; with
    ``L`` bounding ``|f(xi*, x) - f(xi*, 0)|_d / |x|_inf``, every solution
    in the region obeys ``|e(t)|_d <= exp(-c t) |e(0)|_d + (L / c) |x|_inf``.
    Over the whole space that is ISS with the linear gain ``L / c``;
    over a region, local ISS with explicit radii. Interval arithmetic with
    outward rounding (mpmath.iv) makes it a proof.

    Attributes
    ----------
    rate : float
        ``c``.
    gain : float
        ``L / c``, in the weighted norm.
    weights : numpy.ndarray
        ``d``, scaled to ``max d = 1``.
    state_radius, input_radius : float
        The region: ``|e|_d <= state_radius`` and ``|x|_inf <=
        input_radius`` (``inf`` for the whole space).

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import region_check
    >>> xi, x = sp.symbols("xi x")
    >>> evidence = region_check(-2 * xi + sp.sin(xi) + sp.tanh(x), [xi], [x])
    >>> evidence.result, evidence.rate, evidence.gain, evidence.state_radius
    ('ISS', 1.0, 1.0, inf)
    """

    rate: float = float("nan")
    gain: float = float("nan")
    weights: object = None
    state_radius: float = float("nan")
    input_radius: float = float("nan")

    layer = "region"


@dataclass(frozen=True, eq=False)
class Counterexample:
    """A simulated escape under a bounded input.

    Attributes
    ----------
    xi0 : numpy.ndarray
        Initial state.
    input : str
        The input, described (``"x = [1.0] (constant)"``, ...).
    input_bound : float
        ``sup_t |x(t)|_inf``.
    parameters : dict
        The parameter value.
    escape_time : float
        When ``|xi - xi*|`` reached ``escape_radius``.
    escape_radius : float
    reproduced : bool
        Whether a rerun at a much tighter tolerance escaped at the same
        time (to 1 %).
    time : numpy.ndarray or None
        The times of that rerun (``rtol = 1e-10``), up to its escape.
    xi : numpy.ndarray or None
        Its zero-dynamics state, shape ``(nz, time.size)``.
    x : numpy.ndarray or None
        The input along it, shape ``(nx, time.size)``.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import falsify
    >>> xi, x = sp.symbols("xi x")
    >>> escape = falsify(-xi + xi**2 * x, [xi], [x]).counterexample
    >>> escape.xi0.tolist(), escape.input_bound, round(escape.escape_time, 3), escape.reproduced
    ([2.0], 1.0, 0.693, True)
    """

    xi0: np.ndarray
    input: str
    input_bound: float
    parameters: dict
    escape_time: float
    escape_radius: float
    reproduced: bool
    time: np.ndarray | None = None
    xi: np.ndarray | None = None
    x: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class FalsificationEvidence(Evidence):
    """Layer 5: a search for bounded inputs and initial states that escape.

    A counterexample is evidence that the field is not ISS (a simulation,
    not a proof); without one, the asymptotic gain estimated from the runs
    is evidence only.

    Attributes
    ----------
    counterexample : Counterexample or None
    runs : int
        Simulations made.
    gain_estimate : float
        ``max`` over runs from the equilibrium of ``max_{t >= T/2} |xi -
        xi*| / sup |x|``.
    max_norm : float
        Largest ``|xi - xi*|`` seen in runs that did not escape.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import falsify
    >>> xi, x = sp.symbols("xi x")
    >>> evidence = falsify(-xi + xi**2 * x, [xi], [x])
    >>> evidence.layer, evidence.result, evidence.kind
    ('falsification', 'not ISS', 'evidence')
    """

    counterexample: object = None
    runs: int = 0
    gain_estimate: float = float("nan")
    max_norm: float = float("nan")

    layer = "falsification"


@dataclass(frozen=True, eq=False)
class ISSReport:
    """The answer of :func:`check_iss`: a verdict and what it is worth.

    Attributes
    ----------
    verdict : {"ISS", "locally ISS", "not ISS", "inconclusive"}
        ``"ISS"``: (global) input-to-state stability with respect to ``x``
        is established for every parameter in the box. ``"locally ISS"``:
        only local ISS is established, and global ISS neither established
        nor refuted. ``"not ISS"``: ISS is refuted, either by an unstable
        linearisation (a proof; then not even locally ISS) or by a
        simulated escape under a bounded input (evidence). ``"inconclusive"``:
        none of these.
    guarantee : str
        One sentence: the verdict and the kind of result it rests on
        ("proof", "verified certificate", "numerical certificate",
        "evidence"; see :mod:`hysteresis_ftc.iss`).
    locally_iss : bool or None
        Whether local ISS is established (True), refuted (False) or
        unknown (None), independently of the verdict.
    layers : tuple of Evidence
        What each layer that ran found, in the order they ran.
    wall_time : float
        Seconds for the whole check.
    field : Field
        The validated field (shifted to its equilibrium).

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import check_iss
    >>> xi, x = sp.symbols("xi x")
    >>> report = check_iss(-xi**3 + x, [xi], [x])
    >>> report.verdict
    'ISS'
    >>> report.layer("linearization").result
    'inconclusive'
    """

    verdict: str
    guarantee: str
    locally_iss: object
    layers: tuple
    wall_time: float
    field: Any = dc_field(repr=False, default=None)

    def layer(self, name: str) -> Evidence:
        """The evidence of layer ``name`` (``"linearization"``, ``"lmi"``,
        ``"sos"``, ``"region"``, ``"falsification"``).

        Raises
        ------
        KeyError
            If that layer did not run.
        """
        for ev in self.layers:
            if ev.layer == name:
                return ev
        ran = [ev.layer for ev in self.layers]
        raise KeyError(f"The layer {name!r} did not run; the layers that ran "
                       f"are {ran}.")

    def __str__(self):
        lines = [f"verdict: {self.verdict}", f"guarantee: {self.guarantee}"]
        for ev in self.layers:
            lines.append(f"  [{ev.layer}] {ev.result} ({ev.kind}, "
                         f"{ev.wall_time:.2f} s): {ev.summary}")
        lines.append(f"total time: {self.wall_time:.2f} s")
        return "\n".join(lines)
