"""A 1000-run study through the command line against the floor, and the parallel speedup.

**The study against the floor** (the default). A one-at-a-time study of the
paper's Case 3 (``u2`` stuck at 40 from 3 s, ``u1`` at 40 % from 6 s) over
``actuator1.chi1`` in [0.5, 2], ``--runs`` runs (1000) of 10 s with 2001
output points, is run as a user runs it: ``hysteresis-ftc sweep STUDY.toml
--engine joblib --workers 2`` in a new process, so that its time holds
everything (the import, the workers' start-up, building every loop, the
metrics, the chunks, the table and the plot). The floor is the same runs
of the paper's fused right-hand side (composed from the design's equations
with ``chi1`` of the first actuator an argument, printed as straight-line
code, compiled by numba) on SUNDIALS CVODE (BDF, dense linear solver,
through scikit-sundae), spread over the same number of processes
(``concurrent.futures``, forked after the compilation), the pool's start
included; **floor-c** is the same function as a C callback on the same
SUNDIALS stepped from compiled code (as the toolbox's CVODE driver steps
it), the floor with no Python per solver call. The three are run in turn
``--rounds`` times (2), so that all see the same machine; the ratios of
each round are reported, with the load average, wall times and the CPU
time of the child processes.

**The speedup** (``--speedup``): a ``--grid``-run study (200) over the
adaptation gain and the first design gain of Case 3, serially and with
joblib, in interleaved blocks, with the machine's own ceiling (a pure-Python
loop on the same workers) and the engine's efficiency, as before. Run::

    .venv/bin/python benchmarks/bench_parallel.py [--runs 1000] [--workers 2] [--rounds 2]
    .venv/bin/python benchmarks/bench_parallel.py --speedup [--grid 200] [--blocks 4]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import math
import multiprocessing
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STUDY = """\
[study]
name = "chi1_{runs}"
description = "Case 3, one at a time over the first actuator's chi1"
design = "oat"
outputs = ["ise", "max_abs_e_final"]

[loop]
case = 3

[simulation]
t_final = {t_final}
n_points = {n_points}

[parameters]
"actuator1.chi1" = {{ low = 0.5, high = 2.0, num = {runs} }}
"""


def _children_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


# --------------------------------------------------------------------- floor
_FLOOR = {}


def _floor_setup(t_final, n_points):
    """Compile the fused right-hand side of Case 3 with chi1 of actuator 1 free."""
    import sympy as sp

    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bench_simulation as bench

    spec = bench.paper_spec(3)
    chi = sp.Symbol("chi1F")
    actuators = [dict(spec["actuators"][0], chi1=chi), dict(spec["actuators"][1])]
    model = spec["model"]
    q, m = model.q, model.m
    G = np.atleast_2d(np.asarray(spec["Gamma"], float) * np.eye(q)).tolist()
    Gk = (np.asarray(spec["Gamma_k"], float) * np.eye(m + 1)).tolist()
    args, lines, rhs, watch = bench.single_function_rhs(
        model, a=spec["a"], b=spec["b"], eta=spec["eta"], c=spec["c"], Gamma=G,
        Gamma_k=Gk, reference=spec["reference"], gain=spec["gain"], actuators=actuators)
    one = bench.OneFunction(args + [chi], lines, rhs, watch, len(rhs), m).jit()
    import hysteresis_ftc as hf

    x0 = hf.initial_state(bench.build_loop(spec))
    _FLOOR.update(one=one, x0=x0, grid=np.linspace(0.0, t_final, n_points),
                  segments=bench.segments_for(spec["failures"], t_final), t_final=t_final)
    for kind in FLOORS.values():
        _floor_runs([1.0], kind)  # compile outside the timing


#: The two floors: the fused function called back through scikit-sundae's
#: Python wrappers, and the same function as a C callback on the same
#: SUNDIALS stepped from compiled code (the path the toolbox takes).
FLOORS = {"floor": "cvode", "floor-c": "cvode-c"}


def _floor_runs(values, kind="cvode"):
    """The floor's runs for the chi1 ``values`` (in a forked worker or here)."""
    f = _FLOOR
    out = []
    for chi1 in values:
        segs = [(t0, t1, list(c) + [float(chi1)], last) for t0, t1, c, last in f["segments"]]
        t, X, calls = f["one"].simulate(f["x0"], f["t_final"], f["grid"], segs, kind)
        out.append(float(X[0, -1]))
    return out


