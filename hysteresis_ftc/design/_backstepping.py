"""Adaptive backstepping with tuning functions, derived as a straight-line program.

The derivation follows (5)-(13) of the Theory page for any relative degree,
with the standard last step of Krstic, Kanellakopoulos and Kokotovic (1995)
for ``rho >= 3`` (Theory, item 6). Design constants (``c``, ``Gamma``), the
high-gain value ``g = exp(f(t))`` and its rate are left symbolic, so one
derivation serves every tuning.

The design is never held as expression trees. Each quantity of the design
(``z_i``, ``alpha_i``, ``omega_i``, ``tau_i``, the partial derivatives of
``alpha_(i-1)`` that step ``i`` needs, the command and its rate) is a named
symbol of a straight-line :class:`Program`, defined by a small expression
of earlier ones. The partial derivatives are obtained by the chain rule over
that program: one reverse sweep gives every partial derivative of
``alpha_(i-1)`` at once, as new named quantities, and one forward (tangent)
sweep gives the exact command rate ``uc'`` (Theory, item 5). Differentiating
the trees instead makes each step re-expand all earlier ones (the
"explosion of complexity" of backstepping); here the
program grows by a roughly constant factor per step (measured on the
Performance page). The generated loop code, the Python functions and the
Jacobian all come from this program.

A derived design is kept for the life of the process and written to disk
(``designs/`` under :func:`hysteresis_ftc.cache.cache_dir`), named by
:meth:`StrictFeedbackModel.structure_key`, so later processes and the
workers of a parallel study load it instead of deriving it again.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import hashlib
import os
import pickle
import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import sympy as sp

from ..cache import cache_dir
from ..declare import fail
from ._model import require_known_signs, structure_digest

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Iterable, Mapping, Sequence

    from ._model import StrictFeedbackModel

__all__ = ["BacksteppingDesign", "Program", "design_backstepping", "cached_design",
           "source_digest"]

#: Version of the cache files' layout.
FORMAT = 2


def _source_digest():
    """A digest of this module's source: a cached design is only loaded by
    the code that derived it (no stale design after a change of the
    derivation, even without a new version number)."""
    try:
        with open(__file__, "rb") as fh:
            return hashlib.sha256(fh.read()).hexdigest()[:16]
    except OSError:
        return "unknown"


_SOURCE = _source_digest()


class Program:
    """A straight-line program: named assignments, each of earlier names.

    ``let`` appends one assignment (or returns the existing name of an equal
    expression, or the expression itself when it is a number, a symbol or a
    multiple of one), so common subexpressions are shared as the program is
    written. :meth:`gradient` and :meth:`jvp` differentiate by the chain
    rule over the assignments, appending the derivatives as new ones.

    Parameters
    ----------
    independent : iterable of sympy.Symbol
        The variables that may be differentiated with respect to (seeded).
        Any other free symbol (a design constant) is held constant.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.design import Program
    >>> x, y = sp.symbols("x y")
    >>> program = Program([x, y])
    >>> f = program.let(sp.sin(x) * y, "f")
    >>> gradient = program.gradient(f, [x, y])
    >>> program.assignments[0], program.expand(gradient)
    ((_f, y*sin(x)), [y*cos(x), sin(x)])
    """

    assignments: list[tuple[sp.Symbol, sp.Expr]]
    _def: dict[sp.Symbol, sp.Expr]
    _ops: dict[sp.Symbol, tuple[sp.Symbol, ...]]
    _deps: dict[sp.Symbol, frozenset[sp.Symbol]]
    _pos: dict[sp.Symbol, int]
    _memo: dict[sp.Expr, sp.Symbol]
    _partials: dict[tuple[sp.Symbol, sp.Symbol], sp.Expr]
    _raw: dict[sp.Symbol, dict[sp.Symbol, sp.Expr]]
    _names: set[str]

    def __init__(self, independent: Iterable[sp.Symbol]) -> None:
        self.independent = frozenset(independent)
        self.assignments = []
        self._def, self._ops, self._deps, self._pos = {}, {}, {}, {}
        self._memo, self._partials, self._raw, self._names = {}, {}, {}, set()

    def __len__(self):
        return len(self.assignments)

    def _operands(self, expr):
        return tuple(s for s in expr.free_symbols
                     if s in self._def or s in self.independent)

    def deps(self, expr: sp.Expr) -> frozenset[sp.Symbol]:
        """The independent variables ``expr`` depends on."""
        out: set[sp.Symbol] = set()
        for s in expr.free_symbols:
            if s in self._def:
                out |= self._deps[s]
            elif s in self.independent:
                out.add(s)
        return frozenset(out)

    def let(self, expr: sp.Expr | float, name: str | None = None) -> sp.Expr:
        """Name ``expr``: the symbol of a new (or equal earlier) assignment."""
        expr = sp.sympify(expr)
        if _inline(expr):
            return expr
        hit = self._memo.get(expr)
        if hit is not None:
            return hit
        base = f"_{name}" if name else f"_v{len(self.assignments)}"
        label, k = base, 1
        while label in self._names:
            label, k = f"{base}_{k}", k + 1
        sym = sp.Symbol(label, real=True)
        self._names.add(label)
        ops = self._operands(expr)
        deps: set[sp.Symbol] = set()
        for s in ops:
            deps |= self._deps[s] if s in self._def else {s}
        self._pos[sym] = len(self.assignments)
        self.assignments.append((sym, expr))
        self._def[sym], self._ops[sym], self._deps[sym] = expr, ops, frozenset(deps)
        self._memo[expr] = sym
        return sym

    def _partial(self, v, u):
        """``d(definition of v) / du``, named (memoised per pair)."""
        key = (v, u)
        hit = self._partials.get(key)
        if hit is None:
            raw = self._raw.get(v)
            if raw is None:
                raw = self._raw[v] = _local_partials(self._def[v], self._ops[v])
            hit = self._partials[key] = self.let(raw.get(u, sp.Integer(0)))
        return hit

    def _reaches(self, u, wrt):
        return u in wrt or (u in self._def and not self._deps[u].isdisjoint(wrt))

    def gradient(self, expr: sp.Expr | float, wrt: Sequence[sp.Symbol],
                 names: Sequence[str | None] | None = None) -> list[sp.Expr]:
        """Partial derivatives of ``expr`` with respect to ``wrt``: one reverse sweep.

        Each assignment that ``expr`` depends on, from the last back, gets
        its adjoint (the partial derivative of ``expr`` with respect to it)
        as one named sum of its users' adjoints times their local partial
        derivatives.

        Returns
        -------
        list
            One named quantity (or 0) per entry of ``wrt``.
        """
        wrt_set = frozenset(wrt)
        adjoint: dict[sp.Symbol, list[sp.Expr]] = {}
        expr = sp.sympify(expr)
        for u in self._operands(expr):
            if self._reaches(u, wrt_set):
                d = sp.diff(expr, u)
                if d != 0:
                    adjoint.setdefault(u, []).append(d)
        inner = [self._pos[u] for u in adjoint if u in self._pos]
        for k in range(max(inner, default=-1), -1, -1):
            v = self.assignments[k][0]
            terms = adjoint.pop(v, None)
            if terms is None:
                continue
            v_bar = self.let(sp.Add(*terms))
            if v_bar == 0:
                continue
            for u in self._ops[v]:
                if self._reaches(u, wrt_set):
                    adjoint.setdefault(u, []).append(v_bar * self._partial(v, u))
        names = names or [None] * len(wrt)
        return [self.let(sp.Add(*adjoint.get(w, ())), n) for w, n in zip(wrt, names)]

    def needed(self, exprs: Iterable[sp.Expr | float]) -> list[sp.Symbol]:
        """The assignments (symbols, in program order) that ``exprs`` depend on."""
        need = set()
        stack = [s for e in exprs for s in sp.sympify(e).free_symbols if s in self._def]
        while stack:
            s = stack.pop()
            if s not in need:
                need.add(s)
                stack.extend(o for o in self._ops[s] if o in self._def)
        return sorted(need, key=self._pos.__getitem__)

    def jvp(self, exprs: Sequence[sp.Expr | float], seeds: Mapping[sp.Symbol, sp.Expr | float],
            names: Sequence[str | None] | None = None) -> list[sp.Expr]:
        """Directional derivatives of ``exprs``: one forward (tangent) sweep.

        Parameters
        ----------
        exprs : sequence of sympy expressions
        seeds : dict of independent symbol to expression
            The direction: the derivative of each independent variable.

        Returns
        -------
        list
            The named directional derivative of each of ``exprs``.
        """
        tangent = {s: sp.sympify(d) for s, d in seeds.items() if d != 0}
        seeded = frozenset(tangent)
        for v in self.needed(exprs):
            if self._deps[v].isdisjoint(seeded):
                continue
            terms = [self._partial(v, u) * tangent[u] for u in self._ops[v]
                     if u in tangent]
            if terms:
                t_v = self.let(sp.Add(*terms))
                if t_v != 0:
                    tangent[v] = t_v
        out = []
        names = names or [None] * len(exprs)
        for e, n in zip(exprs, names):
            e = sp.sympify(e)
            terms = [sp.diff(e, u) * tangent[u] for u in self._operands(e) if u in tangent]
            out.append(self.let(sp.Add(*terms), n))
        return out

    def lines(self, exprs: Iterable[sp.Expr | float]) -> list[tuple[sp.Symbol, sp.Expr]]:
        """The ``(symbol, expression)`` assignments ``exprs`` need, in order."""
        return [(s, self._def[s]) for s in self.needed(exprs)]

    def expand(self, exprs: Sequence[sp.Expr | float]) -> list[sp.Expr]:
        """``exprs`` as expression trees, every named quantity substituted."""
        tree: dict[sp.Symbol, sp.Expr] = {}
        for s, e in self.lines(exprs):
            tree[s] = e.xreplace(tree)
        return [sp.sympify(e).xreplace(tree) for e in exprs]


def _local_partials(expr, ops):
    """``{u: d expr / du}`` for the operands ``ops`` of one assignment.

    A sum is differentiated term by term, each term only with respect to
    the operands it contains, and a product of factors with respect to a
    factor that is the operand itself is the product of the others: the
    shapes the design's assignments have, without sympy visiting every
    term once per operand.
    """
    if not expr.is_Add:
        return {u: _diff_term(expr, u) for u in ops}
    wanted, terms = set(ops), {}
    for term in expr.args:
        for u in term.free_symbols & wanted:
            terms.setdefault(u, []).append(term)
    return {u: sp.Add(*[_diff_term(term, u) for term in ts]) for u, ts in terms.items()}


def _diff_term(term, u):
    if term.is_Mul:
        args = term.args
        hits = [k for k, a in enumerate(args) if a.has(u)]
        if len(hits) == 1 and args[hits[0]] == u:
            return sp.Mul(*args[:hits[0]], *args[hits[0] + 1:])
    elif term == u:
        return sp.Integer(1)
    # a discontinuous robust term (sign) differentiates to zero where it has
    # a derivative; its impulse at the switch is no value to compute
    return sp.diff(term, u).replace(sp.DiracDelta, lambda *args: sp.Integer(0))


def _inline(expr):
    """A number, a symbol, or a number times a symbol: not worth a name."""
    if expr.is_Atom:
        return True
    return (expr.is_Mul and len(expr.args) == 2 and expr.args[0].is_Number
            and expr.args[1].is_Atom)


@dataclass(frozen=True)
class _Derivation:
    """What a derivation produces: model-independent, picklable.

    ``states`` are the controller's own states (the filters of the filtered
    designs), independent variables of the program like ``x``; their names
    in the block are ``state_labels``.
    """

    yr: tuple
    a_hat: tuple
    k_hat: tuple
    c: tuple
    Gamma: tuple
    g: sp.Symbol
    g_dot: sp.Symbol
    x_dot: tuple
    xi_dot: tuple
    a_hat_dot: tuple
    k_hat_dot: tuple
    assignments: tuple
    named: dict
    extra: tuple = ()
    states: tuple = ()
    state_labels: tuple = ()


#: The variants of the last step (8): what dominates the disturbance, the
#: modelling error and the hysteresis.
VARIANTS = ("paper", "sign", "saturation")


def _robust_symbols():
    """``K_0``, the hysteresis bound ``H`` and the boundary layer ``epsilon``."""
    return sp.symbols("K_0 H_bound epsilon_layer", positive=True)


@dataclass(frozen=True)
class _Symbols:
    """The symbols every derivation of a model uses besides the model's own."""

    yr: tuple
    a_hat: tuple
    k_hat: tuple
    c: tuple
    Gamma: sp.Matrix
    g: sp.Symbol
    g_dot: sp.Symbol
    x_dot: tuple
    xi_dot: tuple
    a_hat_dot: tuple
    k_hat_dot: tuple


