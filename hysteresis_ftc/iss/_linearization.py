"""Layer 1: the linearisation at the equilibrium, decided exactly.

For a Jacobian with rational entries the decision is exact: the
characteristic polynomial ``p`` is Hurwitz iff the first column of its
Routh array is positive; otherwise its square-free part ``P`` is split as
``G * R`` with ``G = gcd(P(s), P(-s))``. The roots of ``G`` come in pairs
``+-r``, so either all lie on the imaginary axis (checked with a Sturm
count on ``G(s) = H(s^2)``) or one lies in the right half-plane; ``R`` has
no imaginary-axis root, so it is either Hurwitz or has a right half-plane
root. Without rational entries, floating-point eigenvalues decide, and the
result is a numerical certificate.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np
import sympy as sp

from ._field import make_field
from ._report import LinearizationEvidence, LinearPoint

__all__ = ["linearization", "hurwitz", "classify_matrix"]

_S = sp.Symbol("s")


def hurwitz(coeffs):
    """Whether a real polynomial is Hurwitz (Routh's first-column test).

    Parameters
    ----------
    coeffs : sequence of Fraction (or exact numbers)
        Coefficients, highest power first; the leading one nonzero.

    Returns
    -------
    bool
        True iff every root has a negative real part.
    """
    c = [Fraction(v) for v in coeffs]
    while c and c[0] == 0:
        c.pop(0)
    n = len(c) - 1
    if n <= 0:
        return True
    if c[0] < 0:
        c = [-v for v in c]
    if any(v <= 0 for v in c):
        return False
    width = n // 2 + 1
    prev = (c[0::2] + [Fraction(0)] * width)[:width]
    cur = (c[1::2] + [Fraction(0)] * width)[:width]
    for _ in range(n - 1):
        if cur[0] <= 0:
            return False
        nxt = [prev[j + 1] - prev[0] * cur[j + 1] / cur[0]
               for j in range(width - 1)] + [Fraction(0)]
        prev, cur = cur, nxt
    return cur[0] > 0


def _coeffs(poly):
    return [Fraction(int(sp.Rational(v).p), int(sp.Rational(v).q))
            for v in poly.all_coeffs()]


def _all_on_axis(G):
    """Whether every root of ``G`` (root set symmetric under negation) is
    on the imaginary axis."""
    expr = G.as_expr()
    if G.eval(0) == 0:
        expr = sp.cancel(expr / _S)
    poly = sp.Poly(expr, _S)
    coeffs = poly.all_coeffs()[::-1]  # lowest power first
    if any(coeffs[k] != 0 for k in range(1, len(coeffs), 2)):
        return False  # not even: cannot happen for a symmetric root set
    u = sp.Symbol("u")
    H = sp.Poly(sum(coeffs[k] * u ** (k // 2) for k in range(0, len(coeffs), 2)), u)
    if H.degree() <= 0:
        return True
    if H.eval(0) == 0:
        return False
    return H.count_roots(None, 0) == H.degree()


def classify_matrix(J):
    """Decide where the eigenvalues of a square matrix lie.

    Parameters
    ----------
    J : sympy.Matrix
        Square; exact when every entry is rational.

    Returns
    -------
    stability : {"stable", "unstable", "critical"}
    exact : bool
    eigenvalues : numpy.ndarray of complex
    """
    n = J.shape[0]
    try:
        A = np.array(J.evalf(), dtype=float).reshape(n, n)
        eig = np.linalg.eigvals(A)
    except (TypeError, ValueError):
        return "critical", False, np.full(n, np.nan + 0j)
    if not np.all(np.isfinite(A)):
        return "critical", False, np.full(n, np.nan + 0j)
    if all(v.is_Rational for v in J):
        p = sp.Poly(J.charpoly(_S).as_expr(), _S, domain="QQ")
        if hurwitz(_coeffs(p)):
            return "stable", True, eig
        P = sp.Poly(sp.sqf_part(p.as_expr()), _S, domain="QQ")
        Pm = sp.Poly(P.as_expr().subs(_S, -_S), _S, domain="QQ")
        G = sp.gcd(P, Pm)
        R = sp.quo(P, G)
        if G.degree() > 0 and not _all_on_axis(G):
            return "unstable", True, eig
        if not hurwitz(_coeffs(R)):
            return "unstable", True, eig
        return "critical", True, eig
    scale = 1.0 + np.abs(A).max()
    tol = 1e-9 * scale
    top = eig.real.max()
    if top > tol:
        return "unstable", False, eig
    if top < -tol:
        return "stable", False, eig
    return "critical", False, eig


def _fmt_point(params):
    if not params:
        return ""
    return " at " + ", ".join(f"{k} = {float(v):g}" for k, v in params.items())


def _points(field):
    if not field.active:
        return [field.point(())]
    if len(field.active) <= 4:
        return field.grid(3)
    return field.vertices() + [field.center()]


def run_linearization(field):
    """Layer 1 on a validated :class:`~hysteresis_ftc.iss._field.Field`."""
    start = time.perf_counter()
    if not field.smooth:
        return LinearizationEvidence(
            result="inconclusive", kind="proof", wall_time=time.perf_counter() - start,
            summary="The field has non-smooth terms (Abs, sign, Piecewise, ...), "
                    "so the linearisation test does not apply.",
            points=(), covers_box=not field.active)
    jac = field.g.jacobian(field.e).subs({**{e: 0 for e in field.e},
                                          **{s: 0 for s in field.x}})
    points = []
    for params in _points(field):
        J = sp.simplify(jac.subs(params))
        stability, exact, eig = classify_matrix(J)
        points.append(LinearPoint(parameters={k: v for k, v in params.items()
                                              if k in field.active},
                                  jacobian=J, eigenvalues=eig,
                                  stability=stability, exact=exact))
    elapsed = time.perf_counter() - start
    single = not field.active
    all_exact = all(p.exact for p in points)
    unstable = [p for p in points if p.stability == "unstable"]
    critical = [p for p in points if p.stability == "critical"]
    sampled = ("" if single else
               f" at all {len(points)} sampled parameter values (vertices, "
               "edge midpoints and centre of the box)")
    if unstable:
        p = unstable[0]
        return LinearizationEvidence(
            result="not ISS", kind="proof" if p.exact else "numerical certificate",
            wall_time=elapsed, points=tuple(points), covers_box=single,
            summary=(f"The Jacobian{_fmt_point(p.parameters)} has an eigenvalue "
                     f"with positive real part (max Re = "
                     f"{p.eigenvalues.real.max():.4g}), so the unforced "
                     "equilibrium is unstable and the field is not ISS"
                     + (" for that parameter." if p.parameters else ".")))
    if critical and field.linear:
        p = critical[0]
        return LinearizationEvidence(
            result="not ISS", kind="proof" if p.exact else "numerical certificate",
            wall_time=elapsed, points=tuple(points), covers_box=single,
            summary=(f"The linear field{_fmt_point(p.parameters)} has an "
                     "eigenvalue on the imaginary axis, so it is not "
                     "asymptotically stable and not ISS."))
    if critical:
        return LinearizationEvidence(
            result="inconclusive", kind="proof" if all_exact else "numerical certificate",
            wall_time=elapsed, points=tuple(points), covers_box=single,
            summary=(f"The Jacobian{_fmt_point(critical[0].parameters)} has "
                     "eigenvalues on the imaginary axis and none to the right: "
                     "the linearisation decides nothing."))
    kind = "proof" if all_exact else "numerical certificate"
    if not single:
        return LinearizationEvidence(
            result="locally ISS", kind="evidence", wall_time=elapsed,
            points=tuple(points), covers_box=False,
            summary=("The Jacobian is Hurwitz" + sampled + "; sampled values do "
                     "not cover the box (the LMI layer does)."))
    if field.linear:
        return LinearizationEvidence(
            result="ISS", kind=kind, wall_time=elapsed, points=tuple(points),
            covers_box=True,
            summary="The field is linear and its matrix is Hurwitz, so it is ISS.")
    return LinearizationEvidence(
        result="locally ISS", kind=kind, wall_time=elapsed, points=tuple(points),
        covers_box=True,
        summary=("The Jacobian at the equilibrium is Hurwitz, so the field is "
                 "locally ISS."))


def linearization(f: Any, xi: Sequence[Any], x: Sequence[Any],
                  a: Sequence[Any] | None = None,
                  a_box: Sequence[tuple[float, float]] | None = None, *,
                  equilibrium: Any = None) -> LinearizationEvidence:
    """Layer 1: the Jacobian ``df/dxi`` at the equilibrium, at ``x = 0``.

    Parameters
    ----------
    f : sympy expression or sequence of len(xi) expressions
        The field ``xi' = f(xi, x, a)``.
    xi, x, a : sequence of sympy.Symbol
        State, input and parameters (``a`` may be omitted).
    a_box : sequence of len(a) (low, high) pairs, or dict, default=None
        The parameter box; required for the parameters ``f`` uses.
    equilibrium : sequence of len(xi) floats, default=zeros
        ``xi*`` with ``f(xi*, 0, a) = 0`` for every ``a`` in the box.

    Returns
    -------
    LinearizationEvidence
        Without a parameter range: ``"locally ISS"`` (``"ISS"`` for a linear
        field) if Hurwitz, ``"not ISS"`` if an eigenvalue has positive real
        part (for a linear field, also if one lies on the imaginary axis),
        ``"inconclusive"`` otherwise; kind ``"proof"`` when decided in exact
        arithmetic (rational entries), else ``"numerical certificate"``.
        Over a box the Jacobian is examined at the vertices, edge midpoints
        and centre; an unstable one proves "not ISS" (at that parameter),
        all Hurwitz is ``"evidence"`` only.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import linearization
    >>> xi, x = sp.symbols("xi x")
    >>> linearization(-xi**3 + x, [xi], [x]).result
    'inconclusive'
    >>> linearization(-xi + xi**2 * x, [xi], [x]).result
    'locally ISS'
    """
    return run_linearization(make_field("linearization", f, xi, x, a, a_box,
                                        equilibrium))
