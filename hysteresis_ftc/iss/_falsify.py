"""Layer 5: falsification by simulation.

A field that is ISS keeps every solution bounded by ``beta(|xi0|, t) +
gamma(sup |x|)``. This layer looks for the opposite: a bounded input and an
initial state from which the solution escapes (reaches ``escape_radius``)
within the horizon. Inputs tried, with ``|x|_inf <= input_bound``:

* ``x = 0`` (tests the unforced equilibrium);
* constants at the vertices of the input box;
* ``x_k(t) = input_bound * sin(t + 2 pi k / nx)``;
* the pointwise adversary ``x(t) = argmax_v (xi - xi*) . f(xi, v, a)`` over
  the vertices ``v`` of the input box (bang-bang, pushing ``|xi - xi*|`` up
  as fast as a bounded input can).

Initial states: the equilibrium, the points ``+-state_radius`` along each
axis and the vertices of the state box, and random points on spheres of
radius ``state_radius`` and half of it. Parameters: the vertices and the
centre of the box. An escape is rerun at a much tighter tolerance and
reported as reproduced when the escape time agrees to 1 %.

Everything here is evidence: a simulated escape is not a proof of finite
escape (though an escape reproduced at two tolerances is hard to argue
with), and the absence of one proves nothing. Without an escape, the
largest ``|xi - xi*| / input_bound`` over the second half of the runs that
start at the equilibrium is reported as an estimate of the asymptotic gain.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from ..declare import check_int, check_real
from ._field import make_field
from ._report import Counterexample, FalsificationEvidence

__all__ = ["falsify"]

_MAX_VERTICES = 16


def _vertices(n, bound, rng):
    if n == 0:
        return [np.zeros(0)]
    if 2 ** n <= _MAX_VERTICES:
        return [bound * np.array(s) for s in itertools.product((-1.0, 1.0), repeat=n)]
    return [bound * rng.choice((-1.0, 1.0), size=n) for _ in range(_MAX_VERTICES)]


def _inputs(field, bound, fun_point, rng):
    """(description, x(t, e, a)) pairs, the most aggressive first."""
    nx = field.nx
    verts = _vertices(nx, bound, rng)
    out = []
    if nx:
        def adversary(t, e, a, verts=verts):
            best, best_val = verts[0], -np.inf
            for v in verts:
                val = float(np.dot(e, fun_point(e, v, a)))
                if val > best_val:
                    best, best_val = v, val
            return best
        out.append(("x(t) = argmax of (xi - xi*) . f(xi, v, a) over the "
                    "input-box vertices v (pointwise adversary)", adversary))
        for v in verts:
            out.append((f"x = {np.round(v, 6).tolist()} (constant)",
                        lambda t, e, a, v=v: v))
        phases = 2 * np.pi * np.arange(nx) / max(nx, 1)
        out.append((f"x_k(t) = {bound:g} sin(t + 2 pi k / {nx}) (sinusoid)",
                    lambda t, e, a: bound * np.sin(t + phases)))
    out.append(("x = 0", lambda t, e, a: np.zeros(nx)))
    return out


def _initial_states(nz, radius, n_random, rng):
    states = []
    for i in range(nz):
        for s in (1.0, -1.0):
            v = np.zeros(nz)
            v[i] = s * radius
            states.append(v)
    if nz > 1:
        states += [radius * np.array(s) for s in
                   itertools.product((-1.0, 1.0), repeat=nz)][:_MAX_VERTICES]
    for k in range(n_random):
        d = rng.normal(size=nz)
        d /= np.linalg.norm(d)
        states.append(d * radius * (1.0 if k % 2 == 0 else 0.5))
    return states


def _simulate(rhs, e0, t_final, escape_radius, rtol, atol):
    def escape(t, e):
        return float(np.dot(e, e)) - escape_radius ** 2
    escape.terminal = True
    escape.direction = 1
    with np.errstate(all="ignore"):
        sol = solve_ivp(rhs, (0.0, t_final), e0, method="RK45", rtol=rtol,
                        atol=atol, events=escape, dense_output=False)
    return sol


def run_falsify(field, *, input_bound=1.0, state_radius=2.0, t_final=20.0,
                escape_radius=1e6, n_random=6, max_runs=80, seed=0):
    """Layer 5 on a validated field."""
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    nz, nx = field.nz, field.nx
    args = list(field.e) + list(field.x) + list(field.active)
    g = field.g.subs(field.fixed)
    compiled = sp.lambdify(args, list(g), modules="numpy")

    def fun_point(e, x, a):
        return np.asarray(compiled(*e, *x, *a), dtype=float).reshape(nz)

    if field.active:
        params = [[v[s] for s in field.active] for v in field.vertices()]
        params.append([field.center()[s] for s in field.active])
    else:
        params = [[]]
    params = [np.array([float(p) for p in pt]) for pt in params]
    inputs = _inputs(field, input_bound, fun_point, rng)
    states = _initial_states(nz, state_radius, n_random, rng)
    zero = np.zeros(nz)

    runs, gain, max_norm = 0, 0.0, 0.0
    escaped = None
    # Most aggressive first: the adversary from every state at every
    # parameter; then the runs from the equilibrium (for the gain); then
    # the other inputs.
    first, rest = inputs[:1], inputs[1:]
    plan = [(p, d, i, e0) for d, i in first for e0 in states for p in params]
    plan += [(p, d, i, zero) for d, i in inputs if d != "x = 0" for p in params]
    plan += [(p, d, i, e0) for d, i in rest for e0 in states for p in params]
    for a_val, desc, inp, e0 in plan[:max_runs]:
        def rhs(t, e, a_val=a_val, inp=inp):
            return fun_point(e, inp(t, e, a_val), a_val)
        sol = _simulate(rhs, e0, t_final, escape_radius, 1e-6, 1e-9)
        runs += 1
        norms = np.linalg.norm(sol.y, axis=0) if sol.y.size else np.zeros(1)
        hit = sol.status == 1 or (sol.status == -1 and norms[-1] > 1e3 * max(
            state_radius, input_bound, 1.0))
        if hit:
            escaped = (a_val, desc, inp, e0, float(sol.t[-1]))
            break
        max_norm = max(max_norm, float(norms.max()))
        if not np.any(e0) and desc != "x = 0" and input_bound > 0:
            late = sol.t >= t_final / 2
            if np.any(late):
                gain = max(gain, float(norms[late].max()) / input_bound)

    elapsed = time.perf_counter() - start
    if escaped is not None:
        a_val, desc, inp, e0, t_esc = escaped

        def rhs(t, e, a_val=a_val, inp=inp):
            return fun_point(e, inp(t, e, a_val), a_val)
        again = _simulate(rhs, e0, t_final, escape_radius, 1e-10, 1e-13)
        reproduced = bool(again.status in (1, -1) and again.t[-1] > 0
                          and abs(again.t[-1] - t_esc) <= 0.01 * t_esc)
        star = np.array([float(q) for q in field.equilibrium])
        xi0 = star + e0
        params = {s: float(v) for s, v in zip(field.active, a_val)}
        x_path = np.array([np.asarray(inp(tk, again.y[:, k], a_val), dtype=float)
                           .reshape(nx) for k, tk in enumerate(again.t)]).T
        cex = Counterexample(xi0=xi0, input=desc, input_bound=float(input_bound),
                             parameters=params, escape_time=t_esc,
                             escape_radius=float(escape_radius), reproduced=reproduced,
                             time=again.t, xi=star[:, None] + again.y,
                             x=x_path.reshape(nx, again.t.size))
        where = ("" if not params else " at " + ", ".join(
            f"{k} = {v:g}" for k, v in params.items()))
        return FalsificationEvidence(
            result="not ISS", kind="evidence", wall_time=time.perf_counter() - start,
            counterexample=cex, runs=runs, gain_estimate=float("nan"),
            max_norm=max_norm,
            summary=(f"From xi(0) = {np.round(xi0, 6).tolist()}{where}, the bounded "
                     f"input {desc} (sup|x| <= {input_bound:g}) drives |xi - xi*| "
                     f"past {escape_radius:g} at t = {t_esc:.4g}"
                     + (" (reproduced at rtol = 1e-10)" if reproduced else
                        " (not reproduced at rtol = 1e-10)")
                     + ": a simulated escape, evidence that the field is not ISS."))
    return FalsificationEvidence(
        result="inconclusive", kind="evidence", wall_time=elapsed, runs=runs,
        gain_estimate=gain, max_norm=max_norm,
        summary=(f"No escape in {runs} simulations (sup|x| <= {input_bound:g}, "
                 f"|xi(0) - xi*| <= {state_radius:g}, T = {t_final:g}); estimated "
                 f"asymptotic gain {gain:.3g} (evidence only, not a proof)."))


def falsify(f: Any, xi: Sequence[Any], x: Sequence[Any], a: Sequence[Any] | None = None,
            a_box: Sequence[tuple[float, float]] | None = None, *, equilibrium: Any = None,
            input_bound: float = 1.0, state_radius: float = 2.0, t_final: float = 20.0,
            escape_radius: float = 1e6, n_random: int = 6, max_runs: int = 80,
            seed: int = 0) -> FalsificationEvidence:
    """Layer 5: search bounded inputs and initial states for an escape.

    Parameters
    ----------
    f, xi, x, a, a_box, equilibrium
        As for :func:`hysteresis_ftc.iss.linearization`.
    input_bound : float, >= 0, default=1.0
        ``sup_t |x(t)|_inf`` of the inputs tried.
    state_radius : float, > 0, default=2.0
        Size of the initial deviations ``xi(0) - xi*``.
    t_final : float, > 0, default=20.0
        Horizon of each simulation (seconds).
    escape_radius : float, > state_radius, default=1e6
        ``|xi - xi*|`` counted as an escape.
    n_random : int, >= 0, default=6
        Random initial states on top of the axis points and box vertices.
    max_runs : int, >= 1, default=80
        Cap on the number of simulations.
    seed : int, default=0
        Seed of the random initial states (the search is deterministic).

    Returns
    -------
    FalsificationEvidence
        ``"not ISS"`` with a :class:`Counterexample` (input, initial state,
        escape time), or ``"inconclusive"`` with an estimated asymptotic
        gain; kind ``"evidence"`` either way.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import falsify
    >>> xi, x = sp.symbols("xi x")
    >>> ev = falsify(-xi + xi**2 * x, [xi], [x])
    >>> ev.result, ev.counterexample.xi0, round(ev.counterexample.escape_time, 3)
    ('not ISS', array([2.]), 0.693)
    """
    caller = "falsify"
    input_bound = check_real(caller, "input_bound", input_bound, low=0.0)
    state_radius = check_real(caller, "state_radius", state_radius, low=0.0,
                              closed="neither")
    t_final = check_real(caller, "t_final", t_final, low=0.0, closed="neither")
    escape_radius = check_real(caller, "escape_radius", escape_radius,
                               low=state_radius, closed="neither")
    n_random = check_int(caller, "n_random", n_random, low=0)
    max_runs = check_int(caller, "max_runs", max_runs, low=1)
    seed = check_int(caller, "seed", seed)
    field = make_field(caller, f, xi, x, a, a_box, equilibrium)
    return run_falsify(field, input_bound=input_bound, state_radius=state_radius,
                       t_final=t_final, escape_radius=escape_radius,
                       n_random=n_random, max_runs=max_runs, seed=seed)