def _symbols(model, own=()):
    """The design's symbols for ``model``; ``own`` are a design's further ones
    (filter constants, filter states, funnel parameters).

    Raises
    ------
    ValueError
        When a symbol of the model clashes with one of the design's, or
        starts with ``_`` (the names of the program's quantities).
    """
    rho, q, mm, nz = model.rho, model.q, model.m, model.nz
    S = _Symbols(
        yr=sp.symbols(f"y_r0:{rho + 2}"), a_hat=sp.symbols(f"a_hat1:{q + 1}"),
        k_hat=sp.symbols(f"k_hat1:{mm + 2}"), c=sp.symbols(f"c1:{rho + 1}", positive=True),
        Gamma=sp.Matrix(q, q, lambda i, j: sp.Symbol(f"Gamma_{i + 1}{j + 1}")),
        g=sp.Symbol("g"), g_dot=sp.Symbol("g_dot"), x_dot=sp.symbols(f"x_dot1:{rho + 1}"),
        xi_dot=tuple(sp.symbols(f"xi_dot1:{nz + 1}")) if nz else (),
        a_hat_dot=sp.symbols(f"a_hat_dot1:{q + 1}"),
        k_hat_dot=sp.symbols(f"k_hat_dot1:{mm + 2}"))
    names = {s.name for s in (*S.yr, *S.a_hat, *S.k_hat, *S.c, *S.Gamma, S.g, S.g_dot,
                              *S.x_dot, *S.xi_dot, *S.a_hat_dot, *S.k_hat_dot,
                              *_robust_symbols(), *own)}
    clash = sorted(s.name for s in (*model.x, *model.xi, model.t)
                   if s.name in names or s.name.startswith("_"))
    if clash:
        raise ValueError(
            f"The symbols of model {model.name!r} must differ from the design's "
            f"own ({', '.join(sorted(names)[:6])}, ...) and not start with '_', "
            f"which names its intermediate quantities. Got {clash} instead.")
    return S


