"""The paper's design against dynamic surface and command-filtered backstepping on chains.

Run ``python benchmarks/bench_filtered_designs.py`` (``--rho 4`` for a
subset, ``--quick`` for a 2 s horizon). On the chain plant of the gallery
(``benchmarks/bench_build.py``'s ``chain``: ``q = 1``, ``m = 2``,
``phi_1 = x1^2 / (1 + x1^2)``, ``phi_i = sin(x_(i-1)) x_i / 3``, ``beta =
[1 + x1^2 / 2, 2 + cos x1]``) at relative degree 4, 5 and 6, with ``a =
0.5``, ``b = [1, 0.8]``, ``c_i = 2``, ``Gamma = 1``, ``Gamma_k = 0.1``, the
second actuator stuck at 0.2 from 4 s, the plant at rest at ``t = 0`` and
the references ``sin 3t`` (``closed_loop``'s default) and ``sin(t) / 2``, it
runs for 10 s:

* the paper's design (:func:`~hysteresis_ftc.blocks.backstepping_controller`);
* dynamic surface control with the filter constants ``tau`` of ``--tau``;
* command-filtered backstepping with the natural frequencies of ``--omega``
  (``zeta = 1``).

Each run is a new process with an empty cache directory
(``$HYSTERESIS_FTC_CACHE_DIR``), which times, after the package import:

build
    ``closed_loop(...)`` with the controller block: the design's derivation
    and the blocks;
first run
    the first ``simulate`` (CVODE): the loop's code generated and compiled
    by numba, then integrated;
run
    a second ``simulate`` of a fresh loop of the same structure: the
    integration alone.

It prints, per run, whether the loop ran the 10 s (else where and why it
stopped: ``max_steps`` is CVODE's step limit of 50 000), the error floor
(max ``|e|`` over the last second), and the three times (wall, with the
load average beside them: the machine is shared, read the times as
magnitudes). ``--out`` writes the rows as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

REFERENCES = ("sin 3t", "sin(t)/2")


def loop(rho, reference, design, value):
    """The closed loop of one case."""
    import sympy as sp
    from bench_build import chain_model

    from hysteresis_ftc import blocks
    from hysteresis_ftc.failures import Stuck
    from hysteresis_ftc.systems import closed_loop

    model = chain_model(rho)
    t = model.t
    common = dict(c=[2.0] * rho, Gamma=1.0)
    if design == "paper":
        ctrl = blocks.backstepping_controller(model, **common)
    elif design == "dynamic_surface":
        ctrl = blocks.dynamic_surface_controller(model, **common, tau=value)
    else:
        ctrl = blocks.command_filtered_controller(model, **common, omega=value, zeta=1.0)
    y_r = sp.sin(3 * t) if reference == "sin 3t" else sp.sin(t) / 2
    return closed_loop(model, a=[0.5], b=[1.0, 0.8], controller=ctrl, Gamma_k=0.1,
                       reference=y_r, iss="off", failures=[None, Stuck(at=4.0, value=0.2)])


def child(rho, reference, design, value, t_final):
    """Time the phases in this (new) process; print one JSON line."""
    import bench_build  # noqa: F401  (the imports are not counted)
    import numpy as np

    import hysteresis_ftc as hf
    import hysteresis_ftc.blocks  # noqa: F401
    import hysteresis_ftc.systems  # noqa: F401

    row = dict(rho=rho, reference=reference, design=design, value=value)
    w0 = time.perf_counter()
    first = loop(rho, reference, design, value)
    row["build"] = time.perf_counter() - w0
    for name, system in (("first_run", first),
                         ("run", loop(rho, reference, design, value))):
        w0 = time.perf_counter()
        try:
            r = hf.simulate(system, t_final, n_points=int(100 * t_final) + 1)
            e = np.abs(np.asarray(r.outputs["e"]))
            row.update(ran=True, t_reached=float(r.time[-1]),
                       floor=float(e[r.time >= t_final - 1.0].max()))
        except hf.SimulationError as exc:
            row.update(ran=False, t_reached=float(exc.t_reached), reason=exc.reason)
        row[name] = time.perf_counter() - w0
    print("RESULT " + json.dumps(row), flush=True)


def run_child(rho, reference, design, value, t_final, timeout):
    with tempfile.TemporaryDirectory(prefix="hftc-bench-") as cache:
        env = dict(os.environ, HYSTERESIS_FTC_CACHE_DIR=cache, MPLBACKEND="Agg")
        cmd = [sys.executable, __file__, "--child", str(rho), reference, design,
               str(value), str(t_final)]
        load = os.getloadavg()[0]
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                                 env=env, cwd=ROOT)
        except subprocess.TimeoutExpired:
            return dict(rho=rho, reference=reference, design=design, value=value,
                        timeout=timeout, load=load)
    for line in out.stdout.splitlines():
        if line.startswith("RESULT "):
            return dict(json.loads(line[7:]), load=load)
    raise RuntimeError(f"child failed:\n{out.stdout[-2000:]}\n{out.stderr[-4000:]}")


def describe(row):
    if "timeout" in row:
        return f"no result within {row['timeout']:.0f} s"
    if row["ran"]:
        return f"runs, floor {row['floor']:.2e}"
    return f"stops at t = {row['t_reached']:.2f} s ({row['reason']})"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child", nargs=5, metavar=("RHO", "REF", "DESIGN", "VALUE", "T"))
    ap.add_argument("--rho", type=int, nargs="*", default=[4, 5, 6])
    ap.add_argument("--tau", type=float, nargs="*", default=[0.01, 0.05, 0.1])
    ap.add_argument("--omega", type=float, nargs="*", default=[20.0, 50.0, 100.0])
    ap.add_argument("--no-paper", action="store_true",
                    help="leave out the paper's design (to run the filtered ones apart)")
    ap.add_argument("--quick", action="store_true", help="a 2 s horizon")
    ap.add_argument("--timeout", type=float, default=1200.0)
    ap.add_argument("--out", default=None, help="write the rows to this JSON file")
    args = ap.parse_args(argv)
    if args.child:
        rho, reference, design, value, t_final = args.child
        child(int(rho), reference, design, float(value), float(t_final))
        return 0
    t_final = 2.0 if args.quick else 10.0
    cases = (([] if args.no_paper else [("paper", 0.0)])
             + [("dynamic_surface", v) for v in args.tau]
             + [("command_filtered", v) for v in args.omega])
    rows = []
    print(f"{'rho':>3}  {'reference':<9} {'design':<27} {'result':<34} "
          f"{'build':>6} {'1st run':>8} {'run':>7}  load")
    for rho in args.rho:
        for reference in REFERENCES:
            for design, value in cases:
                row = run_child(rho, reference, design, value, t_final, args.timeout)
                rows.append(row)
                label = design if design == "paper" else (
                    f"{design} tau={value:g}" if design == "dynamic_surface"
                    else f"{design} omega={value:g}")
                times = ("" if "timeout" in row else
                         f"{row['build']:6.2f} {row['first_run']:8.1f} {row['run']:7.1f}")
                print(f"{rho:>3}  {reference:<9} {label:<27} {describe(row):<34} "
                      f"{times}  {row['load']:.1f}", flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
