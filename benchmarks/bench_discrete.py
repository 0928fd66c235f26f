"""Discrete time at compiled speed: fixed steps and sampled-data loops.

Run ``python benchmarks/bench_discrete.py`` (``--quick`` for a smoke run).
In one process and one run, interleaved, with the medians of ``--repeat``
repeats, it times:

(r) the paper's Case 1 on the default path (``studies.paper.run_case``:
    the generated loop on CVODE), 10 s, the reference of both tables;
(k) the pure-sign baseline of ``controller_comparison`` (K0 = 50, 1 ms lag)
    on the fixed-step RK4 with ``h = 1e-5`` (10^6 steps), 10 s:
    ``simulate(method="RK4")``, one call of the loop module's compiled
    kernel per segment;
(f) the same steps by :class:`~hysteresis_ftc.simulation.FixedStepRK4`
    under ``solve_ivp`` (the path before the kernel, still the path of the
    ``"python"`` back end), over ``--short`` s and scaled to 10 s;
(r0) the same on CVODE through scikit-sundae's ``solve``, which calls the
    loop back through Python (the default path before CVODE was stepped
    from compiled code, the reference the targets were set against);
(c) the continuous Case 3 with a 1 ms lag (``simulate``, CVODE), 10 s;
(c0) the same through scikit-sundae's ``solve``;
(s) ``simulate_sampled`` of Case 3 (Ts = 1 ms, no noise), 10 s: the
    compiled sampled-data engine;
(p) the same on the interpreted computer (the controller block evaluated
    through python-control, ``solve_ivp`` a period), over ``--short`` s and
    scaled;
(su), (pu) Case 3 sampled with the unscented Kalman filter feeding back
    its estimate (``y`` measured): the compiled module once a period with
    the filter between, and the interpreted computer, both over
    ``--filtered`` s and scaled (the filters' work changes along a run: a
    detector drops hypotheses once a failure is confirmed);
(sd), (pd) the same with the multiple-model failure detector as a monitor
    beside the loop (every state fed back);
(nu), (nd) the compiled rows with the filters' plant prediction in numpy
    (``DiscreteModel.compiled = False``): what its compiled loop buys.

For (su) to (pd) the filter's own time is measured inside the run (every
call of the filter's block, its correction and its prediction, timed) and
printed per period beside the loop's (the rest of the run).

It prints the ratios the targets are about (k/r, s/c, and k/r0, s/c0
against the references of the time they were set) and checks that the
compiled paths reproduce the interpreted ones (the largest difference of
the recorded signals, relative to their size).

``--study`` instead times the built-in sampled-data study
(``studies.builtin.sampled_data.run``, every state fed back: four sample
periods by three noise levels, 2 s each) on the compiled engine and on the
interpreted computer, one after the other, and prints its throughput and
whether the two tables agree.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.sensing import _sampled, failure_detector, simulate_sampled, ukf_estimator
from hysteresis_ftc.simulation.drivers import cvode, rk4
from hysteresis_ftc.studies import paper as studies_paper
from hysteresis_ftc.systems import paper

LAG, TS = 1e-3, 1e-3


def sign_loop():
    """The pure-sign baseline of ``controller_comparison``."""
    ctrl = blocks.sign_robust_controller(paper.model(), c=[60.0, 60.0], Gamma=0.0005,
                                         K0=50.0, hysteresis_bound=1.0)
    return paper.closed_loop_case(1, controller=ctrl, lag=LAG)


def _timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w, time.process_time() - c, out


def interleaved(methods, repeat):
    """Median wall and CPU time of each method, the repeats taken in turn."""
    walls = {k: [] for k in methods}
    cpus = {k: [] for k in methods}
    outs = {}
    for _ in range(repeat):
        for k, fn in methods.items():
            w, c, outs[k] = _timed(fn)
            walls[k].append(w)
            cpus[k].append(c)
    return ({k: statistics.median(v) for k, v in walls.items()},
            {k: statistics.median(v) for k, v in cpus.items()}, outs)


class FilterClock:
    """The time spent in the filters' blocks during a run (every call of
    ``_Run.digital``, through which a run calls its estimator and monitor)."""

    def __init__(self):
        self.total = 0.0

    def __enter__(self):
        self.real = real = _sampled._Run.digital

        def timed(run, *args):
            start = time.perf_counter()
            try:
                return real(run, *args)
            finally:
                self.total += time.perf_counter() - start

        _sampled._Run.digital = timed
        self.total = 0.0
        return self

    def __exit__(self, *exc):
        _sampled._Run.digital = self.real


def _load():
    return os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3


def study_throughput(t_final):
    """The sampled-data study's runs a second, compiled and interpreted."""
    from hysteresis_ftc.studies.builtin import sampled_data

    kw = dict(case=1, t_final=t_final, configurations=("state",))
    sampled_data.run(**kw, periods=(1e-3,), noise_levels=(0.0,))  # compiled, loaded
    tables = {}
    for name in ("compiled", "interpreted"):
        real = _sampled._compiled_engine
        if name == "interpreted":
            _sampled._compiled_engine = lambda loop, Ts: None
        try:
            w, c, result = _timed(lambda: sampled_data.run(**kw))
        finally:
            _sampled._compiled_engine = real
        tables[name] = result.table
        runs = len(result.table)
        print(f"  {name:<12} {runs} runs of {t_final:g} s in {w:8.2f} s wall "
              f"[{c:7.2f} s CPU]: {runs / w:7.2f} runs/s "
              f"({runs * t_final / w:8.1f} simulated s a second)", flush=True)
    a, b = (tables[k].drop(columns="wall_s").select_dtypes("number").to_numpy(float)
            for k in ("compiled", "interpreted"))
    diff = np.nanmax(np.abs(a - b) / (np.abs(b) + 1e-12))
    print(f"  largest relative difference of the two tables: {diff:.1e}")
    return diff


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="1 s horizons, one repeat")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--short", type=float, default=0.2,
                        help="horizon of the interpreted paths, scaled to the full one")
    parser.add_argument("--study", action="store_true",
                        help="the sampled-data study's throughput instead")
    parser.add_argument("--filtered", type=float, default=1.0,
                        help="horizon of the runs with a filter, scaled to the full one")
    args = parser.parse_args(argv)
    if args.study:
        print(f"load average at the start: {' '.join(f'{v:.2f}' for v in _load())}")
        print("the built-in sampled-data study, every state fed back (Case 1):")
        diff = study_throughput(1.0 if args.quick else 2.0)
        print(f"load average at the end: {' '.join(f'{v:.2f}' for v in _load())}")
        return 0 if diff < 1e-6 else 1
    T = 1.0 if args.quick else 10.0
    repeat = 1 if args.quick else args.repeat
    short = min(args.short, T)
    scale = T / short
    filtered = min(args.filtered, T)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, numba backend: {hf.codegen.numba_available()}")
    print(f"load average at the start: {' '.join(f'{v:.2f}' for v in _load())}")
    print(f"horizon {T:g} s (interpreted paths over {short:g} s, scaled by {scale:g}), "
          f"median of {repeat} (interleaved)\n")

    sign = sign_loop()
    case3 = paper.closed_loop_case(3, lag=LAG)
    rk4_kw = dict(method="RK4", max_step=1e-5, max_steps=1_100_000, n_points=1001)

    def python_rk4(t_final):
        real = rk4.Rk4Driver._kernel
        rk4.Rk4Driver._kernel = staticmethod(lambda run: None)
        try:
            return hf.simulate(sign, t_final, **rk4_kw)
        finally:
            rk4.Rk4Driver._kernel = staticmethod(real)

    def interpreted(t_final, **kw):
        real = _sampled._compiled_engine
        _sampled._compiled_engine = lambda loop, Ts: None
        try:
            return simulate_sampled(case3, t_final, Ts=TS, **kw)
        finally:
            _sampled._compiled_engine = real

    model = paper.model()
    ukf = ukf_estimator(model, Ts=TS, lag=LAG)
    imm = failure_detector(model, Ts=TS, lag=LAG)
    filter_s = {}

    def with_filter(key, run, t_final, **kw):
        with FilterClock() as clock:
            out = run(t_final, **kw)
        filter_s.setdefault(key, []).append(clock.total)
        return out

    def compiled(t_final, **kw):
        return simulate_sampled(case3, t_final, Ts=TS, **kw)

    def numpy_prediction(t_final, **kw):
        models = [block.updfcn.__self__.dm for block in kw.values()]
        for dm in models:
            dm.compiled = False
        try:
            return compiled(t_final, **kw)
        finally:
            for dm in models:
                dm.compiled = True

    def through_sksundae(run):
        cvode.DIRECT = False
        try:
            return run()
        finally:
            cvode.DIRECT = True

    methods = {
        "r": lambda: studies_paper.run_case(1, t_final=T),
        "r0": lambda: through_sksundae(lambda: studies_paper.run_case(1, t_final=T)),
        "c0": lambda: through_sksundae(
            lambda: hf.simulate(case3, T, n_points=int(T / TS) + 1)),
        "k": lambda: hf.simulate(sign, T, **rk4_kw),
        "f": lambda: python_rk4(short),
        "c": lambda: hf.simulate(case3, T, n_points=int(T / TS) + 1),
        "s": lambda: simulate_sampled(case3, T, Ts=TS),
        "p": lambda: interpreted(short),
        "su": lambda: with_filter("su", compiled, filtered, estimator=ukf),
        "pu": lambda: with_filter("pu", interpreted, filtered, estimator=ukf),
        "sd": lambda: with_filter("sd", compiled, filtered, monitor=imm),
        "pd": lambda: with_filter("pd", interpreted, filtered, monitor=imm),
        "nu": lambda: with_filter("nu", numpy_prediction, filtered, estimator=ukf),
        "nd": lambda: with_filter("nd", numpy_prediction, filtered, monitor=imm),
    }
    for fn in methods.values():  # compiled and cached, outside the timings
        fn()
    filter_s.clear()
    wall, cpu, outs = interleaved(methods, repeat)
    own = {k: statistics.median(v) for k, v in filter_s.items()}
    for k in ("f", "p"):
        wall[k] *= scale
        cpu[k] *= scale
    for k in own:
        wall[k] *= T / filtered
        cpu[k] *= T / filtered
        own[k] *= T / filtered

    # the compiled paths against the interpreted ones, over the short horizon
    fk, ff = hf.simulate(sign, short, **rk4_kw), outs["f"]
    rk4_diff = np.max(np.abs(fk.states - ff.states)) / np.max(np.abs(ff.states))
    sk, sp = simulate_sampled(case3, short, Ts=TS), outs["p"]
    sampled_diff = np.max(np.abs(sk.outputs - sp.outputs)) / np.max(np.abs(sp.outputs))
    filter_diff = max(_difference(outs[a], outs[b])
                      for a, b in (("su", "pu"), ("sd", "pd"), ("su", "nu"), ("sd", "nd")))

    print("fixed-step RK4, pure sign (h = 1e-5, 10^6 steps / 10 s), wall [CPU] in s:")
    print(f"  (r) paper Case 1, default path     {wall['r']:9.3f} [{cpu['r']:8.3f}]")
    print(f"  (r0) the same through scikit-sundae{wall['r0']:9.3f} [{cpu['r0']:8.3f}]")
    print(f"  (k) compiled RK4 kernel            {wall['k']:9.3f} [{cpu['k']:8.3f}]"
          f"   k/r = {wall['k'] / wall['r']:6.1f}x, k/r0 = {wall['k'] / wall['r0']:6.1f}x "
          f"(target <= 40x), {1e6 * wall['k'] / (T / 1e-5):.2f} us a step")
    print(f"  (f) FixedStepRK4 under solve_ivp   {wall['f']:9.3f} [{cpu['f']:8.3f}]"
          f"   f/r = {wall['f'] / wall['r']:6.1f}x, f/k = {wall['f'] / wall['k']:6.1f}x")
    print(f"      largest state difference k - f over {short:g} s: {rk4_diff:.1e} "
          "(relative)\n")
    print("sampled data, Case 3 (Ts = 1 ms, lag 1 ms, no noise), wall [CPU] in s:")
    print(f"  (c) continuous loop, simulate      {wall['c']:9.3f} [{cpu['c']:8.3f}]")
    print(f"  (c0) the same through scikit-sundae{wall['c0']:9.3f} [{cpu['c0']:8.3f}]")
    print(f"  (s) compiled engine                {wall['s']:9.3f} [{cpu['s']:8.3f}]"
          f"   s/c = {wall['s'] / wall['c']:6.2f}x, s/c0 = {wall['s'] / wall['c0']:6.2f}x "
          f"(target <= 2x), {1e6 * wall['s'] * TS / T:.1f} us a period")
    print(f"  (p) interpreted computer           {wall['p']:9.3f} [{cpu['p']:8.3f}]"
          f"   p/c = {wall['p'] / wall['c']:6.1f}x, p/s = {wall['p'] / wall['s']:6.1f}x")
    print(f"      largest output difference s - p over {short:g} s: {sampled_diff:.1e} "
          "(relative)\n")
    print(f"with a filter (no noise; over {filtered:g} s, scaled), wall [CPU] in s; per "
          "period, in ms, the filter's own time and the loop's (the rest):")
    for k, name in (("su", "UKF estimator, compiled"), ("pu", "UKF estimator, interpreted"),
                    ("nu", "  prediction in numpy"),
                    ("sd", "IMM monitor, compiled"), ("pd", "IMM monitor, interpreted"),
                    ("nd", "  prediction in numpy")):
        period = 1e3 * TS / T
        print(f"  ({k}) {name:<27}{wall[k]:9.3f} [{cpu[k]:8.3f}]   "
              f"filter {own[k] * period:6.3f}  loop {(wall[k] - own[k]) * period:6.3f}"
              f"   {k}/c = {wall[k] / wall['c']:6.1f}x")
    for a, b in (("su", "pu"), ("sd", "pd"), ("su", "nu"), ("sd", "nd")):
        print(f"      ({b})/({a}): the run {wall[b] / wall[a]:5.1f}x, the loop "
              f"{(wall[b] - own[b]) / (wall[a] - own[a]):5.1f}x, the filter "
              f"{own[b] / own[a]:5.2f}x")
    print(f"      largest output difference of (su) with (pu) and (nu), (sd) with (pd) "
          f"and (nd) over {filtered:g} s: "
          f"{filter_diff:.1e} (relative to each signal's size)")
    print(f"\nload average at the end: {' '.join(f'{v:.2f}' for v in _load())}")
    return 0 if rk4_diff < 1e-9 and sampled_diff < 1e-8 and filter_diff < 1e-8 else 1


def _difference(a, b):
    """The largest difference of two records, relative to each signal's size
    (a detector's NaNs, where it has nothing to say, compared as equal)."""
    x, y = np.asarray(a.outputs), np.asarray(b.outputs)
    if not np.array_equal(np.isnan(x), np.isnan(y)):
        return np.inf
    scale = np.max(np.nan_to_num(np.abs(y)), axis=1, keepdims=True) + 1.0
    return float(np.max(np.nan_to_num(np.abs(x - y)) / scale))


if __name__ == "__main__":
    sys.exit(main())