def _program(model, S, states=()):
    """An empty :class:`Program` of the design, and its named regressors.

    Returns ``(P, phi, beta)``: ``phi[i][j]`` is entry ``j`` of ``phi_(i+1)``.
    """
    P = Program([*model.x, *model.xi, model.t, *S.yr, *S.a_hat, *S.k_hat, S.g, *S.x_dot,
                 *S.xi_dot, *S.a_hat_dot, *S.k_hat_dot, *states])
    phi = [[P.let(model.phi[i, j], f"phi{i + 1}_{j + 1}") for j in range(model.q)]
           for i in range(model.rho)]
    beta = [P.let(b, f"beta{j + 1}") for j, b in enumerate(model.beta)]
    return P, phi, beta


def _dot(u, v):
    return sum((ui * vi for ui, vi in zip(u, v)), sp.Integer(0))


def _gamma_times(P, S, v):
    """``Gamma v``, each entry named."""
    q = len(v)
    return [P.let(sum((S.Gamma[r, s] * v[s] for s in range(q)), sp.Integer(0)))
            for r in range(q)]


def _last_step(P, model, S, alpha, beta, z_rho, variant="paper", reference=0):
    """The last stabilising function (8) from its step's terms ``alpha``.

    Adds ``-phi_0``, ``reference`` (the paper's ``y_r^(rho)``; the filtered
    designs have none) and the term against the disturbance, the modelling
    error and the hysteresis: ``-g (1 + delta^2 + sum_j beta_j^2) z_rho`` for
    the paper's variant, ``-K sign(z_rho)`` (or ``-K sat(z_rho / epsilon)``)
    with ``K = K_0 + delta + H sum_j |beta_j|`` for the robust ones.
    """
    K0, H, eps = _robust_symbols()
    delta = P.let(model.delta, "delta")
    if variant == "paper":
        beta_sq = P.let(sum((b**2 for b in beta), sp.Integer(0)), "beta_sq")
        robust = S.g * (1 + delta**2 + beta_sq) * z_rho
    else:
        bound = P.let(K0 + delta + H * sum((sp.Abs(b, evaluate=False) for b in beta),
                                           sp.Integer(0)), "K_robust")
        switch = (sp.sign(z_rho) if variant == "sign" else
                  sp.Piecewise((z_rho / eps, sp.Abs(z_rho) <= eps), (sp.sign(z_rho), True)))
        robust = bound * P.let(switch, "switch")
    return alpha - P.let(model.phi0, "phi0") + reference - robust


