"""Layer 3: a sum-of-squares ISS-Lyapunov certificate for polynomial fields.

Dissipation form. With ``e = xi - xi*`` and the field ``g(e, x, a)``, find
polynomials

* ``V(e) = sum_ij v_ij e_i^(2j) + m_V(e)^T Q_V m_V(e)``,
* ``sigma(x) = m_s(x)^T Q_s m_s(x)`` (no constant or linear monomial in
  ``m_s``, so ``sigma(0) = 0``),
* ``l(e) = sum_ij c_ij e_i^(2j)``,

with ``v, c >= 0``, ``sum_j v_ij > 0`` and ``sum_j c_ij > 0`` for each
coordinate ``i`` (so the diagonal parts are positive definite and radially
unbounded), ``Q_V, Q_s >= 0``, and at every vertex ``a_k`` of the box

    ``D_k(e, x) = -dV/de . g(e, x, a_k) + sigma(x) - l(e) = m_D^T Q_Dk m_D``,
    ``Q_Dk >= 0``.

``D`` is affine in each parameter, so ``D >= 0`` on the whole box, i.e.
``dV/dt <= -l(e) + sigma(x)``: ``V`` is an ISS-Lyapunov function and the
field is ISS (Sontag and Wang, 1995, Theorem 1).

The Gram matrices are written out here with sympy-free exponent tuples and
solved by cvxpy with Clarabel, in two passes: first maximise the smallest
coordinate weight of ``v`` and ``c`` with PSD Gram matrices (the solution
lies in the relative interior of the optimal face), drop every monomial
whose Gram diagonal vanishes there (a facial reduction), then maximise the
smallest Gram eigenvalue on the reduced bases. Monomial bases are pruned
first with the Newton polytope and the diagonal-consistency rule.

A-posteriori check ("verified certificate"): ``V``, ``sigma``, ``l`` are
*defined* from the rounded solver values as exact rationals; each ``D_k``
is then computed exactly, and its residual ``r_k = D_k - m^T Q_Dk m``
spread over the Gram entries as ``E_k`` with ``||E_k||_F`` exact. If
``lambda_min(Q_Dk)`` (less the floating-point error bound of the
eigenvalue routine) exceeds ``||E_k||_F``, then ``Q_Dk + E_k`` is positive
semidefinite and matches ``D_k`` exactly: ``D_k`` is SOS.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np
import scipy.sparse as sps
import sympy as sp

from ._field import make_field
from ._report import SOSAttempt, SOSEvidence

__all__ = ["sos_certificate"]

_EPS = np.finfo(float).eps
#: Rounds of zero-diagonal removal before giving up on a strictly feasible face.
_MAX_REDUCTIONS = 4
#: Clarabel's iteration cap and time limit (seconds) for one SDP.
_MAX_ITER = 100
_TIME_LIMIT = 20.0
#: A Gram margin below this is the solver's noise, not a certificate.
_MARGIN_FLOOR = 1e-7


# --- exact polynomials as {exponent tuple: Fraction} -------------------------

def _padd(p, q, scale=1):
    out = dict(p)
    for m, c in q.items():
        out[m] = out.get(m, 0) + scale * c
    return {m: c for m, c in out.items() if c != 0}


def _pmul(p, q):
    out = {}
    for m1, c1 in p.items():
        for m2, c2 in q.items():
            m = tuple(a + b for a, b in zip(m1, m2))
            out[m] = out.get(m, 0) + c1 * c2
    return {m: c for m, c in out.items() if c != 0}


def _pdiff(p, i):
    out = {}
    for m, c in p.items():
        if m[i]:
            mm = list(m)
            mm[i] -= 1
            out[tuple(mm)] = out.get(tuple(mm), 0) + c * m[i]
    return out


def _gram_poly(basis, Q):
    out = {}
    n = len(basis)
    for i in range(n):
        for j in range(n):
            if Q[i][j]:
                m = tuple(a + b for a, b in zip(basis[i], basis[j]))
                out[m] = out.get(m, 0) + Q[i][j]
    return {m: c for m, c in out.items() if c != 0}


def _to_expr(p, symbols):
    return sum((sp.Float(float(c), 12) * sp.prod([s**k for s, k in zip(symbols, m)])
                for m, c in p.items()), sp.Integer(0))


# --- monomial bases --------------------------------------------------------

def _unit(nv, i, k):
    m = [0] * nv
    m[i] = k
    return tuple(m)


def _monomials(nv, variables, low, high):
    """Exponent tuples in ``variables`` (indices) with total degree in
    ``[low, high]``."""
    out = []
    for deg in range(low, high + 1):
        for combo in itertools.combinations_with_replacement(variables, deg):
            m = [0] * nv
            for v in combo:
                m[v] += 1
            out.append(tuple(m))
    return out


def _in_hull(point, pts):
    """Whether ``point`` lies in the convex hull of ``pts`` (an LP)."""
    from scipy.optimize import linprog

    pts = np.asarray(pts, dtype=float)
    k = len(pts)
    A_eq = np.vstack([pts.T, np.ones((1, k))])
    b_eq = np.concatenate([np.asarray(point, dtype=float), [1.0]])
    res = linprog(np.zeros(k), A_eq=A_eq, b_eq=b_eq, bounds=(0, None),
                  method="highs")
    return res.status == 0


def _newton_basis(support, nv):
    """Half Newton polytope of ``support``, then diagonal consistency."""
    support = set(support)
    if not support:
        return []
    pts = sorted(support)
    arr = np.array(pts)
    top = arr.sum(axis=1).max()
    lo_deg = arr.sum(axis=1).min()
    maxes, mins = arr.max(axis=0), arr.min(axis=0)
    cands = []
    for m in _monomials(nv, range(nv), (lo_deg + 1) // 2, top // 2):
        twice = [2 * v for v in m]
        if any(t > hi or t < lo for t, hi, lo in zip(twice, maxes, mins)):
            continue
        if tuple(twice) in support or _in_hull(twice, pts):
            cands.append(m)
    return _diagonal_consistency(cands, support)


def _diagonal_consistency(basis, support):
    basis = list(basis)
    while True:
        products = {}
        for i, b1 in enumerate(basis):
            for b2 in basis[i + 1:]:
                m = tuple(p + q for p, q in zip(b1, b2))
                products[m] = products.get(m, 0) + 1
        keep = [b for b in basis
                if tuple(2 * v for v in b) in support
                or products.get(tuple(2 * v for v in b), 0) > 0]
        if len(keep) == len(basis):
            return keep
        basis = keep


# --- the SDP ---------------------------------------------------------------

class _Structure:
    """Monomial bases of one attempt."""

    def __init__(self, *, B_V, vdiag, B_s, ldiag, B_D):
        self.B_V, self.vdiag, self.B_s, self.ldiag = B_V, vdiag, B_s, ldiag
        self.B_D = B_D  # one basis per vertex

    def sizes(self):
        return (len(self.B_V), len(self.B_s)) + tuple(len(b) for b in self.B_D)


def _gram_map(basis, index):
    """Sparse map from ``vec(Q)`` (column-major) to coefficients in ``index``."""
    n = len(basis)
    rows, cols = [], []
    for i in range(n):
        for j in range(n):
            m = tuple(a + b for a, b in zip(basis[i], basis[j]))
            rows.append(index[m])
            cols.append(i + j * n)
    return sps.csr_matrix((np.ones(len(rows)), (rows, cols)),
                          shape=(len(index), n * n))


def _diag_map(monos, index):
    rows = [index[m] for m in monos]
    return sps.csr_matrix((np.ones(len(rows)), (rows, range(len(rows)))),
                          shape=(len(index), len(monos)))


def _v_monomials(st, nv):
    monos = set(m for m in st.vdiag)
    for b1 in st.B_V:
        for b2 in st.B_V:
            monos.add(tuple(a + b for a, b in zip(b1, b2)))
    return sorted(monos)


def _grad_support(vmonos, g_polys, nz):
    """Monomials of ``dV/de . g`` for a V with monomials ``vmonos``."""
    out = set()
    for mu in vmonos:
        for i in range(nz):
            if mu[i]:
                d = list(mu)
                d[i] -= 1
                for nu in g_polys[i]:
                    out.add(tuple(a + b for a, b in zip(d, nu)))
    return out


def _grad_map(vmonos, g_polys, nz, index):
    """Sparse map from V's coefficients to those of ``dV/de . g`` in ``index``."""
    data, rows, cols = [], [], []
    for col, mu in enumerate(vmonos):
        for i in range(nz):
            if mu[i]:
                d = list(mu)
                d[i] -= 1
                for nu, c in g_polys[i].items():
                    m = tuple(a + b for a, b in zip(d, nu))
                    rows.append(index[m])
                    cols.append(col)
                    data.append(float(c) * mu[i])
    return sps.csr_matrix((data, (rows, cols)), shape=(len(index), len(vmonos)))


