"""Cost of the block diagram: the toolbox against one-function right-hand sides.

Run ``python benchmarks/bench_simulation.py`` (``--quick`` for a smoke run).
For the paper's Cases 1-3 (10 s each) and a relative-degree-3 loop it times,
in one process and one run, with the same method and tolerances:

(a) the toolbox's default path, ``hysteresis_ftc.simulate``: the loop
    generated as one function and compiled by numba when numba is installed
    (the ``fast`` extra), its Jacobian by forward differences in compiled
    code, the outputs over the grid in one compiled call;
(p) the same with ``backend="python"``, the path without a compiler: glue
    code over the blocks' scalar functions, the Jacobian assembled from the
    blocks' symbolic ones;
(b) plain python-control: the same ``control.interconnect`` block diagram
    through ``control.input_output_response`` (``simulate(compiled=False)``);
(c) a single-function numpy right-hand side for ``scipy.integrate.solve_ivp``,
    built here by composing the design's equations into one expression list
    for the whole loop (no blocks, no interconnection), evaluated with numpy;
(d) the same single function, in ``math`` form, compiled with numba;
(e) the toolbox's compiled loop and Jacobian driven by ``solve_ivp``
    directly, which separates the block diagram's cost (e against c) from
    python-control's per-call driver overhead (a against e).

It prints wall time (median of ``--repeat`` runs), right-hand-side calls,
Jacobian evaluations and the ratios a/c, p/c, b/c, a/d, and checks that all
trajectories agree (exit status 1 if the toolbox's differs from (c)). It then
reports how the cost of (a), (p), (c) and (d) grows with the relative degree
(1 to 4) and the number of actuators (1 to 8), as a table and a plot.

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

import numpy as np
import scipy
import sympy as sp
from scipy.integrate import solve_ivp

import control as ct
import hysteresis_ftc as hf
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.systems import closed_loop, paper

METHOD, RTOL, ATOL = "LSODA", 1e-6, 1e-8


# --------------------------------------------------------------------------
# (c), (d): the whole closed loop as one expression list


def single_function_rhs(model, *, a, b, eta, c, Gamma, Gamma_k, reference, gain,
                        actuators):
    """Sympy expressions of the closed loop's derivative, in one list.

    States: ``x, xi, zeta_1..m, a_hat, k_hat``. Extra arguments: the failure
    constants ``rho_j, uk_j`` of the current segment.
    """
    design = hf.design_backstepping(model)
    t, m, rho, q, nz = model.t, model.m, model.rho, model.q, model.nz
    zeta = sp.symbols(f"zeta1:{m + 1}")
    rho_f = sp.symbols(f"rhoF1:{m + 1}")
    uk_f = sp.symbols(f"ukF1:{m + 1}")
    yr_exprs = [reference]
    for _ in range(rho + 1):
        yr_exprs.append(sp.diff(yr_exprs[-1], t))
    g_expr = gain.expr.subs(sp.Symbol("t"), t)
    subs = {design.yr[k]: yr_exprs[k] for k in range(rho + 2)}
    subs.update({design.g: g_expr, design.g_dot: sp.diff(g_expr, t)})
    subs.update({design.c[i]: c[i] for i in range(rho)})
    subs.update({design.Gamma[i, j]: Gamma[i][j] for i in range(q) for j in range(q)})
    uc = [e.xreplace(subs) for e in design.uc]
    v = [actuators[j]["mu1"] * uc[j] + actuators[j]["mu2"] * zeta[j] for j in range(m)]
    u = [rho_f[j] * v[j] + uk_f[j] for j in range(m)]
    a_vec = sp.Matrix(a)
    xdot = [model.x[i + 1] + (model.phi[i, :] * a_vec)[0] for i in range(rho - 1)]
    xdot.append(model.phi0 + (model.phi[rho - 1, :] * a_vec)[0]
                + sum(b[j] * model.beta[j] * u[j] for j in range(m)) + eta)
    xidot = list(model.psi + model.phi_xi * a_vec)
    tau = [e.xreplace(subs) for e in design.tau[-1]]
    omega = [e.xreplace(subs) for e in design.omega]
    z_rho = design.z[-1].xreplace(subs)
    a_hat_dot = [sum(Gamma[i][j] * tau[j] for j in range(q)) for i in range(q)]
    k_hat_dot = [-z_rho * sum(Gamma_k[i][j] * omega[j] for j in range(m + 1))
                 for i in range(m + 1)]
    rates = dict(zip(design.x_dot, xdot))
    rates.update(zip(design.xi_dot, xidot))
    rates.update(zip(design.a_hat_dot, a_hat_dot))
    rates.update(zip(design.k_hat_dot, k_hat_dot))
    uc_dot = [e.xreplace(subs).xreplace(rates) for e in design.uc_dot]
    zeta_dot = []
    for j in range(m):
        p = actuators[j]
        # Abs unevaluated: its sign simplification of the composed rate takes
        # minutes at rho = 4
        zeta_dot.append(uc_dot[j] - p["chi1"] * sp.Abs(uc_dot[j], evaluate=False)
                        * zeta[j] - p["chi2"] * uc_dot[j] * sp.Abs(zeta[j]))
    # the state order of closed_loop: plant, adaptation, then each actuator
    states = [*model.x, *model.xi, *design.a_hat, *design.k_hat, *zeta]
    rhs = xdot + xidot + a_hat_dot + k_hat_dot + zeta_dot
    return [t, *states, *rho_f, *uk_f], rhs, (list(model.x), uc, u)


class OneFunction:
    """(c) and (d) for one loop: solve_ivp on a single right-hand side."""

    def __init__(self, args, rhs, watch, n_states, m):
        self.n, self.m = n_states, m
        self.numpy_fn = sp.lambdify(args, rhs, modules="numpy", cse=True)
        self.math_fn = sp.lambdify(args, rhs, modules="math", cse=True)
        self.watch = sp.lambdify(args, watch[0] + watch[1] + watch[2],
                                 modules="numpy", cse=True)
        self.numba_fn = None

    def jit(self):
        import numba

        self.numba_fn = numba.njit(cache=False)(self.math_fn)
        return self

    def simulate(self, x0, t_final, grid, segments, kind, rtol=RTOL, atol=ATOL):
        fn = self.numpy_fn if kind == "numpy" else self.numba_fn
        calls = [0]
        xs, ts = [], []
        x = np.asarray(x0, float)
        for (t0, t1, consts, last) in segments:
            def f(t, y, consts=consts):
                calls[0] += 1
                return np.array(fn(t, *y, *consts), dtype=float)
            keep = (grid >= t0) & ((grid <= t1) if last else (grid < t1))
            teval = np.unique(np.r_[t0, grid[keep], t1])
            sol = solve_ivp(f, (t0, t1), x, method=METHOD, rtol=rtol, atol=atol,
                            t_eval=teval)
            if not sol.success:
                raise RuntimeError(sol.message)
            ok = np.isin(sol.t, grid[keep])
            ts.append(sol.t[ok])
            xs.append(sol.y[:, ok])
            x = sol.y[:, -1]
        return np.concatenate(ts), np.hstack(xs), calls[0]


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
    args, rhs, watch = single_function_rhs(
        model, a=spec["a"], b=spec["b"], eta=spec["eta"], c=spec["c"], Gamma=G,
        Gamma_k=Gk, reference=spec["reference"], gain=spec["gain"],
        actuators=spec["actuators"])
    return OneFunction(args, rhs, watch, len(rhs), m)


# --------------------------------------------------------------------------
# measurement


def timed(fn, repeat):
    """Median wall time and median CPU time of this process over ``repeat`` runs."""
    walls, cpus, result = [], [], None
    for _ in range(repeat):
        start, cstart = time.perf_counter(), time.process_time()
        result = fn()
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cstart)
    return (statistics.median(walls), statistics.median(cpus)), result


def measure(spec, t_final, n_points, repeat, with_plain=True, with_numba=True):
    grid = np.linspace(0.0, t_final, n_points)
    loop = build_loop(spec)
    x0 = hf.initial_state(loop)
    rows = {}
    # the path without a compiler first, then the default one (whose plan the
    # counters below wrap); each warmed up outside the timing
    hf.simulate(loop, min(0.01, t_final), n_points=2, timeout=None, backend="python")
    hf._simulate._plan(loop, "python").jacobian(0.0, x0)  # compiled lazily

    def run_p():
        return hf.simulate(loop, t_final, n_points=n_points, method=METHOD,
                           rtol=RTOL, atol=ATOL, max_steps=10**7, timeout=None,
                           backend="python")

    (wall, cpu), resp_p = timed(run_p, repeat)
    rows["p"] = dict(wall=wall, cpu=cpu, rhs=None, jac=None)
    hf.simulate(loop, min(0.01, t_final), n_points=2, timeout=None)
    plan = loop.compiled
    counts = {"rhs": 0, "jac": 0}
    rhs0, jac0 = plan.rhs, plan.jacobian

    def rhs(t, x):
        counts["rhs"] += 1
        return rhs0(t, x)

    def jac(t, x):
        counts["jac"] += 1
        return jac0(t, x)

    plan.rhs, plan.jacobian = rhs, jac

    def run_a():
        counts.update(rhs=0, jac=0)
        return hf.simulate(loop, t_final, n_points=n_points, method=METHOD,
                           rtol=RTOL, atol=ATOL, max_steps=10**7, timeout=None)

    plan.jacobian(0.0, x0)  # compile the block Jacobians outside the timing
    (wall, cpu), resp_a = timed(run_a, repeat)
    rows["a"] = dict(wall=wall, cpu=cpu, rhs=counts["rhs"], jac=counts["jac"],
                     backend=plan.backend)
    X_a = np.asarray(resp_a.states)

    # (e) the same compiled loop and Jacobian driven by solve_ivp directly:
    # (a) - (e) is what python-control's driver adds per call (input
    # interpolation, wrappers); (e) - (c) is what the block diagram costs.
    segs = segments_for(spec["failures"], t_final)

    def run_e():
        counts.update(rhs=0, jac=0)
        x, out = x0, []
        for t0, t1, _, last in segs:
            keep = (grid >= t0) & ((grid <= t1) if last else (grid < t1))
            sol = solve_ivp(rhs, (t0, t1), x, method=METHOD, rtol=RTOL, atol=ATOL,
                            jac=jac, t_eval=np.unique(np.r_[t0, grid[keep], t1]))
            out.append(sol.y[:, np.isin(sol.t, grid[keep])])
            x = sol.y[:, -1]
        return np.hstack(out)

    (wall, cpu), X_e = timed(run_e, repeat)
    rows["e"] = dict(wall=wall, cpu=cpu, rhs=counts["rhs"], jac=counts["jac"])

    resp_b = None
    if with_plain:
        def run_b():
            return hf.simulate(loop, t_final, n_points=n_points, method=METHOD,
                               rtol=RTOL, atol=ATOL, compiled=False, max_steps=10**7,
                               timeout=None)
        (wall, cpu), resp_b = timed(run_b, max(1, repeat // 2))
        rows["b"] = dict(wall=wall, cpu=cpu, rhs=None, jac=None)

    one = one_function_for(spec)
    (wall, cpu), (t_c, X_c, calls) = timed(
        lambda: one.simulate(x0, t_final, grid, segs, "numpy"), repeat)
    rows["c"] = dict(wall=wall, cpu=cpu, rhs=calls, jac=0)
    if with_numba:
        one.jit()
        one.simulate(x0, min(0.01, t_final), np.array([0.0, min(0.01, t_final)]),
                     segments_for([None] * spec["model"].m, min(0.01, t_final)), "numba")
        (wall, cpu), (t_d, X_d, calls) = timed(
            lambda: one.simulate(x0, t_final, grid, segs, "numba"), repeat)
        rows["d"] = dict(wall=wall, cpu=cpu, rhs=calls, jac=0)
    plan.rhs, plan.jacobian = rhs0, jac0

    # Agreement: each trajectory's error against a tight-tolerance solution
    # of the one-function form, relative to each state's range. The loop's
    # hysteresis states switch fast under the high gain, so the global error
    # at rtol 1e-6 is far above 1e-6 for every method alike (about 1e-2 on
    # zeta); what matters is that the toolbox is as accurate as (c).
    _, X_ref, _ = one.simulate(x0, t_final, grid, segs, "numpy", rtol=1e-10,
                               atol=1e-12)
    span = np.max(np.abs(X_ref), axis=1, keepdims=True) + ATOL

    def err(X):
        return float(np.max(np.abs(np.asarray(X) - X_ref) / span))

    agree = {"a": err(X_a), "p": err(resp_p.states), "c": err(X_c), "e": err(X_e)}
    if resp_b is not None:
        agree["b"] = err(resp_b.states)
    if with_numba:
        agree["d"] = err(X_d)
    return rows, agree


def _numba_version():
    try:
        import numba
    except ImportError:
        return "not installed"
    return numba.__version__


def fmt_ratio(rows, num, den, key="wall"):
    if num not in rows or den not in rows:
        return "   -  "
    return f"{rows[num][key] / rows[den][key]:6.2f}"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: 1 s horizons, one repeat, no scaling plot")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--out", default="benchmarks/out")
    parser.add_argument("--no-numba", action="store_true")
    args = parser.parse_args(argv)
    t_final = 1.0 if args.quick else 10.0
    repeat = 1 if args.quick else args.repeat
    n_points = 201 if args.quick else 2001
    with_numba = not args.no_numba
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}, scipy "
          f"{scipy.__version__}, control {ct.__version__}, numba "
          f"{_numba_version()}, load average {os.getloadavg()[0]:.2f}")
    print(f"method {METHOD}, rtol {RTOL:g}, atol {ATOL:g}, horizon {t_final:g} s, "
          f"median of {repeat}\n")
    backend = "numba" if hf._codegen.numba_available() else "python"
    print(f"(a) runs the {backend!r} back end\n")
    cols = "apbcde"
    print(f"{'loop':<14}" + "".join(f"{f'({k}) s':>8}" for k in cols)
          + "".join(f"{r:>7}" for r in ("a/c", "p/c", "b/c", "a/d", "e/c"))
          + "   cpu a/c  a/d    rhs calls a/c/d  jac a   rel. error "
          + ", ".join(k for k in "apcebd"))
    specs = [paper_spec(1), paper_spec(2), paper_spec(3),
             chain_spec(3, 2, name="rho=3, m=2")]
    report, ok = [], True
    for spec in specs:
        rows, agree = measure(spec, t_final, n_points, repeat, with_numba=with_numba)
        w = "".join(f"{rows[k]['wall']:8.3f}" if k in rows else "       -" for k in cols)
        calls = "/".join(str(rows[k]["rhs"]) if k in rows else "-" for k in "acd")
        ratios = "".join(f"{fmt_ratio(rows, n, d):>7}"
                         for n, d in (("a", "c"), ("p", "c"), ("b", "c"), ("a", "d"),
                                      ("e", "c")))
        print(f"{spec['name']:<14}{w}{ratios}   {fmt_ratio(rows, 'a', 'c', 'cpu')}"
              f"{fmt_ratio(rows, 'a', 'd', 'cpu')}    {calls:<16} {rows['a']['jac']:>5}"
              f"   {', '.join(f'{agree[k]:.1e}' for k in 'apcebd' if k in agree)}")
        if agree["a"] > 10 * agree["c"] + 1e-9:
            ok = False
            print(f"  !! the toolbox's trajectory is less accurate than (c): "
                  f"{agree['a']:.3g} against {agree['c']:.3g}")
        report.append(dict(loop=spec["name"], rows=rows, agree=agree))

    if not args.quick:
        scaling = []
        print("\nscaling (chains with c_i = 1, 10 s, one failure at 2 s), wall time in s:")
        print(f"{'rho':>4}{'m':>4}{'states':>7}{'(a)':>9}{'(p)':>9}{'(c)':>9}{'(d)':>9}"
              f"{'a/c':>7}{'a/d':>7}{'p/c':>7}{'rhs a':>8}")
        cases = [(r, 2) for r in (1, 2, 3, 4)] + [(2, m) for m in (1, 4, 8)]
        for r, m in cases:
            spec = chain_spec(r, m, c=1.0)
            rows, agree = measure(spec, t_final, n_points, max(1, repeat // 2),
                                  with_plain=False, with_numba=with_numba)
            n_states = r + 2 * m + 2
            d = rows.get("d", {}).get("wall", float("nan"))
            print(f"{r:>4}{m:>4}{n_states:>7}{rows['a']['wall']:9.3f}"
                  f"{rows['p']['wall']:9.3f}{rows['c']['wall']:9.3f}{d:9.3f}"
                  f"{fmt_ratio(rows, 'a', 'c'):>7}{fmt_ratio(rows, 'a', 'd'):>7}"
                  f"{fmt_ratio(rows, 'p', 'c'):>7}{rows['a']['rhs']:>8}", flush=True)
            scaling.append(dict(rho=r, m=m, a=rows["a"]["wall"], p=rows["p"]["wall"],
                                c=rows["c"]["wall"], d=d, agree=agree))
            if agree["a"] > 10 * agree["c"] + 1e-9:
                ok = False
                print("  !! the toolbox's trajectory is less accurate than (c)")
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
        labels = {"a": f"(a) toolbox, {backend}", "p": "(p) toolbox, python",
                  "c": "(c) one numpy function", "d": "(d) one numba function"}
        for ax, key, fixed, value in ((axes[0], "rho", "m", 2), (axes[1], "m", "rho", 2)):
            sel = sorted((s for s in scaling if s[fixed] == value), key=lambda s: s[key])
            xs = [s[key] for s in sel]
            for k, style in zip("apcd", ("o-", "v-", "s--", "d:")):
                ax.semilogy(xs, [s[k] for s in sel], style, label=labels[k])
            ax.set_xlabel("relative degree rho (m = 2)" if key == "rho"
                          else "actuators m (rho = 2)")
            ax.set_ylabel("wall time for 10 s [s]")
            ax.set_xticks(xs)
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "scaling.png", dpi=120)
        report.append(dict(scaling=scaling))
    tmp = out / "results.json.tmp"
    tmp.write_text(json.dumps(report, indent=2))
    os.replace(tmp, out / "results.json")
    print(f"\nwrote {out / 'results.json'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
