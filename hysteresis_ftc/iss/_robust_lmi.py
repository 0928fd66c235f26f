"""Layer 2: one quadratic Lyapunov function for the whole parameter box.

The Jacobian ``A(a) = df/dxi`` at the equilibrium is affine (more generally
multi-affine) in ``a`` for the zero dynamics ``psi + Phi a``. Then
``A(a)^T P + P A(a)`` is multi-affine in ``a`` and its largest eigenvalue is
convex along each coordinate, so it is negative on the whole box as soon as
it is at the vertices. Eigenvalues of ``A`` at the vertices do not give
that: a convex combination of Hurwitz matrices need not be Hurwitz.

The LMI ``P >= I``, ``A_k^T P + P A_k <= -I`` (minimising ``lambda_max(P)``)
is solved with cvxpy and Clarabel; the answer is then rounded to a rational
matrix and the inequalities are checked exactly (leading principal minors),
which turns the numerical certificate into a verified one.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np
import sympy as sp

from ._field import make_field
from ._report import LMIEvidence

__all__ = ["robust_lmi", "exact_positive_definite"]


def exact_positive_definite(M):
    """Whether a symmetric matrix of Fractions is positive definite.

    Gaussian elimination without pivoting in exact arithmetic: all pivots
    positive iff positive definite (Sylvester's criterion).
    """
    n = len(M)
    A = [list(row) for row in M]
    for k in range(n):
        if A[k][k] <= 0:
            return False
        for i in range(k + 1, n):
            factor = A[i][k] / A[k][k]
            if factor:
                for j in range(k, n):
                    A[i][j] -= factor * A[k][j]
    return True


def _fractions(A):
    return [[Fraction(float(v)) if not isinstance(v, sp.Rational)
             else Fraction(int(v.p), int(v.q)) for v in row] for row in A]


def _vertex_jacobians(field):
    jac = field.g.jacobian(field.e).subs({**{e: 0 for e in field.e},
                                          **{s: 0 for s in field.x}})
    return jac, [sp.simplify(jac.subs(v)) for v in field.vertices()]


def run_lmi(field):
    """Layer 2 on a validated field."""
    import cvxpy as cp

    start = time.perf_counter()
    n = field.nz
    jac, mats = _vertex_jacobians(field)
    vertices = tuple({k: v[k] for k in field.active} for v in field.vertices())
    if not field.smooth:
        return LMIEvidence(result="inconclusive", kind="proof",
                           summary="The field is not smooth; no Jacobian to test.",
                           wall_time=time.perf_counter() - start, vertices=vertices)
    if not field.multiaffine:
        return LMIEvidence(
            result="inconclusive", kind="proof", wall_time=time.perf_counter() - start,
            vertices=vertices,
            summary=("The Jacobian is not multi-affine in the parameters, so a "
                     "Lyapunov matrix common to the vertices would not cover "
                     "the box; the LMI was not solved."))
    try:
        A = [np.array(M.evalf(), dtype=float).reshape(n, n) for M in mats]
    except (TypeError, ValueError):
        return LMIEvidence(result="inconclusive", kind="proof",
                           summary="The Jacobian at the equilibrium is not finite.",
                           wall_time=time.perf_counter() - start, vertices=vertices)
    P = cp.Variable((n, n), symmetric=True)
    gamma = cp.Variable()
    eye = np.eye(n)
    cons = [P >> eye, P << gamma * eye]
    cons += [Ak.T @ P + P @ Ak << -eye for Ak in A]
    prob = cp.Problem(cp.Minimize(gamma), cons)
    try:
        prob.solve(solver="CLARABEL")
    except cp.error.SolverError as exc:
        return LMIEvidence(result="inconclusive", kind="numerical certificate",
                           summary=f"The LMI solver failed ({exc}).",
                           wall_time=time.perf_counter() - start, vertices=vertices,
                           status="solver_error")
    status = prob.status
    if status not in ("optimal", "optimal_inaccurate") or P.value is None:
        return LMIEvidence(
            result="inconclusive", kind="numerical certificate",
            wall_time=time.perf_counter() - start, vertices=vertices, status=status,
            summary=(f"No common quadratic Lyapunov function for the "
                     f"{len(A)} vertex Jacobian(s) (solver: {status}); this does not "
                     "mean instability."))
    Pn = (P.value + P.value.T) / 2
    # Round to a rational matrix with modest denominators and check exactly.
    scale = 2.0 ** 30
    Pq = [[Fraction(round(Pn[i, j] * scale)) / Fraction(int(scale))
           for j in range(n)] for i in range(n)]
    for i in range(n):
        for j in range(i):
            Pq[i][j] = Pq[j][i]
    exact_ok = all(v.is_Rational for M in mats for v in M)
    verified = exact_ok and exact_positive_definite(Pq)
    margins = []
    for M, Ak in zip(mats, A):
        Pf = np.array([[float(v) for v in row] for row in Pq])
        Q = -(Ak.T @ Pf + Pf @ Ak)
        margins.append(np.linalg.eigvalsh(Q).min())
        if verified:
            Mq = _fractions(M.tolist())
            negQ = [[-(sum(Mq[k][i] * Pq[k][j] for k in range(n))
                       + sum(Pq[i][k] * Mq[k][j] for k in range(n)))
                     for j in range(n)] for i in range(n)]
            verified = exact_positive_definite(negQ)
    Pf = np.array([[float(v) for v in row] for row in Pq])
    margin = float(min(margins) / np.linalg.eigvalsh(Pf).max())
    elapsed = time.perf_counter() - start
    if min(margins) <= 0:
        return LMIEvidence(
            result="inconclusive", kind="numerical certificate", wall_time=elapsed,
            P=Pf, vertices=vertices, margin=margin, status=status,
            summary=("The LMI solver returned a matrix that fails the vertex "
                     "inequalities after rounding; no certificate."))
    kind = "verified certificate" if verified else "numerical certificate"
    where = (f"all {len(A)} vertices of the box" if field.active
             else "the parameter value")
    if field.linear:
        result, what = "ISS", "ISS"
    else:
        result, what = "locally ISS", "locally ISS"
    check = ("checked exactly in rational arithmetic" if verified
             else "not checked exactly")
    return LMIEvidence(
        result=result, kind=kind, wall_time=elapsed, P=Pf, vertices=vertices,
        margin=margin, status=status,
        summary=(f"One Lyapunov matrix P serves the Jacobians at {where} "
                 f"({check}; decay rate >= {margin / 2:.3g}), so the field is "
                 f"{what} for every parameter in the box."))


def robust_lmi(f: Any, xi: Sequence[Any], x: Sequence[Any], a: Sequence[Any] | None = None,
               a_box: Sequence[tuple[float, float]] | None = None, *,
               equilibrium: Any = None) -> LMIEvidence:
    """Layer 2: a common Lyapunov matrix for the vertex Jacobians.

    Parameters
    ----------
    f, xi, x, a, a_box, equilibrium
        As for :func:`hysteresis_ftc.iss.linearization`.

    Returns
    -------
    LMIEvidence
        ``"locally ISS"`` for every parameter in the box (``"ISS"`` for a
        field affine in ``(xi, x)``) when ``P`` is found; kind ``"verified
        certificate"`` when the rounded rational ``P`` passes the exact
        check, ``"numerical certificate"`` otherwise. ``"inconclusive"``
        when the LMI is infeasible (no common *quadratic* Lyapunov function
        need exist for a robustly stable family) or the Jacobian is not
        multi-affine in ``a``.

    Examples
    --------
    Both vertex matrices are Hurwitz, their average is not, and no common
    ``P`` exists:

    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import robust_lmi
    >>> x1, x2, u, a = sp.symbols("x1 x2 u a")
    >>> f = [-x1 + 10 * a * x2, 10 * (1 - a) * x1 - x2 + u]
    >>> robust_lmi(f, [x1, x2], [u], [a], [(0, 1)]).result
    'inconclusive'
    """
    return run_lmi(make_field("robust_lmi", f, xi, x, a, a_box, equilibrium))