def _solve(st, g_vertices, nz, nv, mode, floor=None, deadline=None):
    """Solve the SDP of structure ``st``.

    ``mode``: ``"face"`` maximises the smallest coordinate weight of ``v``
    and ``c`` with PSD Gram matrices; ``"center"`` only asks those weights
    to be ``>= floor`` (a feasibility problem, whose interior-point solution
    lies in the relative interior of the feasible set); ``"margin"``
    maximises the smallest Gram eigenvalue and weight together.
    ``deadline`` (a ``time.perf_counter`` instant) caps the solver's time
    limit; past it the SDP is not solved.
    """
    import cvxpy as cp

    limit = _TIME_LIMIT
    if deadline is not None:
        limit = min(limit, deadline - time.perf_counter())
        if limit <= 0:
            return {"status": "time budget spent", "level": None}

    for i in range(nz):
        if not any(m[i] for m in st.vdiag) or not any(m[i] for m in st.ldiag):
            return None
    vmonos = _v_monomials(st, nv)
    vindex = {m: k for k, m in enumerate(vmonos)}
    nBV = len(st.B_V)
    # V's coefficients from [vec(Q_V); v]
    A_V = sps.hstack([_gram_map(st.B_V, vindex) if nBV else
                      sps.csr_matrix((len(vmonos), 0)),
                      _diag_map(st.vdiag, vindex)]).tocsr()

    Q_V = cp.Variable((nBV, nBV), symmetric=True) if nBV else None
    v = cp.Variable(len(st.vdiag), nonneg=True)
    nBs = len(st.B_s)
    Q_s = cp.Variable((nBs, nBs), symmetric=True) if nBs else None
    c = cp.Variable(len(st.ldiag), nonneg=True)
    Q_D = [cp.Variable((len(b), len(b)), symmetric=True) if b else None
           for b in st.B_D]
    level = cp.Variable()

    zV = cp.hstack([cp.vec(Q_V, order="F"), v]) if nBV else v
    cons, traces = [], [cp.sum(v), cp.sum(c)]
    grams = [Q for Q in [Q_V, Q_s, *Q_D] if Q is not None]
    for Q in grams:
        n = Q.shape[0]
        cons.append(Q >> (level * np.eye(n) if mode == "margin" else 0))
        traces.append(cp.trace(Q))
    cons.append(sum(traces) == 1)
    for i in range(nz):
        vi = [k for k, m in enumerate(st.vdiag) if m[i]]
        ci = [k for k, m in enumerate(st.ldiag) if m[i]]
        cons.append(cp.sum(v[vi]) >= level)
        cons.append(cp.sum(c[ci]) >= level)

    for k, (g_polys, B_D) in enumerate(zip(g_vertices, st.B_D)):
        grad_sup = _grad_support(vmonos, g_polys, nz)
        monos = set(grad_sup) | set(st.ldiag)
        for b1 in st.B_s:
            for b2 in st.B_s:
                monos.add(tuple(a + b for a, b in zip(b1, b2)))
        for b1 in B_D:
            for b2 in B_D:
                monos.add(tuple(a + b for a, b in zip(b1, b2)))
        index = {m: r for r, m in enumerate(sorted(monos))}
        T = _grad_map(vmonos, g_polys, nz, index) @ A_V
        rhs = -(T @ zV) - _diag_map(st.ldiag, index) @ c
        if nBs:
            rhs = rhs + _gram_map(st.B_s, index) @ cp.vec(Q_s, order="F")
        lhs = (_gram_map(B_D, index) @ cp.vec(Q_D[k], order="F") if B_D
               else np.zeros(len(index)))
        cons.append(lhs == rhs)

    if mode == "center":
        cons.append(level == floor)
        prob = cp.Problem(cp.Minimize(0), cons)
    else:
        prob = cp.Problem(cp.Maximize(level), cons)
    try:
        prob.solve(solver="CLARABEL", max_iter=_MAX_ITER, time_limit=limit)
    except cp.error.SolverError as exc:
        return {"status": f"solver failure: {exc}"}
    out = {"status": prob.status, "level": level.value}
    if prob.status in ("optimal", "optimal_inaccurate"):
        def sym(Q):
            return None if Q is None else (Q.value + Q.value.T) / 2

        out.update(Q_V=sym(Q_V), v=v.value, Q_s=sym(Q_s), c=c.value,
                   Q_D=[sym(Q) for Q in Q_D])
    return out