def _extra_of(variant):
    """The robust variants' parameters, after ``c`` and ``Gamma``."""
    K0, H, eps = _robust_symbols()
    return {"paper": (), "sign": (K0, H), "saturation": (K0, H, eps)}[variant]


@dataclass(frozen=True)
class _FirstStep:
    """The first step of a tuning-function design, when it is not (5)-(6)'s.

    ``z1`` is the first error coordinate, ``w1`` its regressor (the
    coefficient of ``a`` in ``z1'``, over the coefficient of ``x_2``),
    ``alpha1`` the first stabilising function and ``coupling`` the
    coefficient of ``z_1 z_2`` in ``V_1'``, which step 2 cancels with
    ``-coupling z_1``; ``depends_on_t`` says that ``alpha_1`` depends on
    the time itself, whose partial derivative the later steps then add.
    """

    z1: sp.Expr
    w1: tuple
    alpha1: sp.Expr
    coupling: sp.Expr
    depends_on_t: bool = False


def _tuning_steps(P, model, S, phi, beta, *, variant="paper", mode="reverse", first=None):
    """Steps 1 .. rho of the tuning-function design, (5)-(9), in ``P``.

    ``first`` replaces step 1 (the prescribed-performance design's
    transformed error). Returns ``(z, alpha, w, tau, d_a)``: the error
    coordinates, the stabilising functions (``alpha[-1]`` is (8)), the
    regressors ``omega_i``, the tuning functions ``tau_i`` and the partial
    derivatives of ``alpha_1 .. alpha_(rho-1)`` with respect to ``a_hat``.
    """
    rho, q = model.rho, model.q
    x, t, yr, a_hat = model.x, model.t, S.yr, S.a_hat
    timed = first is not None and first.depends_on_t
    z, alpha, w, tau, d_a = [], [], [], [], []
    for i in range(rho):  # step i + 1 of the design
        if i == 0:
            if first is None:
                z_i, w_i = P.let(x[0] - yr[0], "z1"), phi[0]
                alpha_i = -S.c[0] * z_i - _dot(w_i, a_hat)
            else:
                z_i, w_i, alpha_i = first.z1, list(first.w1), first.alpha1
            tau_i = [P.let(w_i[j] * z_i, f"tau1_{j + 1}") for j in range(q)]
        else:
            prev = alpha[i - 1]
            wrt = [*x[:i], *yr[:i], *a_hat] + ([t] if timed else [])
            names = ([f"dalpha{i}_dx{k + 1}" for k in range(i)]
                     + [f"dalpha{i}_dyr{k}" for k in range(i)]
                     + [f"dalpha{i}_da{j + 1}" for j in range(q)]
                     + ([f"dalpha{i}_dt"] if timed else []))
            if mode == "reverse":
                grad = P.gradient(prev, wrt, names)
            else:
                grad = [P.jvp([prev], {s: 1}, [n])[0] for s, n in zip(wrt, names)]
            dx, dyr, da = grad[:i], grad[i:2 * i], grad[2 * i:2 * i + q]
            d_a.append(da)
            z_i = P.let(x[i] - yr[i] - prev, f"z{i + 1}")
            w_i = [P.let(phi[i][j] - _dot(dx, [phi[k][j] for k in range(i)]),
                         f"omega{i + 1}_{j + 1}") for j in range(q)]
            tau_i = [P.let(tau[i - 1][j] + w_i[j] * z_i, f"tau{i + 1}_{j + 1}")
                     for j in range(q)]
            gw = _gamma_times(P, S, w_i)
            coupling = first.coupling if (first is not None and i == 1) else 1
            alpha_i = (-coupling * z[i - 1] - S.c[i] * z_i - _dot(w_i, a_hat)
                       + _dot(dx, x[1:i + 1]) + _dot(dyr, yr[1:i + 1])
                       + _dot(da, _gamma_times(P, S, tau_i))
                       + sum((z[k] * _dot(d_a[k - 1], gw) for k in range(1, i)),
                             sp.Integer(0))
                       + (grad[-1] if timed else 0))
        if i == rho - 1:
            alpha_i = _last_step(P, model, S, alpha_i, beta, z_i, variant, yr[rho])
        z.append(z_i)
        w.append(w_i)
        tau.append(tau_i)
        alpha.append(P.let(alpha_i, f"alpha{i + 1}"))
    return z, alpha, w, tau, d_a


