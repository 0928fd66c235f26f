"""Parallel speedup of a 200-run study: serial against joblib, in one run.

The study is a 20 x 10 grid over the adaptation gain and the first design
gain of the paper's Case 3 (``u2`` stuck at 40, ``u1`` at 40 %
effectiveness), with the failure instants at 30 % and 60 % of the
``--t-final`` seconds of each run (3 s and 6 s, the paper's, for the default
10 s) so that every run crosses both.

The machine is shared, and its speed changes within a minute as other jobs
start and stop. So the 200 runs are cut into ``--blocks`` blocks that are run
both ways, interleaved (serial then joblib, joblib then serial, ...), and the
speedup is the sum of the serial times over the sum of the joblib times. The
joblib workers are started once before the blocks; that start-up (importing
the package and each worker's first-run set-up) is timed on its own and
reported both ways: speedup with and without it.

Also printed: the machine's own ceiling at the start (the speedup of a
pure-Python CPU loop on the same number of workers, which a study cannot
beat), the engine efficiency (time inside runs over workers x wall time: what
batching, pickling and scheduling leave to the runs), and a check that the
serial and parallel tables agree (except wall times). Run::

    .venv/bin/python benchmarks/bench_parallel.py [--runs 200] [--workers 2] [--t-final 10]
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np


def studies(runs, t_final, blocks):
    """``blocks`` studies that together make the ``runs``-run grid."""
    from hysteresis_ftc.studies.sweep import Grid, Loop, Study

    n_c = 10
    gammas = list(np.geomspace(5e-4, 5e-1, math.ceil(runs / n_c)))
    loop = Loop.paper(3).fix({"failure2.at": 0.3 * t_final, "failure1.at": 0.6 * t_final})
    out = []
    for part in np.array_split(np.arange(len(gammas)), blocks):
        design = Grid({"adaptation.Gamma": [gammas[i] for i in part],
                       "controller.c[0]": list(np.linspace(30.0, 75.0, n_c))})
        out.append(Study(loop, design, t_final=t_final, n_points=int(100 * t_final) + 1,
                         name="bench_parallel"))
    return out


def _spin(n):
    s = 0
    for i in range(n):
        s += i * i
    return s


def ceiling(workers, n=10_000_000, tasks=4):
    """Speedup of ``tasks`` pure-Python CPU loops on ``workers`` joblib workers."""
    from joblib import Parallel, delayed

    Parallel(n_jobs=workers)(delayed(_spin)(10) for _ in range(workers))  # start them
    start = time.perf_counter()
    Parallel(n_jobs=workers)(delayed(_spin)(n) for _ in range(tasks))
    parallel = time.perf_counter() - start
    start = time.perf_counter()
    for _ in range(tasks):
        _spin(n)
    return (time.perf_counter() - start) / parallel


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--t-final", type=float, default=10.0)
    parser.add_argument("--blocks", type=int, default=4)
    args = parser.parse_args(argv)

    parts = studies(args.runs, args.t_final, args.blocks)
    n_runs = sum(len(s.runs()) for s in parts)
    print(f"{n_runs} runs of Case 3, {args.t_final:g} s each, in {len(parts)} interleaved "
          f"blocks; load average before: {os.getloadavg()}")
    print(f"machine ceiling now (pure-Python loop on {args.workers} workers): "
          f"{ceiling(args.workers):.2f}x")

    # start the workers and let each do its first-run set-up: the cold cost
    from joblib import Parallel, delayed

    from hysteresis_ftc.studies.sweep import evaluate_run

    warm = parts[0]
    start = time.perf_counter()
    Parallel(n_jobs=args.workers)(
        delayed(evaluate_run)(warm.loop, {}, t_final=0.01, n_points=2, solver={})
        for _ in range(2 * args.workers))
    startup = time.perf_counter() - start
    print(f"worker start-up (import, first-run set-up): {startup:.1f} s")

    totals = {"serial": 0.0, "joblib": 0.0}
    busy = {"serial": 0.0, "joblib": 0.0}
    same = True
    for i, s in enumerate(parts):
        order = ("serial", "joblib") if i % 2 == 0 else ("joblib", "serial")
        tables = {}
        for engine in order:
            t0 = time.perf_counter()
            result = s.run(engine=engine, workers=args.workers if engine == "joblib" else None,
                           progress=False)
            dt = time.perf_counter() - t0
            totals[engine] += dt
            busy[engine] += result.table["wall_s"].sum()
            tables[engine] = result.table.drop(columns=["wall_s"])
            failed = result.n_failed
        same &= tables["serial"].equals(tables["joblib"])
        print(f"block {i + 1}: {len(s.runs())} runs, serial then joblib times so far "
              f"{totals['serial']:.1f} s / {totals['joblib']:.1f} s ({failed} not ok)")
    eff = busy["joblib"] / (args.workers * totals["joblib"])
    print(f"serial {totals['serial']:.1f} s (mean run {busy['serial'] / n_runs:.3f} s); "
          f"joblib on {args.workers} workers {totals['joblib']:.1f} s (mean run "
          f"{busy['joblib'] / n_runs:.3f} s, engine efficiency {eff:.1%})")
    print(f"speedup, workers already up: {totals['serial'] / totals['joblib']:.2f}x; "
          f"including their start-up: {totals['serial'] / (totals['joblib'] + startup):.2f}x; "
          f"same tables: {same}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
