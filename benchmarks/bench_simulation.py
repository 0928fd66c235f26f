"""Cost of the block diagram: the toolbox against one-function right-hand sides.

Run ``python benchmarks/bench_simulation.py`` (``--quick`` for a smoke run).
For the paper's Cases 1-3 (10 s each), a relative-degree-3 loop and a
relative-degree-4 one, it times, in one process and one run, with the same
tolerances (rtol 1e-6, atol 1e-8, 2001 output points):

(a) the toolbox's default path as a user calls it, the loop built each time
    (``studies.paper.run_case`` for the paper's cases, ``closed_loop`` and
    ``simulate`` for the chains), caches warm: the loop generated as one
    function and compiled by numba, integrated by SUNDIALS CVODE (the
    ``fast`` extra);
(s) ``simulate`` alone on a loop built once (the same path without
    building the loop);
(i) ``simulate(driver="input_output_response")``: the same generated loop
    and Jacobian, integrated by LSODA through python-control's
    ``input_output_response`` (the default before CVODE);
(p) the same with ``backend="python"``, the path without a compiler: glue
    code over the blocks' scalar functions, the Jacobian assembled from the
    blocks' symbolic ones, LSODA;
(b) plain python-control: the same ``control.interconnect`` block diagram
    through ``control.input_output_response`` (``simulate(compiled=False)``);
(c) a single-function right-hand side for ``scipy.integrate.solve_ivp``
    (LSODA), run by CPython: straight-line code printed here from the
    design's program and the paper's equations for the plant, actuators,
    failures and adaptive laws (no blocks, no interconnection);
(d) the same function compiled with numba, plain: ``f(t, y, c)`` takes the
    state as an array and returns the derivative as one, handed to
    ``solve_ivp`` (LSODA) as it is;
(v) the same numba function, in place (``f(t, y, yp, c)``), on SUNDIALS
    CVODE through scikit-sundae (BDF, dense linear solver, CVODE's own
    difference Jacobian), stepped to the output times in C: the floor of
    scikit-sundae, which calls the function back through Python;
(w) the same function as a C callback (``numba.cfunc``) on the same
    SUNDIALS, stepped to the output times from compiled code (the
    toolbox's ``DirectCvode``, the path (a) takes): the floor of a
    fused right-hand side with no Python per call;
(e) the toolbox's compiled loop and Jacobian driven by ``solve_ivp``
    directly, which separates python-control's per-call driver overhead
    (i against e) from the block diagram's cost (e against d).

The repeats go round the columns in turn, so that each ratio of a row is
measured on the same machine state; it prints wall and CPU medians (this
process's CPU time, which other jobs on a shared machine inflate less),
right-hand-side calls, the load average before and after each row, and
each trajectory's error: the largest over the states and output times of
its distance to a reference (the one-function right-hand side on LSODA at
rtol 1e-10, atol 1e-12), relative to each state's range. It then reports
how the cost of (a), (i), (p), (c), (d) and (v) grows with the relative
degree (1 to 4) and the number of actuators (1 to 8), as a table and a
plot.

Accuracy. The exit status is 1 if one of the toolbox's columns is less
accurate than the one-function right-hand side on the same solver ((a) and
(s) against (v) on CVODE, (i) and (p) against (c) on LSODA), or if (a) at
rtol 1e-10, atol 1e-12 is more than 1e-3 from the reference (it would be if
the toolbox integrated another loop: another right-hand side, other
segments, other outputs). "Less accurate" is judged on a ladder of nine
relative tolerances around 1e-6 (0.63x to 1.58x, log-spaced): the
geometric mean of a column's errors over the ladder more than 10x the other
column's. One run's error is not a measure of a path's accuracy on the
stiff loops: at relative degree 4 (``chain_spec(4, 2, c=1.0)``) it is a
draw. There the rate of the hysteresis states, ``du_c/dt - |du_c/dt| zeta``
with ``zeta`` saturated at 1, turns on the sign of a ``du_c/dt`` that
moves by about 50 per 1e-8 of ``x1`` (its partial derivative is 5.6e9 at
t = 1.5 s), and whether an implicit step leaves the saturation on time
turns on the last bits of the step sequence: on CVODE at rtol 1e-6, the
toolbox's error is 0.29 (of ``zeta``'s range; ``zeta`` leaves the
saturation 0.05 s late near t = 1.7 s) and 0.0086 at rtol 1e-6 x (1 +
1e-12); the one function's is 0.012 at rtol 1e-6 and 0.51 at rtol 1e-6 x
(1 - 1e-9). Over 31 tolerances from 5e-7 to 2e-6, 42 % of the toolbox's
runs and 48 % of the one function's have an error above 0.05; the
geometric means are 0.032 and 0.050, and the plant's and the adaptation's
states are within 8e-4 of the reference in every run of the toolbox (1.5e-3
of the one function). The loop itself is not sensitive: a kick of 1e-9 to
1e-6 to ``x1``, ``x4`` or ``zeta1`` at t = 0.5 s or 1.5 s moves the
rtol-1e-10 solution's ``zeta`` by less than 4e-4, and at rtol 1e-10 the
toolbox is within 7e-5 of the reference (LSODA and Radau there agree to
7e-5). So a single run at 1e-6 flagged the toolbox wrongly about one time
in nine (the geometric mean over nine tolerances, about three in 100 000,
estimated by resampling those 31 runs), and a row where one run at 1e-6
alone would flag is printed as a note with both ladders.

Timings are for reading side by side, not for pass/fail: the machine is
shared and noisy.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import control as ct
import numpy as np
import scipy
import sympy as sp
from scipy.integrate import solve_ivp

import hysteresis_ftc as hf
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.systems import closed_loop, paper

METHOD, RTOL, ATOL = "LSODA", 1e-6, 1e-8


# --------------------------------------------------------------------------
# (c), (d): the whole closed loop as one expression list


def single_function_rhs(model, *, a, b, eta, c, Gamma, Gamma_k, reference, gain,
                        actuators):
    """The closed loop's derivative as one straight-line function.

    Returns ``(args, lines, rhs, watch)``: the function's arguments (``t``,
    the states ``x, xi, a_hat, k_hat, zeta_1..m``, then the failure
    constants ``rho_j, uk_j`` of the current segment), the assignments
    ``(symbol, expression)`` that come first, the derivative's expressions
    in their symbols, and the watched ``x``, ``uc`` and ``u``. The control
    law, the tuning functions and the command rate are the design's program
    (:attr:`~hysteresis_ftc.BacksteppingDesign.program`, the
    tuning-function design (5)-(13) as assignments), not its expanded trees,
    whose size grows steeply with the relative degree (at rho = 4, sympy's
    common-subexpression pass on the trees does not end in 10 minutes). The
    plant, the actuators, the failures, the adaptive laws and the reference
    are written here from the paper's equations, not from the package's
    blocks.
    """
    design = hf.design_backstepping(model)
    t, m, rho, q = model.t, model.m, model.rho, model.q
    zeta = sp.symbols(f"zeta1:{m + 1}")
    rho_f = sp.symbols(f"rhoF1:{m + 1}")
    uk_f = sp.symbols(f"ukF1:{m + 1}")
    yr_exprs = [reference]
    for _ in range(rho + 1):
        yr_exprs.append(sp.diff(yr_exprs[-1], t))
    g_expr = gain.expr.subs(sp.Symbol("t"), t)
    lines = [(design.yr[k], yr_exprs[k]) for k in range(rho + 2)]
    lines += [(design.g, g_expr), (design.g_dot, sp.diff(g_expr, t))]
    lines += [(design.c[i], sp.Float(c[i])) for i in range(rho)]
    lines += [(design.Gamma[i, j], sp.Float(Gamma[i][j])) for i in range(q) for j in range(q)]
    named, program = design.named, design.program
    uc = list(named["uc"])
    tau = list(named["tau"][-1])
    omega = list(named["omega"])
    z_rho = named["z"][-1]
    first = program.lines(uc + tau + omega + [z_rho])
    done = {sym for sym, _ in first}
    lines += first
    v = [actuators[j]["mu1"] * uc[j] + actuators[j]["mu2"] * zeta[j] for j in range(m)]
    u = [rho_f[j] * v[j] + uk_f[j] for j in range(m)]
    a_vec = sp.Matrix(a)
    xdot = [model.x[i + 1] + (model.phi[i, :] * a_vec)[0] for i in range(rho - 1)]
    xdot.append(model.phi0 + (model.phi[rho - 1, :] * a_vec)[0]
                + sum(b[j] * model.beta[j] * u[j] for j in range(m)) + eta)
    xidot = list(model.psi + model.phi_xi * a_vec)
    a_hat_dot = [sum(Gamma[i][j] * tau[j] for j in range(q)) for i in range(q)]
    k_hat_dot = [-z_rho * sum(Gamma_k[i][j] * omega[j] for j in range(m + 1))
                 for i in range(m + 1)]
    # the rates the command rate reads, then the rest of its program
    lines += list(zip(design.x_dot, xdot)) + list(zip(design.xi_dot, xidot))
    lines += list(zip(design.a_hat_dot, a_hat_dot)) + list(zip(design.k_hat_dot, k_hat_dot))
    uc_dot = list(named["uc_dot"])
    lines += [(sym, e) for sym, e in program.lines(uc_dot) if sym not in done]
    zeta_dot = [uc_dot[j] - actuators[j]["chi1"] * sp.Abs(uc_dot[j], evaluate=False)
                * zeta[j] - actuators[j]["chi2"] * uc_dot[j] * sp.Abs(zeta[j])
                for j in range(m)]
    # the state order of closed_loop: plant, adaptation, then each actuator
    states = [*model.x, *model.xi, *design.a_hat, *design.k_hat, *zeta]
    rhs = [*design.x_dot, *design.xi_dot, *design.a_hat_dot, *design.k_hat_dot, *zeta_dot]
    return [t, *states, *rho_f, *uk_f], lines, rhs, (list(model.x), uc, u)


def _plain_source(args, lines, rhs, watch):
    """Source of the one-function right-hand side, in three forms.

    ``plain(t, y, c)`` takes the state and the segment's failure constants
    as arrays and returns the derivative as an array; ``inplace(t, y, yp,
    ud)`` writes it into ``yp`` (``ud = (c,)``), the form CVODE calls;
    ``watched(t, y, c)`` returns ``x``, ``uc`` and ``u``. All are
    straight-line code: the states and constants read by index, then the
    assignments ``lines``, then the results, no Python call inside.
    """
    from sympy.printing.pycode import PythonCodePrinter

    n = len(rhs)
    states, consts = args[1:1 + n], args[1 + n:]
    printer = PythonCodePrinter({"fully_qualified_modules": True, "inline": True})
    pr = printer.doprint
    head = ([f"    {s} = y[{i}]" for i, s in enumerate(states)]
            + [f"    {s} = c[{i}]" for i, s in enumerate(consts)]
            + [f"    {s} = {pr(e)}" for s, e in lines])
    plain = (["def plain(t, y, c):", *head, f"    out = np.empty({n})"]
             + [f"    out[{i}] = {pr(e)}" for i, e in enumerate(rhs)]
             + ["    return out"])
    inplace = (["def inplace(t, y, yp, ud):", "    c = ud[0]", *head]
               + [f"    yp[{i}] = {pr(e)}" for i, e in enumerate(rhs)])
    seen = [e for group in watch for e in group]
    watched = (["def watched(t, y, c):", *head]
               + ["    return [" + ", ".join(pr(e) for e in seen) + "]"])
    return ("import math\nimport numpy as np\n\n" + "\n".join(plain) + "\n\n"
            + "\n".join(inplace) + "\n\n" + "\n".join(watched) + "\n")


class OneFunction:
    """(c), (d) and (v) for one loop: a single right-hand side, three drivers.

    (c) runs the printed function in CPython (the ``math`` module, no
    compiler), (d) the same compiled by numba, (v) its in-place form on
    CVODE.
    """

    def __init__(self, args, lines, rhs, watch, n_states, m):
        self.n, self.m = n_states, m
        self.source = _plain_source(args, lines, rhs, watch)
        namespace = {}
        exec(compile(self.source, "<one function>", "exec"), namespace)
        self.python_fn, self.watched = namespace["plain"], namespace["watched"]
        self.plain = self.inplace = None

    def jit(self):
        import numba

        namespace = {}
        exec(compile(self.source, "<one function>", "exec"), namespace)
        self.plain = numba.njit(cache=False)(namespace["plain"])
        self.inplace = numba.njit(cache=False)(namespace["inplace"])
        self.c_rhs = _c_callback(self.inplace)
        return self

    def simulate(self, x0, t_final, grid, segments, kind, rtol=RTOL, atol=ATOL):
        """``kind``: "numpy" (c) or "numba" (d) on solve_ivp, "cvode" (v),
        "cvode-c" (w)."""
        if kind == "cvode":
            return self._cvode(x0, grid, segments, rtol, atol)
        if kind == "cvode-c":
            return self._cvode(x0, grid, segments, rtol, atol, direct=True)
        calls = [0]
        xs, ts = [], []
        x = np.asarray(x0, float)
        for (t0, t1, consts, last) in segments:
            keep = (grid >= t0) & ((grid <= t1) if last else (grid < t1))
            teval = np.unique(np.r_[t0, grid[keep], t1])
            if kind == "numpy":
                c_arr = np.asarray(consts, dtype=float)

                def f(t, y, c_arr=c_arr):
                    calls[0] += 1
                    return self.python_fn(t, y, c_arr)
                sol = solve_ivp(f, (t0, t1), x, method=METHOD, rtol=rtol, atol=atol,
                                t_eval=teval)
            else:  # the plain numba function itself, array in, array out
                sol = solve_ivp(self.plain, (t0, t1), x, method=METHOD, rtol=rtol,
                                atol=atol, t_eval=teval,
                                args=(np.asarray(consts, dtype=float),))
                calls[0] += sol.nfev
            if not sol.success:
                raise RuntimeError(sol.message)
            ok = np.isin(sol.t, grid[keep])
            ts.append(sol.t[ok])
            xs.append(sol.y[:, ok])
            x = sol.y[:, -1]
        return np.concatenate(ts), np.hstack(xs), calls[0]

    def _cvode(self, x0, grid, segments, rtol, atol, direct=False):
        """The in-place numba function on SUNDIALS CVODE (BDF, dense Newton,
        its own difference Jacobian), stepped to the output times in C:
        through scikit-sundae (v), which calls the function back through
        Python, or with ``direct`` as a C callback stepped from compiled code
        by the toolbox's
        :class:`~hysteresis_ftc.simulation.drivers._sundials.DirectCvode` (w)."""
        import sksundae

        from hysteresis_ftc.simulation.drivers._sundials import DirectCvode

        def solver(consts):
            if direct:
                return DirectCvode(x.size, self.c_rhs, None, consts, np.zeros(1), rtol=rtol,
                                   atol=atol, max_num_steps=10**7, max_step=0.0)
            return sksundae.cvode.CVODE(self.inplace, userdata=(consts,), method="BDF",
                                        rtol=rtol, atol=atol, linsolver="dense",
                                        max_num_steps=10**7)

        xs, ts, calls = [], [], 0
        x = np.asarray(x0, float)
        for (t0, t1, consts, last) in segments:
            keep = (grid >= t0) & ((grid <= t1) if last else (grid < t1))
            teval = np.unique(np.r_[t0, grid[keep], t1])
            sol = solver(np.asarray(consts, dtype=float)).solve(teval, x)
            if not sol.success:
                raise RuntimeError(f"CVODE failed with flag {sol.status}")
            ok = np.isin(sol.t, grid[keep])
            ts.append(sol.t[ok])
            xs.append(sol.y[ok].T)
            x = sol.y[-1]
            calls += sol.nfev
        return np.concatenate(ts), np.hstack(xs), calls


def _c_callback(inplace):
    """``inplace(t, y, yp, (c,))`` as the C right-hand side CVODE calls, with
    the header of :class:`~hysteresis_ftc.simulation.drivers._sundials.DirectCvode`
    (its parameters are ``c``)."""
    import numba

    from hysteresis_ftc.codegen import ffi_intrinsics

    ffi = ffi_intrinsics()
    pointer, call_pointer = ffi["pointer"], ffi["call_pointer"]

    @numba.cfunc("int32(float64, voidptr, voidptr, voidptr)", error_model="numpy")
    def c_rhs(t, y, yp, ud):
        h = numba.carray(ud, 8, np.int64)
        n = h[6]
        inplace(t, numba.carray(call_pointer(h[0], y), n, np.float64),
                numba.carray(call_pointer(h[0], yp), n, np.float64),
                (numba.carray(pointer(h[2]), h[3], np.float64),))
        return 0
    return c_rhs


def segments_for(failures, t_final):
    cuts = sorted({f.at for f in failures if f is not None and 0 < f.at < t_final})
    bounds = [0.0, *cuts, t_final]
    segs = []
    for k in range(len(bounds) - 1):
        t0 = bounds[k]
        rho_v, uk_v = [], []
        for f in failures:
            if f is None or t0 < f.at:
                rho_v.append(1.0), uk_v.append(0.0)
            else:
                rho_v.append(f.effectiveness), uk_v.append(f.stuck_value)
        segs.append((t0, bounds[k + 1], rho_v + uk_v, k == len(bounds) - 2))
    return segs


# --------------------------------------------------------------------------
# loops under test


def paper_spec(case):
    P, T = paper.PARAMETERS, paper.TRUTH
    return dict(model=paper.model(), a=T["a"], b=T["b"], eta=T["eta"], c=P["c"],
                Gamma=P["Gamma"], Gamma_k=P["Gamma_k"], a_hat0=P["a_hat0"],
                k_hat0=P["k_hat0"], x0=P["x0"], reference=P["reference"],
                gain=hf.gains.bounded(), actuators=[P["actuators"]] * 2,
                failures=paper.failures(case), name=f"paper case {case}")


def chain_spec(rho, m, *, c=5.0, name=None):
    """A relative-degree ``rho`` chain with ``m`` actuators and one failure.

    The scaling table uses ``c = 1``: with ``c_i = 5`` the ``rho = 4`` chain
    is so stiff that LSODA takes more than 1e7 steps in its first 0.6 s
    (measured), for every right-hand side alike.
    """
    xs = sp.symbols(f"x1:{rho + 1}")
    t = sp.Symbol("t")
    phi = [sp.sin(xs[0])] * rho
    beta = [1 + sp.Rational(j, 10) + sp.sin(xs[0]) / 10 for j in range(m)]
    model = hf.StrictFeedbackModel(x=list(xs), phi=phi, beta=beta, b_sign=[1] * m,
                                   delta=xs[0] ** 2 / 10, t=t,
                                   name=f"chain rho={rho} m={m}")
    failures = [None] * m
    if m > 1:
        failures[0] = Stuck(at=2.0, value=0.5)
    else:
        failures[0] = PartialLoss(at=2.0, rho=0.5)
    act = dict(mu1=1.0, mu2=0.5, chi1=1.0, chi2=0.0, L=1.0)
    return dict(model=model, a=[0.5], b=[1.0] * m, eta=xs[0] ** 2 * sp.sin(t) / 20,
                c=[c] * rho, Gamma=0.5, Gamma_k=0.1, a_hat0=[0.0],
                k_hat0=[1.0] + [0.0] * m, x0=[0.2] + [0.0] * (rho - 1),
                reference=sp.sin(t), gain=hf.gains.bounded(1.0),
                actuators=[act] * m, failures=failures,
                name=name or f"rho={rho}, m={m}")


def build_loop(spec):
    keys = ("a", "b", "eta", "c", "Gamma", "Gamma_k", "a_hat0", "k_hat0", "x0",
            "reference", "gain", "actuators", "failures")
    return closed_loop(spec["model"], **{k: spec[k] for k in keys})


def one_function_for(spec):
    model = spec["model"]
    q, m = model.q, model.m
    G = np.atleast_2d(np.asarray(spec["Gamma"], float) * np.eye(q)).tolist()
    Gk = (np.asarray(spec["Gamma_k"], float) * np.eye(m + 1)).tolist()
    args, lines, rhs, watch = single_function_rhs(
        model, a=spec["a"], b=spec["b"], eta=spec["eta"], c=spec["c"], Gamma=G,
        Gamma_k=Gk, reference=spec["reference"], gain=spec["gain"],
        actuators=spec["actuators"])
    return OneFunction(args, lines, rhs, watch, len(rhs), m)


# --------------------------------------------------------------------------
# measurement


def interleaved(methods, repeat):
    """Median wall and CPU times of each of ``methods`` (name -> callable).

    The repeats go round the methods in turn, so that every method sees the
    same machine (whose load drifts within a minute), and every ratio of a
    row is taken within one run. CPU time is this process's, which the
    other jobs on a shared machine do not inflate as they do wall time.
    """
    walls = {k: [] for k in methods}
    cpus = {k: [] for k in methods}
    results = {}
    for r in range(repeat):
        for name, (fn, times) in methods.items():
            if r >= times:
                continue
            start, cstart = time.perf_counter(), time.process_time()
            results[name] = fn()
            walls[name].append(time.perf_counter() - start)
            cpus[name].append(time.process_time() - cstart)
    return {k: (statistics.median(walls[k]), statistics.median(cpus[k]))
            for k in methods}, results


def _states(resp):
    return np.asarray(resp.states)


def measure(spec, t_final, n_points, repeat, with_plain=True, with_numba=True,
            case=None):
    """The columns of one row: wall and CPU medians, rhs calls, and agreement."""
    from hysteresis_ftc.studies.paper import run_case

    grid = np.linspace(0.0, t_final, n_points)
    loop = build_loop(spec)
    x0 = hf.initial_state(loop)
    segs = segments_for(spec["failures"], t_final)
    opts = dict(n_points=n_points, rtol=RTOL, atol=ATOL, max_steps=10**7, timeout=None)
    # warm every cache outside the timing: the generated module, the blocks'
    # compiled Jacobians, the numba functions of (d) and (v)
    hf.simulate(loop, min(0.01, t_final), n_points=2, timeout=None, backend="python")
    hf.simulation._simulate._plan(loop, "python").jacobian(0.0, x0)
    hf.simulate(loop, min(0.01, t_final), n_points=2, timeout=None)
    plan = hf.simulation._simulate._plan(loop, "auto")
    plan.jacobian(0.0, x0)

    def run_a():  # the default path, the loop built as a user builds it
        if case is not None:
            return run_case(case, t_final=t_final, n_points=n_points)
        return hf.simulate(build_loop(spec), t_final, **opts)

    if case is not None:
        # run_case simulates with simulate's defaults, which are these
        assert hf.studies.paper.solver_options()["rtol"] == RTOL
        assert hf.studies.paper.solver_options()["atol"] == ATOL
    methods = {
        "a": (run_a, repeat),
        "s": (lambda: hf.simulate(loop, t_final, **opts), repeat),
        "i": (lambda: hf.simulate(loop, t_final, driver="input_output_response",
                                  **opts), repeat),
        "p": (lambda: hf.simulate(loop, t_final, backend="python", **opts), repeat),
    }
    if with_plain:
        methods["b"] = (lambda: hf.simulate(loop, t_final, compiled=False, **opts),
                        max(1, repeat // 2))
    one = one_function_for(spec)
    methods["c"] = (lambda: one.simulate(x0, t_final, grid, segs, "numpy"), repeat)

    counts = {"rhs": 0, "jac": 0}

    def rhs(t, x):
        counts["rhs"] += 1
        return plan.rhs(t, x)

    def jac(t, x):
        counts["jac"] += 1
        return plan.jacobian(t, x)

    def run_e():
        # (e) the compiled loop and Jacobian driven by solve_ivp directly:
        # (i) - (e) is what python-control's driver adds per call
        counts.update(rhs=0, jac=0)
        x, out = x0, []
        for t0, t1, _, last in segs:
            keep = (grid >= t0) & ((grid <= t1) if last else (grid < t1))
            sol = solve_ivp(rhs, (t0, t1), x, method=METHOD, rtol=RTOL, atol=ATOL,
                            jac=jac, t_eval=np.unique(np.r_[t0, grid[keep], t1]))
            out.append(sol.y[:, np.isin(sol.t, grid[keep])])
            x = sol.y[:, -1]
        return np.hstack(out)

    methods["e"] = (run_e, repeat)
    if with_numba:
        one.jit()
        short = min(0.01, t_final)
        small = segments_for([None] * spec["model"].m, short)
        one.simulate(x0, short, np.array([0.0, short]), small, "numba")
        one.simulate(x0, short, np.array([0.0, short]), small, "cvode")
        one.simulate(x0, short, np.array([0.0, short]), small, "cvode-c")
        methods["d"] = (lambda: one.simulate(x0, t_final, grid, segs, "numba"), repeat)
        methods["v"] = (lambda: one.simulate(x0, t_final, grid, segs, "cvode"), repeat)
        methods["w"] = (lambda: one.simulate(x0, t_final, grid, segs, "cvode-c"), repeat)
    run_a()  # run_case's own first call (the gain's functions, the plan's structure)
    times, results = interleaved(methods, repeat)
    rows = {k: dict(wall=w, cpu=c, rhs=None, jac=None) for k, (w, c) in times.items()}
    for k in "asip":
        st = getattr(results[k], "solver_stats", None) or {}
        rows[k].update(rhs=st.get("nfev"), jac=st.get("njev"), steps=st.get("steps"),
                       driver=st.get("driver"))
    rows["s"]["backend"] = plan.backend
    rows["e"].update(rhs=counts["rhs"], jac=counts["jac"])
    for k in "cdvw":
        if k in results:
            rows[k]["rhs"] = results[k][2]

    # Agreement: each trajectory's error against a tight-tolerance solution
    # of the one-function form, relative to each state's range. The loop's
    # hysteresis states switch fast under the high gain, so the global error
    # at rtol 1e-6 is far above 1e-6 for every method alike (about 1e-2 on
    # zeta); what matters is that the toolbox is as accurate as the one
    # function on the same solver, judged on the tolerance ladder (see
    # accuracy), and that it converges to the reference.
    _, X_ref, _ = one.simulate(x0, t_final, grid, segs, "numpy", rtol=1e-10,
                               atol=1e-12)
    span = np.max(np.abs(X_ref), axis=1, keepdims=True) + ATOL

    def err(X):
        return float(np.max(np.abs(np.asarray(X) - X_ref) / span))

    agree = {}
    for k, value in results.items():
        X = value[1] if k in "cdvw" else value if k == "e" else _states(value)
        agree[k] = err(X)

    # (a)'s loop as run_case built it, to run it again at other tolerances
    a_loop = getattr(results["a"], "system", None) or build_loop(spec)

    def states_at(k, rtol, atol=ATOL):
        """Column ``k``'s states with the tolerances ``rtol``, ``atol``."""
        o = dict(opts, rtol=rtol, atol=atol)
        if k in "cv":
            kind = "numpy" if k == "c" else "cvode"
            return one.simulate(x0, t_final, grid, segs, kind, rtol=rtol, atol=atol)[1]
        extra = {"i": dict(driver="input_output_response"),
                 "p": dict(backend="python")}.get(k, {})
        return _states(hf.simulate(a_loop if k == "a" else loop, t_final, **o, **extra))

    return rows, agree, accuracy(agree, states_at, err)


