"""Parallel speedup of a 200-run study: serial against joblib, in one run.

The study is a 20 x 10 grid over the adaptation gain and the first design
gain of the paper's Case 3 (``u2`` stuck at 40, ``u1`` at 40 %
effectiveness), with the failure instants at 30 % and 60 % of the
``--t-final`` seconds of each run (3 s and 6 s, the paper's, for the default
10 s) so that every run crosses both. It is run three times in this one
process, with the same batches:

1. serially;
2. with joblib on ``--workers`` processes, cold: the time includes starting
   the workers, importing the package in them and their first-run set-up;
3. with joblib again, warm: the worker processes (loky reuses them) are
   already up, which is what every study after the first one in a session
   sees.

The speedups are serial time / parallel time; the tables of the three runs
must agree (except wall times), which is checked. The engine efficiency is
the time spent inside runs over workers x wall time: what the study's own
machinery (batching, pickling, scheduling, start-up) leaves to the runs. Run::

    .venv/bin/python benchmarks/bench_parallel.py [--runs 200] [--workers 2] [--t-final 10]

On a shared machine the ratio depends on what else runs: it prints the load
average before and after, and first measures the machine's own ceiling, the
speedup of a pure-Python CPU loop on the same number of joblib workers; a
study cannot beat that ceiling.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np


def study(runs, t_final):
    from hysteresis_ftc.studies.sweep import Grid, Loop, Study

    n_c = 10
    n_g = math.ceil(runs / n_c)
    design = Grid({"adaptation.Gamma": list(np.geomspace(5e-4, 5e-1, n_g)),
                   "controller.c[0]": list(np.linspace(30.0, 75.0, n_c))})
    loop = Loop.paper(3).fix({"failure2.at": 0.3 * t_final, "failure1.at": 0.6 * t_final})
    s = Study(loop, design, t_final=t_final, n_points=int(100 * t_final) + 1,
              name="bench_parallel")
    assert len(s.runs()) >= runs
    return s


def _spin(n):
    s = 0
    for i in range(n):
        s += i * i
    return s


def ceiling(workers, n=10_000_000, tasks=4):
    """Speedup of ``tasks`` pure-Python CPU loops on ``workers`` joblib workers."""
    from joblib import Parallel, delayed

    start = time.perf_counter()
    for _ in range(tasks):
        _spin(n)
    serial = time.perf_counter() - start
    Parallel(n_jobs=workers)(delayed(_spin)(10) for _ in range(workers))  # start them
    start = time.perf_counter()
    Parallel(n_jobs=workers)(delayed(_spin)(n) for _ in range(tasks))
    return serial / (time.perf_counter() - start)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--t-final", type=float, default=10.0)
    parser.add_argument("--progress", action="store_true")
    args = parser.parse_args(argv)

    s = study(args.runs, args.t_final)
    print(f"{len(s.runs())} runs of Case 3, {args.t_final:g} s each; "
          f"load average before: {os.getloadavg()}")
    print(f"machine ceiling (pure-Python loop on {args.workers} workers): "
          f"{ceiling(args.workers):.2f}x")
    times, tables = {}, {}
    for label, engine, workers in (("serial", "serial", None),
                                   ("joblib cold", "joblib", args.workers),
                                   ("joblib warm", "joblib", args.workers)):
        start = time.perf_counter()
        result = s.run(engine=engine, workers=workers, progress=args.progress)
        times[label] = time.perf_counter() - start
        tables[label] = result.table.drop(columns=["wall_s"])
        busy = result.table["wall_s"].sum()
        n = 1 if workers is None else workers
        print(f"{label:12s}: {times[label]:7.1f} s  "
              f"({result.n_failed} runs not ok, mean run {result.table['wall_s'].mean():.3f} s, "
              f"engine efficiency {busy / (n * times[label]):.1%})")
    for label in ("joblib cold", "joblib warm"):
        same = tables[label].equals(tables["serial"])
        print(f"speedup {label} / serial on {args.workers} workers: "
              f"{times['serial'] / times[label]:.2f}x  (same table as serial: {same})")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