def _signed_command(P, model, S, alpha_rho, beta):
    """(10)-(11): ``omega = [alpha_rho, beta_1 .. beta_m]`` and
    ``uc_j = sign(b_j) / beta_j k_hat^T omega``."""
    omega = [alpha_rho, *beta]
    k_omega = P.let(_dot(S.k_hat, omega), "k_omega")
    uc = [P.let(model.b_sign[j] * k_omega / beta[j], f"uc{j + 1}") for j in range(model.m)]
    return omega, uc


def _command_rate(P, model, S, uc, state_rates=None):
    """The exact ``uc'`` along the loop (Theory, item 5): one forward sweep.

    ``state_rates`` maps the controller's own states to their derivatives.
    """
    seeds = dict(zip(model.x, S.x_dot))
    seeds.update(zip(model.xi, S.xi_dot))
    seeds.update(zip(S.a_hat, S.a_hat_dot))
    seeds.update(zip(S.k_hat, S.k_hat_dot))
    seeds.update({S.yr[k]: S.yr[k + 1] for k in range(model.rho + 1)})
    seeds.update({S.g: S.g_dot, model.t: sp.Integer(1)})
    seeds.update(state_rates or {})
    return P.jvp(uc, seeds, [f"uc_dot{j + 1}" for j in range(model.m)])


def _derivation(S, P, named, extra=(), states=(), state_labels=()):
    """The :class:`_Derivation` of a finished program."""
    return _Derivation(yr=S.yr, a_hat=S.a_hat, k_hat=S.k_hat, c=S.c, Gamma=tuple(S.Gamma),
                       g=S.g, g_dot=S.g_dot, x_dot=S.x_dot, xi_dot=S.xi_dot,
                       a_hat_dot=S.a_hat_dot, k_hat_dot=S.k_hat_dot,
                       assignments=tuple(P.assignments), named=named, extra=tuple(extra),
                       states=tuple(states), state_labels=tuple(state_labels))


def _derive(model, mode="reverse", variant="paper"):
    """The tuning-function design (5)-(13) of ``model`` as a program.

    ``mode="forward"`` obtains the partial derivatives of ``alpha_(i-1)`` by
    one tangent sweep per variable instead of one reverse sweep (kept for
    the measurement on the Performance page; the programs are equal in
    value, the reverse one is smaller).

    ``variant`` is the last step's term against the disturbance, the
    modelling error and the hysteresis: ``"paper"``, the three high-gain
    terms ``-g (1 + delta^2 + sum beta_j^2) z_rho`` of (8); ``"sign"``, the
    robust term ``-K sign(z_rho)`` of the designs the paper contrasts itself
    with, ``K = K_0 + delta + H sum |beta_j|`` built from the known bounds;
    ``"saturation"``, the same with the boundary layer ``sat(z_rho /
    epsilon)``. The symbols ``K_0``, ``H``, ``epsilon`` are the extra
    parameters of the robust variants.
    """
    if variant not in VARIANTS:
        fail("design_backstepping", "variant", f"one of {list(VARIANTS)}", variant)
    S = _symbols(model)
    P, phi, beta = _program(model, S)
    z, alpha, w, tau, d_a = _tuning_steps(P, model, S, phi, beta, variant=variant,
                                          mode=mode)
    omega, uc = _signed_command(P, model, S, alpha[-1], beta)
    uc_dot = _command_rate(P, model, S, uc)
    named = dict(z=z, alpha=alpha, w=w, tau=tau, omega=omega, uc=uc, uc_dot=uc_dot,
                 dalpha_da=d_a)
    return _derivation(S, P, named, _extra_of(variant))


def _restore(model, derivation):
    """The :class:`Program` of a (loaded) derivation of ``model``."""
    d = derivation
    P = Program([*model.x, *model.xi, model.t, *d.yr, *d.a_hat, *d.k_hat, d.g, *d.x_dot,
                 *d.xi_dot, *d.a_hat_dot, *d.k_hat_dot, *d.states])
    for s, e in d.assignments:
        P._pos[s] = len(P.assignments)
        P.assignments.append((s, e))
        ops = P._operands(e)
        deps = set()
        for o in ops:
            deps |= P._deps[o] if o in P._def else {o}
        P._def[s], P._ops[s], P._deps[s] = e, ops, frozenset(deps)
        P._memo[e] = s
        P._names.add(s.name)
    return P