def accuracy(agree, states_at, err):
    """The same-solver errors on the tolerance ladder, and (a) at ``TIGHT``.

    ``agree`` holds each column's error at ``RTOL``; ``states_at(k, rtol,
    atol)`` runs column ``k`` again; ``err`` measures a trajectory against
    the reference. Returns ``ladder`` (column -> its errors at
    ``LADDER * RTOL``), ``typical`` (column -> their geometric mean) and
    ``tight`` ((a)'s error at the tolerances ``TIGHT``).
    """
    columns = sorted({k for pair in _SAME_SOLVER for k in pair if k in agree})
    ladder = {k: [agree[k] if f == 1.0 else err(states_at(k, f * RTOL)) for f in LADDER]
              for k in columns}
    return dict(ladder=ladder,
                typical={k: float(np.exp(np.mean(np.log(np.maximum(v, 1e-16)))))
                         for k, v in ladder.items()},
                tight=err(states_at("a", *TIGHT)))


def less_accurate(agree, acc):
    """The verdicts of one row: ``(ok, lines)`` to print under it.

    A toolbox column is less accurate than the one-function column on the
    same solver (``_SAME_SOLVER``) when its typical error on the ladder
    (the geometric mean) is more than 10x the other's, and (a) does not
    compute the reference's solution when its error at the tolerances
    ``TIGHT`` is above ``TIGHT_LIMIT``. A single run at ``RTOL`` that is
    more than 10x worse while the typical errors are not is printed as a
    note, not a failure (see the module's docstring: one run's error is a
    draw on these loops).
    """
    ok, lines = True, []
    med = acc["typical"]
    for mine, theirs in _SAME_SOLVER:
        if mine not in med or theirs not in med:
            continue
        if med[mine] > 10 * med[theirs] + 1e-9:
            ok = False
            lines.append(f"  !! the toolbox's ({mine}) is less accurate than ({theirs}) on the "
                         f"same solver: {med[mine]:.3g} against {med[theirs]:.3g}, the "
                         f"geometric means over rtol x {_fmt_ladder(LADDER)}")
        elif agree[mine] > 10 * agree[theirs] + 1e-9:
            lines.append(f"  note: at rtol {RTOL:g} alone ({mine}) {agree[mine]:.3g} against "
                         f"({theirs}) {agree[theirs]:.3g}, but on the ladder "
                         f"{_fmt_ladder(acc['ladder'][mine])} against "
                         f"{_fmt_ladder(acc['ladder'][theirs])} (geometric means "
                         f"{med[mine]:.2g} and {med[theirs]:.2g})")
    if acc["tight"] > TIGHT_LIMIT:
        ok = False
        lines.append(f"  !! the toolbox's (a) at rtol {TIGHT[0]:g}, atol {TIGHT[1]:g} is "
                     f"{acc['tight']:.3g} from the reference (more than {TIGHT_LIMIT:g})")
    return ok, lines


