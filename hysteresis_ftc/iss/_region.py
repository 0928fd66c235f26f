"""Layer 4: a rigorous contraction test by interval arithmetic.

For fields that are not polynomial (so the SOS layer does not apply), bound
the Jacobian ``J = dg/de`` entrywise over a region with interval arithmetic
(mpmath's ``iv`` context, outward rounding, infinite endpoints allowed), and
form its Metzler majorant ``M`` (``M_ii = sup J_ii``, ``M_ij = sup |J_ij|``).
If ``M`` is Hurwitz, ``d = -M^(-1) 1 > 0`` and, checked in interval
arithmetic, ``(M d)_i <= -c d_i`` with ``c > 0``: the matrix measure of every
``J`` in the region in the weighted max-norm ``|e|_d = max_i |e_i| / d_i`` is
at most ``-c``. Writing

    ``g(e, x) = [g(e, x) - g(0, x)] + [g(0, x) - g(0, 0)]``,

the first bracket contracts at rate ``c`` and the second is bounded by
``L |x|_inf`` with ``L = max_i (1/d_i) sum_k sup |dg_i/dx_k (0, x)|``, so

    ``|e(t)|_d <= exp(-c t) |e(0)|_d + (L / c) sup_s |x(s)|_inf``

while the solution stays in the region. On the whole space (when the
bounds are finite there) that is ISS with the linear gain ``L / c``; on a box
``|e_i| <= R``, ``|x|_inf <= delta`` it is local ISS for ``|e(0)|_d <= R`` and
inputs below ``min(delta, c R / L)``, which keep the solution inside.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import mpmath
import numpy as np
import sympy as sp
from mpmath import iv

from ._field import make_field
from ._report import RegionEvidence

__all__ = ["region_check", "interval_eval"]

_INF = mpmath.inf


def _lo(x):
    """Lower endpoint of an interval, as an mpmath.mpf."""
    return mpmath.mp.make_mpf(x._mpi_[0])


def _hi(x):
    """Upper endpoint of an interval, as an mpmath.mpf."""
    return mpmath.mp.make_mpf(x._mpi_[1])


def _monotone(fun):
    """Interval extension of an increasing function, rounded outward."""
    def ext(x):
        with mpmath.workprec(90):
            flo, fhi = fun(_lo(x)), fun(_hi(x))
            pad = mpmath.mpf(2) ** -70
            flo = flo - pad * (1 + abs(flo)) if mpmath.isfinite(flo) else flo
            fhi = fhi + pad * (1 + abs(fhi)) if mpmath.isfinite(fhi) else fhi
        return iv.mpf([flo, fhi])
    return ext


def _cosh(x):
    mag = max(abs(_lo(x)), abs(_hi(x)))
    low = 0 if (_lo(x) <= 0 <= _hi(x)) else min(abs(_lo(x)), abs(_hi(x)))
    up = _monotone(mpmath.cosh)(iv.mpf([0, mag]))
    lo = _monotone(mpmath.cosh)(iv.mpf([low, low]))
    return iv.mpf([_lo(lo), _hi(up)])


_FUNCS = {
    sp.sin: iv.sin, sp.cos: iv.cos, sp.tan: iv.tan, sp.exp: iv.exp,
    sp.log: iv.log, sp.tanh: _monotone(mpmath.tanh), sp.atan: _monotone(mpmath.atan),
    sp.sinh: _monotone(mpmath.sinh), sp.asinh: _monotone(mpmath.asinh),
    sp.cosh: _cosh, sp.erf: _monotone(mpmath.erf),
}


class _Unsupported(Exception):
    pass


def interval_eval(expr, env):
    """Enclose the range of a sympy expression over a box.

    Parameters
    ----------
    expr : sympy.Expr
    env : dict
        ``{symbol: mpmath.iv.mpf}`` for each free symbol.

    Returns
    -------
    mpmath.iv.mpf
        An interval containing every value of ``expr`` on the box.

    Raises
    ------
    ValueError
        For a function without an interval extension here.
    """
    try:
        return _eval(expr, env)
    except _Unsupported as exc:
        raise ValueError(f"no interval extension for {exc}") from None


def _eval(expr, env):
    if expr.is_Symbol:
        return env[expr]
    if expr.is_Integer:
        return iv.mpf(int(expr))
    if expr.is_Rational:
        return iv.mpf(int(expr.p)) / iv.mpf(int(expr.q))
    if expr.is_Float:
        return iv.mpf(mpmath.mpf(expr))
    if expr is sp.pi:
        return iv.pi
    if expr is sp.E:
        return iv.e
    if expr.is_Add:
        out = iv.mpf(0)
        for arg in expr.args:
            out = out + _eval(arg, env)
        return out
    if expr.is_Mul:
        out = iv.mpf(1)
        for arg in expr.args:
            out = out * _eval(arg, env)
        return out
    if expr.is_Pow:
        base, ex = expr.args
        b = _eval(base, env)
        if ex.is_Integer:
            n = int(ex)
            if n >= 0:
                return b ** n
            return iv.mpf(1) / (b ** (-n))
        if ex == sp.Rational(1, 2):
            return iv.sqrt(b)
        if ex.is_Rational and _lo(b) >= 0:
            return iv.exp(_eval(ex, env) * iv.log(b))
        raise _Unsupported(expr)
    if isinstance(expr, sp.Abs):
        return abs(_eval(expr.args[0], env))
    fun = _FUNCS.get(type(expr))
    if fun is not None and len(expr.args) == 1:
        return fun(_eval(expr.args[0], env))
    raise _Unsupported(expr)


def _bounds(entry):
    """Float endpoints (exact: the iv context works in double precision)."""
    return float(_lo(entry)), float(_hi(entry))


def _box_env(field, radius, input_radius):
    env = {}
    for e in field.e:
        env[e] = iv.mpf([-radius, radius]) if math.isfinite(radius) else iv.mpf([-_INF, _INF])
    for s in field.x:
        env[s] = (iv.mpf([-input_radius, input_radius]) if math.isfinite(input_radius)
                  else iv.mpf([-_INF, _INF]))
    for s in field.a:
        if s in field.box:
            lo, hi = field.box[s]
            env[s] = iv.mpf([_lo(_eval(lo, {})), _hi(_eval(hi, {}))])
    return env


def _contraction(field, J, B, radius, input_radius):
    """One region; returns (rate, gain, weights, delta) or None."""
    n = field.nz
    env = _box_env(field, radius, input_radius)
    M = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            lo, hi = _bounds(_eval(J[i, j], env))
            M[i, j] = hi if i == j else max(abs(lo), abs(hi))
    if not np.all(np.isfinite(M)):
        return None
    try:
        d = -np.linalg.solve(M, np.ones(n))
    except np.linalg.LinAlgError:
        return None
    if not np.all(d > 0):
        return None
    d = d / d.max()
    rate = _INF
    for i in range(n):
        md = iv.mpf(0)
        for j in range(n):
            md = md + iv.mpf(M[i, j]) * iv.mpf(d[j])
        ratio = md / iv.mpf(d[i])
        if not _hi(ratio) < 0:
            return None
        rate = min(rate, -_hi(ratio))
    env0 = dict(env)
    for e in field.e:
        env0[e] = iv.mpf(0)
    L = iv.mpf(0)
    for i in range(n):
        row = iv.mpf(0)
        for k in range(field.nx):
            lo, hi = _bounds(_eval(B[i, k], env0))
            row = row + iv.mpf(max(abs(lo), abs(hi)))
        L = iv.mpf(max(_hi(L), _hi(row / iv.mpf(d[i]))))
    Lf = float(_hi(L))
    if not math.isfinite(Lf):
        return None
    gain = float(_hi(iv.mpf(Lf) / iv.mpf(rate)))
    if math.isfinite(radius):
        delta = input_radius if Lf == 0 else min(input_radius,
                                                 float(_lo(iv.mpf(rate) * radius
                                                           / iv.mpf(Lf))))
    else:
        delta = input_radius
    return float(rate), gain, d, delta


def run_region(field, radii=(math.inf, 1.0, 0.1)):
    """Layer 4 on a validated field."""
    start = time.perf_counter()
    if not field.smooth:
        return RegionEvidence(result="inconclusive", kind="proof",
                              summary="The field is not smooth; no Jacobian to bound.",
                              wall_time=time.perf_counter() - start)
    J = field.g.jacobian(field.e)
    B = field.g.jacobian(field.x) if field.nx else sp.zeros(field.nz, 0)
    tried = []
    for radius in radii:
        try:
            found = _contraction(field, J, B, radius, radius)
        except (_Unsupported, ZeroDivisionError, ValueError) as exc:
            return RegionEvidence(
                result="inconclusive", kind="proof",
                wall_time=time.perf_counter() - start,
                summary=f"No interval extension for part of the Jacobian ({exc}).")
        tried.append(radius)
        if found is None:
            continue
        rate, gain, d, delta = found
        elapsed = time.perf_counter() - start
        if not math.isfinite(radius):
            return RegionEvidence(
                result="ISS", kind="proof", wall_time=elapsed, rate=rate, gain=gain,
                weights=d, state_radius=math.inf, input_radius=math.inf,
                summary=(f"Interval arithmetic bounds the Jacobian's matrix measure "
                         f"(weighted max-norm) by -{rate:.4g} on the whole space, so "
                         f"the field is ISS with linear gain {gain:.4g}: "
                         f"|e(t)|_d <= exp(-{rate:.4g} t) |e(0)|_d + {gain:.4g} "
                         "sup|x|."))
        return RegionEvidence(
            result="locally ISS", kind="proof", wall_time=elapsed, rate=rate,
            gain=gain, weights=d, state_radius=float(radius), input_radius=delta,
            summary=(f"Interval arithmetic bounds the Jacobian's matrix measure by "
                     f"-{rate:.4g} on |xi - xi*|_inf <= {radius:g}, |x|_inf <= "
                     f"{radius:g}, so for |e(0)|_d <= {radius:g} and sup|x| <= "
                     f"{delta:.4g} the solution obeys |e(t)|_d <= exp(-{rate:.4g} t)"
                     f" |e(0)|_d + {gain:.4g} sup|x| (locally ISS)."))
    return RegionEvidence(
        result="inconclusive", kind="proof", wall_time=time.perf_counter() - start,
        summary=("No uniform contraction in a weighted max-norm on the regions "
                 f"of radius {', '.join(f'{r:g}' for r in tried)}."))


def region_check(f: Any, xi: Sequence[Any], x: Sequence[Any],
                 a: Sequence[Any] | None = None,
                 a_box: Sequence[tuple[float, float]] | None = None, *,
                 equilibrium: Any = None,
                 radii: Sequence[float] = (math.inf, 1.0, 0.1)) -> RegionEvidence:
    """Layer 4: contraction with an explicit linear gain, by interval arithmetic.

    Parameters
    ----------
    f, xi, x, a, a_box, equilibrium
        As for :func:`hysteresis_ftc.iss.linearization`; ``f`` may contain
        ``sin``, ``cos``, ``tan``, ``exp``, ``log``, ``sqrt``, ``tanh``,
        ``atan``, ``sinh``, ``cosh``, ``asinh``, ``erf``, ``Abs`` and powers.
    radii : sequence of float > 0 (``inf`` allowed), default=(inf, 1.0, 0.1)
        Regions to try, in order: ``|xi_i - xi*_i| <= r`` and ``|x_k| <= r``.
        The first that passes is reported.

    Returns
    -------
    RegionEvidence
        ``"ISS"`` (the whole space) or ``"locally ISS"`` (a region), kind
        ``"proof"`` (interval arithmetic with outward rounding), with the
        rate, the linear gain and the region; else ``"inconclusive"``.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import region_check
    >>> xi, x = sp.symbols("xi x")
    >>> ev = region_check(-2 * xi + sp.sin(xi) + sp.tanh(x), [xi], [x])
    >>> ev.result, ev.kind, round(ev.rate, 6), round(ev.gain, 6)
    ('ISS', 'proof', 1.0, 1.0)
    """
    from ..declare import fail

    if isinstance(radii, (int, float)):
        radii = (radii,)
    if not isinstance(radii, (list, tuple)) or not radii or not all(
            isinstance(r, (int, float)) and not isinstance(r, bool) and r > 0
            for r in radii):
        fail("region_check", "radii", "a non-empty sequence of floats > 0 "
             "(inf allowed)", radii, TypeError if not isinstance(radii, (list, tuple))
             else ValueError)
    return run_region(make_field("region_check", f, xi, x, a, a_box, equilibrium),
                      radii=tuple(float(r) for r in radii))