@dataclass(frozen=True, eq=False)
class BacksteppingDesign:
    """Result of a design for one :class:`~hysteresis_ftc.StrictFeedbackModel`.

    The design is a straight-line ``program``; the attributes ``z``,
    ``alpha``, ``w``, ``tau``, ``omega``, ``uc`` and ``uc_dot`` give its
    quantities as expression trees, expanded on first access (their size
    grows steeply with ``rho`` for the tuning-function designs: use them
    to read the design at low ``rho``, and ``named`` with
    ``program`` otherwise). The paper's design
    (:func:`~hysteresis_ftc.design_backstepping`) and the designs of the field beside it
    (:func:`~hysteresis_ftc.design.design_dynamic_surface`,
    :func:`~hysteresis_ftc.design.design_command_filtered`,
    :func:`~hysteresis_ftc.design.design_prescribed_performance`,
    :func:`~hysteresis_ftc.design.design_nussbaum`) are all of this class;
    the filtered ones have states of their own (``states``).

    Attributes
    ----------
    model : StrictFeedbackModel
    yr : tuple of sympy.Symbol
        ``y_r, y_r', ..., y_r^(rho+1)``.
    a_hat, k_hat : tuple of sympy.Symbol
        Estimates ``a_hat`` (q) and ``k_hat`` (m + 1) of (11)-(13).
    c : tuple of sympy.Symbol
        Design gains ``c_1 .. c_rho``.
    Gamma : sympy.Matrix
        Symbolic adaptation gain (q x q) used by the tuning functions.
    g, g_dot : sympy.Symbol
        The high-gain value ``exp(f(t))`` of (8) and its time derivative.
    x_dot, xi_dot, a_hat_dot, k_hat_dot : tuple of sympy.Symbol
        Rate symbols of the command rate ``uc_dot``.
    program : Program
        The assignments, each a named quantity (``_z2``, ``_alpha3``,
        ``_dalpha2_dx1``, ``_omega3_1``, ``_tau3_1``, ``_uc1``, ...) or a
        nameless intermediate (``_v17``) defined by earlier ones.
    named : dict
        The design's quantities in terms of the program: ``"z"``,
        ``"alpha"``, ``"omega"`` (10), ``"uc"``, ``"uc_dot"`` (lists),
        ``"w"``, ``"tau"`` (lists of q-lists: ``omega_i``, ``tau_i``),
        ``"dalpha_da"`` (the partials of ``alpha_1 .. alpha_(rho-1)`` with
        respect to ``a_hat``), and for a design with states ``"state_dot"``
        (their derivatives) and ``"start"`` (the initial value of each state,
        in terms of the inputs and the states before it).
    key : str
        :meth:`StrictFeedbackModel.structure_key` of the model (with the
        variant, when it is not the paper's, and the family, when the
        design is not the paper's).
    origin : {"derived", "disk"}
        Whether this process derived the program or loaded it from disk.
    variant : str
        The last step's term (see :data:`~hysteresis_ftc.design.VARIANTS`).
    extra : tuple of sympy.Symbol
        Parameters beyond ``c`` and ``Gamma``: the robust variants' ``K_0``,
        ``H``, ``epsilon``, a filtered design's filter constants, the
        prescribed performance's funnel; after ``c`` and ``Gamma`` in
        :attr:`controller_args`.
    family : str
        ``"backstepping"`` (the paper's tuning functions), or the design's
        family: ``"dynamic_surface"``, ``"command_filtered"``,
        ``"prescribed_performance"``, ``"nussbaum"``.
    states : tuple of sympy.Symbol
        The controller's own states (filters), first in
        :attr:`controller_args`; empty for a static controller.
    state_labels : tuple of str
        Their signal names in the controller block.

    Examples
    --------
    >>> from hysteresis_ftc import BacksteppingDesign, design_backstepping
    >>> from hysteresis_ftc.systems import paper
    >>> design = design_backstepping(paper.model())
    >>> isinstance(design, BacksteppingDesign), design.c, design.a_hat
    (True, (c1, c2), (a_hat1,))
    >>> design.z
    [x1 - y_r0, a_hat1*(x1**2 + 1) + c1*(x1 - y_r0) + x2 - y_r1]
    """

    model: StrictFeedbackModel
    yr: tuple
    a_hat: tuple
    k_hat: tuple
    c: tuple
    Gamma: sp.Matrix
    g: sp.Symbol
    g_dot: sp.Symbol
    x_dot: tuple
    xi_dot: tuple
    a_hat_dot: tuple
    k_hat_dot: tuple
    program: Program
    named: dict
    key: str = ""
    origin: str = "derived"
    variant: str = "paper"
    extra: tuple = ()
    family: str = "backstepping"
    states: tuple = ()
    state_labels: tuple = ()

    def _tree(self, exprs):
        return self.program.expand(exprs)

    @functools.cached_property
    def z(self):
        """Error coordinates (5), as expression trees."""
        return self._tree(self.named["z"])

    @functools.cached_property
    def alpha(self):
        """Stabilising functions (6) and (8); ``alpha[-1]`` is ``alpha_rho``."""
        return self._tree(self.named["alpha"])

    @functools.cached_property
    def w(self):
        """Regressors ``omega_i`` of (6) and (9), as q x 1 matrices."""
        return [sp.Matrix(self._tree(v)) for v in self.named["w"]]

    @functools.cached_property
    def tau(self):
        """Tuning functions ``tau_i``; ``tau[-1]`` drives (12)."""
        return [sp.Matrix(self._tree(v)) for v in self.named["tau"]]

    @functools.cached_property
    def omega(self):
        """``[alpha_rho, beta_1, ..., beta_m]`` of (10)."""
        return sp.Matrix(self._tree(self.named["omega"]))

    @functools.cached_property
    def uc(self):
        """The control law (11)."""
        return self._tree(self.named["uc"])

    @functools.cached_property
    def uc_dot(self):
        """The exact time derivative of (11) along the loop, in the rate symbols."""
        return self._tree(self.named["uc_dot"])

    @property
    def controller_args(self) -> list[sp.Symbol]:
        """Flat argument list of the compiled functions.

        ``states``, ``input_symbols`` (in the controller block's input
        order), then ``t, g, g_dot``, then ``c``, ``Gamma`` (row-major) and
        ``extra``.
        """
        return (list(self.states) + self.input_symbols + [self.model.t, self.g, self.g_dot]
                + list(self.c) + list(self.Gamma) + list(self.extra))

    @functools.cached_property
    def output_names(self):
        """``uc, uc_dot, z, alpha_rho, tau_rho, omega`` in terms of the program,
        then the design's own outputs (``named["outputs"]``, the funnel of the
        prescribed-performance design), which must not depend on the rates."""
        n = self.named
        return [*n["uc"], *n["uc_dot"], *n["z"], n["alpha"][-1], *n["tau"][-1],
                *n["omega"], *n.get("outputs", {}).values()]

    @functools.cached_property
    def state_rate_names(self):
        """The derivatives of ``states``, in terms of the program."""
        return list(self.named.get("state_dot", ()))

    @functools.cached_property
    def controller_outputs(self):
        """Expressions ``uc, uc_dot, z, alpha_rho, tau_rho, omega``, flat (trees)."""
        return self._tree(self.output_names)

    @functools.cached_property
    def command_names(self):
        """The outputs that do not depend on the rates (all but ``uc_dot``)."""
        m = self.model.m
        return self.output_names[:m] + self.output_names[2 * m:]

    @functools.cached_property
    def command_outputs(self):
        """:attr:`command_names` as expression trees."""
        return self._tree(self.command_names)

    def _function(self, exprs, vectorized=False):
        lines = self.program.lines(exprs)
        return sp.lambdify(self.controller_args, list(exprs),
                           modules="numpy" if vectorized else "math",
                           cse=lambda _: (lines, list(exprs)))

    @functools.cached_property
    def command_function(self):
        """Python function of :attr:`controller_args` returning :attr:`command_names`."""
        return self._function(self.command_names)

    @functools.cached_property
    def rate_function(self):
        """Python function of :attr:`controller_args` returning ``uc_dot``."""
        return self._function(self.named["uc_dot"])

    @functools.cached_property
    def update_function(self):
        """Python function of :attr:`controller_args` returning the states' rates
        (``None`` without states)."""
        return self._function(self.state_rate_names) if self.states else None

    @functools.cached_property
    def start_functions(self):
        """One Python function of :attr:`controller_args` per state: its initial
        value, from the inputs and the states before it (see :meth:`initial_states`)."""
        return [self._function([e]) for e in self.named.get("start", ())]

    def initial_states(self, args: Sequence[float]) -> list[float]:
        """The states' initial values at the point ``args`` of :attr:`controller_args`.

        The entries of ``args`` for the states are ignored: each state is set
        in turn from its ``"start"`` expression, which reads only the states
        before it (a filter starts at the virtual control it filters).

        Returns
        -------
        list of float
        """
        args = list(args)
        out = []
        for k, fn in enumerate(self.start_functions):
            value = float(fn(*args)[0])
            args[k] = value
            out.append(value)
        return out

    @functools.cached_property
    def vectorized_functions(self):
        """numpy variants of (:attr:`command_function`, :attr:`rate_function`)."""
        return (self._function(self.command_names, True),
                self._function(self.named["uc_dot"], True))

    @functools.cached_property
    def input_symbols(self):
        """The symbols of :attr:`controller_args` fed by the block's inputs."""
        m = self.model
        return (list(m.x) + list(m.xi) + list(self.a_hat) + list(self.k_hat)
                + list(self.yr) + list(self.x_dot) + list(self.xi_dot)
                + list(self.a_hat_dot) + list(self.k_hat_dot))

    @functools.cached_property
    def jacobian_names(self):
        """The Jacobian of the outputs and state rates w.r.t. the states and inputs.

        Rows: ``output_names``, then ``state_rate_names``; columns:
        ``states``, then ``input_symbols``. Row-major, in terms of the
        program: one reverse sweep per row (there are fewer rows than
        columns), appended to ``program``.
        """
        wrt = list(self.states) + self.input_symbols
        with _LOCK:  # the program is shared by the designs of one structure
            rows = [self.program.gradient(o, wrt)
                    for o in self.output_names + self.state_rate_names]
        return [e for row in rows for e in row]

    @functools.cached_property
    def jacobian_function(self):
        """Python function of the Jacobian (flat row-major list), see :attr:`jacobian_names`."""
        return self._function(self.jacobian_names)