def _fmt_ladder(errors):
    return "[" + " ".join(f"{e:.2g}" for e in errors) + "]"


def _numba_version():
    try:
        import numba
    except ImportError:
        return "not installed"
    return numba.__version__


def fmt_ratio(rows, num, den, key="wall"):
    if num not in rows or den not in rows:
        return "     -"
    return f"{rows[num][key] / rows[den][key]:6.2f}"


#: Columns of the table, in order.
COLUMNS = "asipbcdvwe"
#: Ratios printed, numerator and denominator.
RATIOS = (("a", "v"), ("s", "v"), ("a", "w"), ("s", "w"), ("i", "v"), ("a", "d"),
          ("a", "c"), ("p", "c"), ("b", "c"))


#: The toolbox's columns and the one-function column on the same solver:
#: each must be as accurate, within 10x of the geometric mean of the errors
#: on the ladder (one run's error on the stiff loops is a draw: see the
#: module's docstring).
_SAME_SOLVER = (("a", "v"), ("s", "v"), ("i", "c"), ("p", "c"))
#: The relative tolerances, as multiples of ``RTOL``, of the ladder on which
#: the same-solver accuracy is judged: nine, log-spaced over 0.63x to 1.58x,
#: ``RTOL`` itself in the middle (``atol`` stays ``ATOL``).
LADDER = tuple(float(f) for f in 10.0 ** np.linspace(-0.2, 0.2, 9))
#: The tolerances at which (a) must converge to the reference, and how
#: close (relative to each state's range): independent solvers at these
#: tolerances agree to about 1e-4 on these loops (LSODA and Radau at rtol
#: 1e-10 differ by 7e-5 at relative degree 4).
TIGHT, TIGHT_LIMIT = (1e-10, 1e-12), 1e-3