def floor(values, workers, kind="cvode"):
    """Wall time of the floor's runs of ``values`` over ``workers`` processes."""
    start = time.perf_counter()
    parts = np.array_split(np.asarray(values), workers)
    ctx = multiprocessing.get_context("fork")
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=ctx) as pool:
        results = list(pool.map(_floor_runs, [p.tolist() for p in parts],
                                [kind] * len(parts)))
    wall = time.perf_counter() - start
    assert sum(len(r) for r in results) == len(values)
    return wall


# --------------------------------------------------------------------- study
def study(spec_path, out, workers):
    """Wall time of ``hysteresis-ftc sweep`` in a new process, and its last line."""
    exe = Path(sys.executable).with_name("hysteresis-ftc")
    command = ([str(exe)] if exe.exists() else
               [sys.executable, "-c", "import sys; from hysteresis_ftc.cli import main; "
                                      "sys.exit(main())"])
    if out.exists():
        shutil.rmtree(out)
    start = time.perf_counter()
    proc = subprocess.run(command + ["sweep", str(spec_path), "--engine", "joblib",
                                     "--workers", str(workers), "--out", str(out),
                                     "--no-progress"],
                          capture_output=True, text=True, env=dict(os.environ,
                                                                   MPLBACKEND="Agg"))
    wall = time.perf_counter() - start
    if proc.returncode:
        raise RuntimeError(proc.stdout + proc.stderr)
    return wall, proc.stdout.strip().splitlines()[-1]


def against_floor(args):
    runs, workers = args.runs, args.workers
    n_points = int(200 * args.t_final) + 1
    tmp = Path(tempfile.mkdtemp(prefix="bench-parallel-"))
    spec = tmp / "study.toml"
    spec.write_text(STUDY.format(runs=runs, t_final=args.t_final, n_points=n_points))
    print(f"{runs} runs of Case 3 ({args.t_final:g} s, {n_points} points, OAT over "
          f"actuator1.chi1 in [0.5, 2]) on {workers} workers; load average "
          f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    _floor_setup(args.t_final, n_points)
    # one study first, unmeasured: the generated module into the cache, as a
    # user's second study finds it
    study(spec, tmp / "warm", workers)
    values = np.linspace(0.5, 2.0, runs)
    ratios = {name: [] for name in FLOORS}
    for r in range(args.rounds):
        order = ("floor", "floor-c", "study")
        order = order if r % 2 == 0 else order[::-1]
        times = {}
        for which in order:
            load = os.getloadavg()[0]
            cpu0 = _children_cpu()
            if which in FLOORS:
                wall, line = floor(values, workers, FLOORS[which]), ""
            else:
                wall, line = study(spec, tmp / "out", workers)
            times[which] = (wall, _children_cpu() - cpu0, load, os.getloadavg()[0], line)
        for name in FLOORS:
            ratios[name].append(times["study"][0] / times[name][0])
        for which in ("floor", "floor-c", "study"):
            wall, cpu, l0, l1, line = times[which]
            print(f"round {r + 1} {which:>7}: {wall:6.1f} s wall, {cpu:6.1f} s CPU of the "
                  f"child processes (load {l0:.2f} -> {l1:.2f}) {line}")
        print(f"round {r + 1}: study / floor = {ratios['floor'][-1]:.2f}, "
              f"study / floor-c = {ratios['floor-c'][-1]:.2f}")
    table = tmp / "out" / "results.parquet"
    if table.exists():
        import pandas as pd

        t = pd.read_parquet(table)
        print(f"the study's table: {len(t)} rows, {int((t['status'] == 'ok').sum())} ok")
    for name in FLOORS:
        print(f"study / {name}, each round: {', '.join(f'{x:.2f}' for x in ratios[name])}")
    print(f"load average after {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    shutil.rmtree(tmp, ignore_errors=True)


# ------------------------------------------------------------------- speedup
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


def speedup(args):
    parts = studies(args.grid, args.t_final, args.blocks)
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--t-final", type=float, default=10.0)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--speedup", action="store_true",
                        help="the serial-against-joblib speedup instead")
    parser.add_argument("--grid", type=int, default=200)
    parser.add_argument("--blocks", type=int, default=4)
    args = parser.parse_args(argv)
    print(f"Python {sys.version.split()[0]}, {os.cpu_count()} cores")
    if args.speedup:
        speedup(args)
    else:
        against_floor(args)


if __name__ == "__main__":
    main()