def _reduce(st, sol, tol):
    """Drop monomials whose Gram diagonal (or weight) vanishes at ``sol``."""
    def keep(basis, Q):
        if Q is None:
            return []
        d = np.diag(Q)
        return [b for b, di in zip(basis, d) if di > tol]

    return _Structure(
        B_V=keep(st.B_V, sol["Q_V"]),
        vdiag=[m for m, vi in zip(st.vdiag, sol["v"]) if vi > tol],
        B_s=keep(st.B_s, sol["Q_s"]),
        ldiag=[m for m, ci in zip(st.ldiag, sol["c"]) if ci > tol],
        B_D=[keep(b, Q) for b, Q in zip(st.B_D, sol["Q_D"])])


def _fr(Q):
    n = Q.shape[0]
    F = [[Fraction(0)] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            F[i][j] = F[j][i] = Fraction(float(Q[i, j]))
    return F


def _eig_margin(Q):
    """Smallest eigenvalue less a bound on the eigenvalue routine's error."""
    if Q is None or Q.size == 0:
        return np.inf
    n = Q.shape[0]
    return float(np.linalg.eigvalsh(Q).min() - 4 * n * _EPS * np.abs(Q).sum())


def _decision(st, sol):
    """The solution as exact pieces ``z_j * P_j``.

    Returns ``(kinds, polys, z)``: for each decision entry its kind (``"QV"``,
    ``"v"``, ``"Qs"``, ``"c"``), the polynomial it multiplies and its exact
    value (the solver's float, read exactly).
    """
    kinds, polys, z = [], [], []

    def gram(kind, basis, Q):
        for i in range(len(basis)):
            for j in range(i, len(basis)):
                m = tuple(a + b for a, b in zip(basis[i], basis[j]))
                kinds.append(kind)
                polys.append({m: Fraction(1 if i == j else 2)})
                z.append(Fraction(float((Q[i, j] + Q[j, i]) / 2)))

    if st.B_V:
        gram("QV", st.B_V, sol["Q_V"])
    for m, val in zip(st.vdiag, sol["v"]):
        kinds.append("v")
        polys.append({m: Fraction(1)})
        z.append(Fraction(float(val)))
    if st.B_s:
        gram("Qs", st.B_s, sol["Q_s"])
    for m, val in zip(st.ldiag, sol["c"]):
        kinds.append("c")
        polys.append({m: Fraction(1)})
        z.append(Fraction(float(val)))
    return kinds, polys, z


def _solve_exact(M, w):
    """A solution of ``M y = w`` (M square, possibly singular) in Fractions."""
    n = len(M)
    A = [list(row) + [w[i]] for i, row in enumerate(M)]
    pivots, r = [], 0
    for col in range(n):
        piv = next((i for i in range(r, n) if A[i][col] != 0), None)
        if piv is None:
            continue
        A[r], A[piv] = A[piv], A[r]
        for i in range(n):
            if i != r and A[i][col] != 0:
                f = A[i][col] / A[r][col]
                A[i] = [a - f * b for a, b in zip(A[i], A[r])]
        pivots.append(col)
        r += 1
    if any(all(v == 0 for v in A[i][:n]) and A[i][n] != 0 for i in range(r, n)):
        return None
    y = [Fraction(0)] * n
    for i, col in enumerate(pivots):
        y[col] = A[i][n] / A[i][col]
    return y


def _project(rows, z):
    """Least-norm exact correction of ``z`` onto ``{z : rows . z = 0}``."""
    if not rows:
        return z
    w = [sum((c * z[j] for j, c in row.items()), Fraction(0)) for row in rows]
    if all(v == 0 for v in w):
        return z
    M = [[sum((c * r2.get(j, 0) for j, c in r1.items()), Fraction(0))
          for r2 in rows] for r1 in rows]
    y = _solve_exact(M, w)
    if y is None:
        return None
    out = list(z)
    for yi, row in zip(y, rows):
        if yi:
            for j, c in row.items():
                out[j] -= yi * c
    return out


def _sym_matrix(basis, kinds, z, kind):
    n = len(basis)
    Q = np.zeros((n, n))
    vals = iter(v for k, v in zip(kinds, z) if k == kind)
    for i in range(n):
        for j in range(i, n):
            Q[i, j] = Q[j, i] = float(next(vals))
    return Q


def _verify(st, sol, g_vertices, nz, nv):
    """A-posteriori check; returns (verified, margin, residual, V, sigma, l).

    ``V``, ``sigma`` and ``l`` are first made to match every monomial the
    Gram bases cannot represent exactly (a least-norm rational correction of
    the solver's values), then each ``D_k`` is compared with its Gram matrix.
    """
    kinds, polys, z = _decision(st, sol)
    # D_k = sum_j z_j * contribution_kj
    contrib = []
    for g_polys in g_vertices:
        per = []
        for kind, P in zip(kinds, polys):
            if kind in ("QV", "v"):
                d = {}
                for i in range(nz):
                    d = _padd(d, _pmul(_pdiff(P, i), g_polys[i]), -1)
                per.append(d)
            elif kind == "Qs":
                per.append(P)
            else:
                per.append({m: -c for m, c in P.items()})
        contrib.append(per)
    counts_all = []
    rows = []
    for per, B_D in zip(contrib, st.B_D):
        counts = {}
        for b1 in B_D:
            for b2 in B_D:
                m = tuple(a + b for a, b in zip(b1, b2))
                counts[m] = counts.get(m, 0) + 1
        counts_all.append(counts)
        by_mono = {}
        for j, d in enumerate(per):
            for m, cf in d.items():
                if m not in counts:
                    by_mono.setdefault(m, {})[j] = cf
        rows.extend(row for row in by_mono.values() if row)
    z = _project(rows, z)
    nan = float("nan")
    if z is None:
        return False, nan, np.inf, {}, {}, {}
    if any(v < 0 for k, v in zip(kinds, z) if k in ("v", "c")):
        return False, nan, np.inf, {}, {}, {}

    V, sigma, lpoly = {}, {}, {}
    for kind, P, val in zip(kinds, polys, z):
        if kind in ("QV", "v"):
            V = _padd(V, P, val)
        elif kind == "Qs":
            sigma = _padd(sigma, P, val)
        else:
            lpoly = _padd(lpoly, P, val)
    margins = []
    if st.B_V:
        margins.append(_eig_margin(_sym_matrix(st.B_V, kinds, z, "QV")))
    if st.B_s:
        margins.append(_eig_margin(_sym_matrix(st.B_s, kinds, z, "Qs")))
    positive = all(any(val > 0 for k, P, val in zip(kinds, polys, z)
                       if k == kd and next(iter(P))[i])
                   for i in range(nz) for kd in ("v", "c"))
    residual, ok = 0.0, positive
    for per, B_D, Q, counts in zip(contrib, st.B_D, sol["Q_D"], counts_all):
        D = {}
        for val, d in zip(z, per):
            if val:
                D = _padd(D, d, val)
        gram = _gram_poly(B_D, _fr(Q)) if B_D else {}
        r = _padd(D, gram, -1)
        if any(m not in counts for m in r):
            return False, nan, np.inf, V, sigma, lpoly
        frob2 = sum(val * val / counts[m] for m, val in r.items())
        res = float(frob2) ** 0.5 * (1 + 1e-12)
        residual = max(residual, res)
        margin = _eig_margin(Q) if B_D else np.inf
        margins.append(margin)
        ok = ok and margin > res
    margin = float(min(margins)) if margins else np.inf
    ok = ok and all(mg > 0 for mg in margins)
    return ok, margin, residual, V, sigma, lpoly


def _g_polys(field, vertex):
    """Exact ``{exponent: Fraction}`` of each component of ``g`` at ``vertex``."""
    gens = field.e + field.x
    polys = []
    for gi in field.at(vertex):
        terms = sp.Poly(sp.expand(gi), *gens).terms()
        polys.append({m: Fraction(int(sp.Rational(cf).p), int(sp.Rational(cf).q))
                      for m, cf in terms if cf != 0})
    return polys


def _sigma_half_degree(support, nz, cap):
    """Half-degree of ``sigma`` that Young's inequality asks for.

    A cross term ``e^alpha x^beta`` is dominated by ``|e|^E`` (``E`` the
    highest degree of the terms free of ``x``, which ``l`` can match) plus
    ``|x|^s`` with ``s = q |beta|``, ``1/p + 1/q = 1``, ``p = E / |alpha|``.
    A larger ``sigma`` only adds monomials to every Gram basis.
    """
    pure = [sum(m[:nz]) for m in support if not any(m[nz:])]
    E = max(pure, default=2)
    need = 2.0
    for m in support:
        da, db = sum(m[:nz]), sum(m[nz:])
        if da == 0 or db == 0:
            continue
        if da < E:
            p = E / da
            need = max(need, db * p / (p - 1))
        else:
            need = max(need, 2.0 * db)
    return max(1, min(cap, math.ceil(need / 2 - 1e-9)))


def _attempt(field, degree, g_vertices, max_gram, tol, deadline=None):
    nz, nx = field.nz, field.nx
    nv = nz + nx
    d = degree // 2
    e_vars, x_vars = list(range(nz)), list(range(nz, nv))
    B_V = _monomials(nv, e_vars, 1, d)
    vdiag = [_unit(nv, i, 2 * j) for i in range(nz) for j in range(1, d + 1)]
    vmonos = set(vdiag) | {tuple(a + b for a, b in zip(b1, b2))
                           for b1 in B_V for b2 in B_V}
    grad_sup = set()
    for g_polys in g_vertices:
        grad_sup |= _grad_support(vmonos, g_polys, nz)
    top = max((sum(m) for m in grad_sup), default=2)
    half = max(top // 2, 1)
    B_s = _monomials(nv, x_vars, 1, _sigma_half_degree(grad_sup, nz, half)) if nx else []
    ldiag = [_unit(nv, i, 2 * j) for i in range(nz) for j in range(1, half + 1)]
    support = set(grad_sup) | set(ldiag)
    support |= {tuple(a + b for a, b in zip(b1, b2)) for b1 in B_s for b2 in B_s}
    B_D = _newton_basis(support, nv)
    st = _Structure(B_V=B_V, vdiag=vdiag, B_s=B_s, ldiag=ldiag,
                    B_D=[B_D] * len(g_vertices))
    if max(st.sizes()) > max_gram:
        return SOSAttempt(degree=degree, outcome=(
            f"skipped: a Gram matrix of size {max(st.sizes())} exceeds "
            f"max_gram = {max_gram}"), gram_sizes=st.sizes()), None
    sol = _solve(st, g_vertices, nz, nv, "face", deadline=deadline)
    if sol is not None and sol["status"] == "time budget spent":
        return SOSAttempt(degree=degree, outcome="skipped: the time budget was spent",
                          gram_sizes=st.sizes()), None
    if sol is None or sol["status"].startswith("solver failure"):
        status = "solver failure" if sol is None else sol["status"]
        return SOSAttempt(degree=degree, outcome=status, gram_sizes=st.sizes()), None
    if sol["status"] not in ("optimal", "optimal_inaccurate") or sol["level"] is None \
            or sol["level"] < tol:
        return SOSAttempt(degree=degree, outcome="no certificate at this degree",
                          gram_sizes=st.sizes()), None
    center = _solve(st, g_vertices, nz, nv, "center", floor=sol["level"] / 2,
                    deadline=deadline)
    if center is not None and center.get("status") in ("optimal", "optimal_inaccurate"):
        sol = center
    # Facial reduction: drop what vanishes, re-solve for a margin, repeat
    # while the margin is still at the solver's noise level.
    best, current = None, st
    for _ in range(_MAX_REDUCTIONS):
        scale = max([np.diag(Q).max() for Q in
                     [sol["Q_V"], sol["Q_s"], *sol["Q_D"]]
                     if Q is not None and Q.size]
                    + [np.max(sol["v"], initial=0), np.max(sol["c"], initial=0)])
        reduced = _reduce(current, sol, tol * scale)
        if best is not None and reduced.sizes() == current.sizes() and \
                len(reduced.vdiag) == len(current.vdiag) and \
                len(reduced.ldiag) == len(current.ldiag):
            break
        sol2 = _solve(reduced, g_vertices, nz, nv, "margin", deadline=deadline)
        if sol2 is None or sol2.get("status") not in ("optimal", "optimal_inaccurate") \
                or sol2["level"] is None:
            break
        best, current, sol = (reduced, sol2), reduced, sol2
        if sol2["level"] > _MARGIN_FLOOR:
            break
    if best is None or best[1]["level"] <= _MARGIN_FLOOR:
        return SOSAttempt(degree=degree, outcome="no certificate at this degree",
                          gram_sizes=(best[0] if best else st).sizes()), None
    st_b, sol_b = best
    ok, margin, residual, V, sigma, lpoly = _verify(st_b, sol_b, g_vertices, nz, nv)
    outcome = "verified certificate" if ok else "numerical certificate"
    return (SOSAttempt(degree=degree, outcome=outcome, margin=margin,
                       residual=residual, gram_sizes=st_b.sizes()),
            (V, sigma, lpoly))


def run_sos(field, degrees=(2, 4), max_gram=80, tol=1e-6, time_budget=None):
    """Layer 3 on a validated field.

    ``time_budget`` (seconds, or ``None`` for none) bounds the solver time
    of the whole search: no degree starts, and no SDP is solved, once it is
    spent (building a program is not interrupted).
    """
    start = time.perf_counter()
    deadline = None if time_budget is None else start + time_budget
    if not field.polynomial:
        return SOSEvidence(result="inconclusive", kind="proof",
                           summary="The field is not polynomial in (xi, x); the SOS "
                                   "layer does not apply.",
                           wall_time=time.perf_counter() - start)
    if field.active and not field.multiaffine:
        return SOSEvidence(result="inconclusive", kind="proof",
                           summary="The field is not multi-affine in the parameters, "
                                   "so vertex certificates would not cover the box.",
                           wall_time=time.perf_counter() - start)
    g_vertices = [_g_polys(field, vtx) for vtx in field.vertices()]
    attempts, found = [], None
    for degree in degrees:
        t0 = time.perf_counter()
        if deadline is not None and t0 >= deadline:
            attempts.append(SOSAttempt(degree=degree,
                                       outcome="skipped: the time budget was spent"))
            continue
        att, cert = _attempt(field, degree, g_vertices, max_gram, tol, deadline)
        att = SOSAttempt(degree=att.degree, outcome=att.outcome, margin=att.margin,
                         residual=att.residual, gram_sizes=att.gram_sizes,
                         wall_time=time.perf_counter() - t0)
        attempts.append(att)
        if cert is not None and (found is None or att.outcome == "verified certificate"):
            found = (att, cert)
        if att.outcome == "verified certificate":
            break
    elapsed = time.perf_counter() - start
    tried = ", ".join(str(a.degree) for a in attempts)
    if found is None:
        spent = [a.degree for a in attempts if "time budget" in a.outcome]
        budget = (f" within the time budget of {time_budget:g} s (degree "
                  f"{', '.join(map(str, spent))} not completed)" if spent else "")
        return SOSEvidence(
            result="inconclusive", kind="numerical certificate", wall_time=elapsed,
            attempts=tuple(attempts),
            summary=(f"No SOS ISS-Lyapunov certificate at degree {tried}{budget} (no "
                     "certificate at this degree; this says nothing against ISS)."))
    att, (V, sigma, lpoly) = found
    syms = field.e + field.x
    to_xi = field.to_xi
    kind = att.outcome
    where = (f" at all {len(g_vertices)} vertices of the box" if field.active else "")
    check = (f"Gram margin {att.margin:.2g} > residual {att.residual:.2g}"
             if kind == "verified certificate" else
             f"not verified: Gram margin {att.margin:.2g}, residual {att.residual:.2g}")
    return SOSEvidence(
        result="ISS", kind=kind, wall_time=elapsed, attempts=tuple(attempts),
        V=to_xi(_to_expr(V, syms)), sigma=_to_expr(sigma, syms),
        l=to_xi(_to_expr(lpoly, syms)), degree=att.degree,
        summary=(f"A degree-{att.degree} SOS ISS-Lyapunov function with "
                 f"dV/dt <= -l(xi) + sigma(x){where} ({check}) makes the field "
                 + ("ISS for every parameter in the box." if field.active
                    else "ISS.")))


def sos_certificate(f: Any, xi: Sequence[Any], x: Sequence[Any],
                    a: Sequence[Any] | None = None,
                    a_box: Sequence[tuple[float, float]] | None = None, *,
                    equilibrium: Any = None, degrees: Sequence[int] = (2, 4),
                    max_gram: int = 80, time_budget: float | None = None) -> SOSEvidence:
    """Layer 3: search a polynomial ISS-Lyapunov function, by increasing degree.

    Parameters
    ----------
    f, xi, x, a, a_box, equilibrium
        As for :func:`hysteresis_ftc.iss.linearization`; ``f`` must be
        polynomial in ``xi`` and ``x`` and multi-affine in ``a``.
    degrees : sequence of even int, default=(2, 4)
        Degrees of ``V`` to try, in order; the search stops at the first
        verified certificate.
    max_gram : int, default=80
        Skip a degree whose Gram matrices would be larger than this.
    time_budget : float, > 0, optional
        Seconds of solver time for the whole search; no degree starts, and
        no program is solved, once they are spent (building a program is
        not interrupted). Unbounded by default.

    Returns
    -------
    SOSEvidence
        ``"ISS"`` with kind ``"verified certificate"`` (the a-posteriori
        Gram check passed: a proof) or ``"numerical certificate"`` (the
        solver's answer only), and ``V``, ``sigma``, ``l``; or
        ``"inconclusive"`` ("no certificate at this degree" for each degree
        tried), which never means "not ISS".

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import sos_certificate
    >>> xi, x = sp.symbols("xi x")
    >>> ev = sos_certificate(-xi**3 + x, [xi], [x])
    >>> ev.result, ev.kind, ev.degree
    ('ISS', 'verified certificate', 4)
    """
    for d in degrees if isinstance(degrees, (list, tuple)) else [degrees]:
        if not isinstance(d, int) or isinstance(d, bool) or d < 2 or d % 2:
            from ..declare import fail
            fail("sos_certificate", "degrees", "a sequence of even integers >= 2",
                 degrees, TypeError if not isinstance(d, int) else ValueError)
    if not isinstance(degrees, (list, tuple)):
        degrees = (degrees,)  # type: ignore[assignment]  # one degree given bare
    if time_budget is not None:
        from ..declare import check_real
        time_budget = check_real("sos_certificate", "time_budget", time_budget, low=0.0,
                                 closed="neither")
    return run_sos(make_field("sos_certificate", f, xi, x, a, a_box, equilibrium),
                   degrees=tuple(degrees), max_gram=max_gram, time_budget=time_budget)