# --------------------------------------------------------------------------
# caches: in this process, and on disk across processes

_BY_KEY: dict[Any, Any] = {}
_LOCK = threading.Lock()


def design_dir():
    """Directory of the cached designs: ``designs/v<FORMAT>`` under the loop cache."""
    return cache_dir() / "designs" / f"v{FORMAT}"


def _disk_path(key):
    return design_dir() / f"{key}.pickle"


def _load(key, text, code=None):
    """The derivation stored under ``key``, if it was made from ``text`` by ``code``."""
    code = _SOURCE if code is None else code
    try:
        path = _disk_path(key)
        with open(path, "rb") as fh:
            stored = pickle.load(fh)
    except Exception:  # absent, unreadable, truncated, or from another version
        return None
    if (not isinstance(stored, dict) or stored.get("format") != FORMAT
            or stored.get("code") != code or stored.get("sympy") != sp.__version__
            or stored.get("model") != text
            or not isinstance(stored.get("derivation"), _Derivation)):
        return None
    return stored["derivation"]


def _store(key, text, derivation, code=None):
    """Write the derivation atomically; a failure to write is not an error."""
    code = _SOURCE if code is None else code
    tmp = None
    try:
        path = _disk_path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as fh:
            pickle.dump({"format": FORMAT, "code": code, "sympy": sp.__version__,
                         "model": text, "derivation": derivation}, fh,
                        protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except Exception:  # a read-only or full disk: the design still works
        if tmp is not None:
            with contextlib.suppress(OSError):
                tmp.unlink()


def source_digest(path):
    """A digest of the source file ``path`` and of this module's: a cached
    design of a family defined in another module is only loaded by the code
    that derived it."""
    try:
        with open(path, "rb") as fh:
            own = hashlib.sha256(fh.read()).hexdigest()[:16]
    except OSError:
        own = "unknown"
    return f"{_SOURCE}-{own}"


def cached_design(model, *, family, derive, cache=True, variant="paper", code=None):
    """The design of ``model`` by ``derive(model)``, derived once per structure.

    The cache of :func:`design_backstepping`, for any family of designs:
    kept for the life of the process and on disk (``designs/`` under
    :func:`hysteresis_ftc.cache.cache_dir`), named by the model's
    :meth:`~StrictFeedbackModel.structure_key`, the variant and the family.

    Parameters
    ----------
    model : StrictFeedbackModel
    family : str
        The design's family (``"backstepping"`` for the paper's).
    derive : callable
        ``derive(model) -> _Derivation``.
    cache : bool, default=True
        Read and write the disk cache.
    variant : str, default="paper"
    code : str, optional
        The digest of the code that derives (:func:`source_digest`); a
        stored design made by other code is derived again.

    Returns
    -------
    BacksteppingDesign
    """
    text = model.structure_text()
    key = (structure_digest(text) + ("" if variant == "paper" else f"-{variant}")
           + ("" if family == "backstepping" else f"-{family}"))
    with _LOCK:
        entry = _BY_KEY.get(key)
        if entry is None or entry["text"] != text:
            derivation = _load(key, text, code) if cache else None
            origin = "disk" if derivation is not None else "derived"
            if derivation is None:
                derivation = derive(model)
            entry = _BY_KEY[key] = dict(
                text=text, derivation=derivation, stored=origin == "disk",
                program=_restore(model, derivation), origin=origin,
                designs=collections.OrderedDict())
        if cache and not entry["stored"]:
            _store(key, text, entry["derivation"], code)
            entry["stored"] = True
        designs, d = entry["designs"], entry["derivation"]
        design = designs.get(id(model))
        if design is None or design.model is not model:
            while len(designs) >= 16:
                designs.popitem(last=False)
            design = designs[id(model)] = BacksteppingDesign(
                model=model, yr=d.yr, a_hat=d.a_hat, k_hat=d.k_hat, c=d.c,
                Gamma=sp.Matrix(model.q, model.q, list(d.Gamma)), g=d.g,
                g_dot=d.g_dot, x_dot=d.x_dot, xi_dot=d.xi_dot, a_hat_dot=d.a_hat_dot,
                k_hat_dot=d.k_hat_dot, program=entry["program"], named=d.named,
                key=key, origin=entry["origin"], variant=variant, extra=d.extra,
                family=family, states=d.states, state_labels=d.state_labels)
    return design


def design_backstepping(model: StrictFeedbackModel, *, cache: bool = True,
                        variant: str = "paper") -> BacksteppingDesign:
    """Derive the tuning-function design (5)-(13) for ``model``.

    Parameters
    ----------
    model : StrictFeedbackModel
        A model with known control directions (``b_sign``; a model declared
        with ``b_sign=None`` is refused, see
        :func:`~hysteresis_ftc.design.design_nussbaum`).
    variant : {"paper", "sign", "saturation"}, default="paper"
        The last step's term against the disturbance, the modelling error
        and the hysteresis: the paper's three high-gain terms (8), or the
        robust term ``-K sign(z_rho)`` (with a boundary layer for
        ``"saturation"``) of the baseline
        :func:`~hysteresis_ftc.blocks.sign_robust_controller`.
    cache : bool, default=True
        Load the design from the disk cache when a model of the same
        structure (:meth:`StrictFeedbackModel.structure_key`) was derived
        before, by this or any other process, and store it there after
        deriving it. Within a process a design is derived at most once per
        structure either way.

    Returns
    -------
    BacksteppingDesign

    Examples
    --------
    The design of the paper's Section 5 plant; its named quantities are
    the paper's symbols:

    >>> import hysteresis_ftc as hf
    >>> from hysteresis_ftc.systems import paper
    >>> design = hf.design_backstepping(paper.model())
    >>> sorted(design.named)[:5]
    ['alpha', 'dalpha_da', 'omega', 'tau', 'uc']
    """
    if variant not in VARIANTS:
        fail("design_backstepping", "variant", f"one of {list(VARIANTS)}", variant)
    require_known_signs("design_backstepping", model)
    return cached_design(model, family="backstepping",
                         derive=lambda md: _derive(md, variant=variant), cache=cache,
                         variant=variant)