def _load():
    return os.getloadavg()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: 1 s horizons, one repeat, no scaling plot")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--out", default="benchmarks/out")
    parser.add_argument("--no-numba", action="store_true")
    parser.add_argument("--no-scaling", action="store_true",
                        help="skip the scaling table (rho 1-4, m 1-8)")
    args = parser.parse_args(argv)
    t_final = 1.0 if args.quick else 10.0
    repeat = 1 if args.quick else args.repeat
    n_points = 201 if args.quick else 2001
    with_numba = not args.no_numba
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    try:
        import sksundae
        sundae = getattr(sksundae, "__version__", "installed")
    except ImportError:
        sundae = "not installed"
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}, scipy "
          f"{scipy.__version__}, control {ct.__version__}, numba "
          f"{_numba_version()}, scikit-sundae {sundae}")
    print(f"load average at the start: {' '.join(f'{v:.2f}' for v in _load())}")
    print(f"rtol {RTOL:g}, atol {ATOL:g}, horizon {t_final:g} s, {n_points} points, "
          f"median of {repeat} (interleaved)\n")
    backend = "numba" if hf.codegen.numba_available() else "python"
    print(f"(a) runs the {backend!r} back end\n")
    header = (f"{'loop':<14}" + "".join(f"{f'({k}) s':>8}" for k in COLUMNS)
              + "".join(f"{f'{n}/{d}':>7}" for n, d in RATIOS)
              + "  | cpu" + "".join(f"{f'{n}/{d}':>7}" for n, d in RATIOS[:4])
              + "   rhs calls a/i/d/v/w    rel. error " + ", ".join(COLUMNS))
    print(header)
    cases = [(paper_spec(1), 1, True), (paper_spec(2), 2, True), (paper_spec(3), 3, True),
             (chain_spec(3, 2, name="rho=3, m=2"), None, True),
             (chain_spec(4, 2, c=1.0, name="rho=4, m=2"), None, False)]
    report, ok = [], True
    for spec, case, with_plain in cases:
        if args.quick and spec["model"].rho == 4:
            continue
        load = _load()[0]
        rows, agree, acc = measure(spec, t_final, n_points, repeat, case=case,
                                   with_plain=with_plain, with_numba=with_numba)
        w = "".join(f"{rows[k]['wall']:8.3f}" if k in rows else "       -" for k in COLUMNS)
        calls = "/".join(str(rows[k]["rhs"]) if k in rows and rows[k]["rhs"] is not None
                         else "-" for k in "aidvw")
        ratios = "".join(f"{fmt_ratio(rows, n, d):>7}" for n, d in RATIOS)
        cpu = "".join(f"{fmt_ratio(rows, n, d, 'cpu'):>7}" for n, d in RATIOS[:4])
        print(f"{spec['name']:<14}{w}{ratios}  |    {cpu}   {calls:<20}"
              f" {', '.join(f'{agree[k]:.1e}' if k in agree else '-' for k in COLUMNS)}"
              f"   (load {load:.2f} -> {_load()[0]:.2f})", flush=True)
        print(f"{'':<14}rel. error, geometric mean over rtol x {_fmt_ladder(LADDER)}: "
              + ", ".join(f"({k}) {v:.1e}" for k, v in acc["typical"].items())
              + f"; (a) at rtol {TIGHT[0]:g}: {acc['tight']:.1e}")
        row_ok, lines = less_accurate(agree, acc)
        ok = ok and row_ok
        for line in lines:
            print(line)
        report.append(dict(loop=spec["name"], rows=rows, agree=agree, accuracy=acc,
                           load=[load, _load()[0]]))

    if not args.quick and not args.no_scaling:
        scaling = []
        print("\nscaling (chains with c_i = 1, 10 s, one failure at 2 s), wall time in s; "
              "err: geometric mean of the errors on the ladder; tight a: (a) at rtol "
              f"{TIGHT[0]:g}:")
        print(f"{'rho':>4}{'m':>4}{'states':>7}{'(a)':>9}{'(i)':>9}{'(p)':>9}{'(c)':>9}"
              f"{'(d)':>9}{'(v)':>9}{'a/v':>7}{'a/d':>7}{'a/c':>7}{'rhs a':>8}"
              f"{'err a':>9}{'err v':>9}{'tight a':>9}")
        cases = [(r, 2) for r in (1, 2, 3, 4)] + [(2, m) for m in (1, 4, 8)]
        for r, m in cases:
            spec = chain_spec(r, m, c=1.0)
            rows, agree, acc = measure(spec, t_final, n_points, max(1, repeat // 2),
                                       with_plain=False, with_numba=with_numba)
            med = acc["typical"]
            n_states = r + 2 * m + 2
            get = {k: rows.get(k, {}).get("wall", float("nan")) for k in "aipcdv"}
            print(f"{r:>4}{m:>4}{n_states:>7}" + "".join(f"{get[k]:9.3f}" for k in "aipcdv")
                  + f"{fmt_ratio(rows, 'a', 'v'):>7}{fmt_ratio(rows, 'a', 'd'):>7}"
                  f"{fmt_ratio(rows, 'a', 'c'):>7}{rows['a']['rhs'] or 0:>8}"
                  f"{med['a']:9.1e}{med.get('v', float('nan')):9.1e}{acc['tight']:9.1e}"
                  f"   (load {_load()[0]:.2f})", flush=True)
            scaling.append(dict(rho=r, m=m, **get, agree=agree, accuracy=acc))
            row_ok, lines = less_accurate(agree, acc)
            ok = ok and row_ok
            for line in lines:
                print(line)
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
        labels = {"a": f"(a) toolbox, {backend}", "i": "(i) toolbox, input_output_response",
                  "p": "(p) toolbox, python", "c": "(c) one numpy function",
                  "d": "(d) one numba function, LSODA",
                  "v": "(v) one numba function, CVODE"}
        for ax, key, fixed, value in ((axes[0], "rho", "m", 2), (axes[1], "m", "rho", 2)):
            sel = sorted((s for s in scaling if s[fixed] == value), key=lambda s: s[key])
            xs = [s[key] for s in sel]
            for k, style in zip("aipcdv", ("o-", "^-", "v-", "s--", "d:", "x:")):
                ax.semilogy(xs, [s[k] for s in sel], style, label=labels[k])
            ax.set_xlabel("relative degree rho (m = 2)" if key == "rho"
                          else "actuators m (rho = 2)")
            ax.set_ylabel("wall time for 10 s [s]")
            ax.set_xticks(xs)
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "scaling.png", dpi=120)
        report.append(dict(scaling=scaling))
    print(f"\nload average at the end: {' '.join(f'{v:.2f}' for v in _load())}")
    tmp = out / "results.json.tmp"
    tmp.write_text(json.dumps(report, indent=2))
    os.replace(tmp, out / "results.json")
    print(f"wrote {out / 'results.json'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
