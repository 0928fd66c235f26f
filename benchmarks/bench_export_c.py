"""The exported C controller: against one written by hand, and at rho = 2 .. 6.

Run ``python benchmarks/bench_export_c.py`` (``--quick`` for rho <= 3 and
fewer repeats, ``--floors`` to add the single-precision study, several
minutes; ``--out DIR`` writes ``results.json``). It prints:

generated against hand-written
    The paper's controller (Section 5, the values (26), Ts = 1 ms) exported
    by :func:`hysteresis_ftc.codegen.export_c` and written by hand in
    ``benchmarks/hand_controller.c``, in double and in single precision: the
    host's time per step, both measured side by side in one C driver
    (``clock_gettime``, the two loops interleaved, median of the repeats;
    the ratio is what counts on a shared machine), their agreement, and
    their size on a Cortex-M4F (``arm-none-eabi-gcc -mcpu=cortex-m4 -mthumb
    -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os``, single precision): text of the
    object (``arm-none-eabi-size``; libm's functions are not counted) and
    the step's stack (``-fstack-usage``).
the chains
    The ``chain`` plant of ``bench_build.py`` (the Performance page) at
    rho = 2 .. 6: the program's length, the Cortex-M4F text and stack in
    single precision, the host's time per step in double.
``--floors``
    Processor in the loop (``simulate_sampled(..., computer=)``) on Cases
    1-3 over 10 s: the tracking floors and the estimates' changes of the
    double controller, the single-precision one (compensated sums, as
    exported) and a single-precision one with plain sums; and how far below
    a float's resolution the increments of the estimates are.

Timings are for reading, not for pass/fail: the machine is shared.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CORTEX_M4F = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-Os"]
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]

#: The timing driver: the same measured signals for both steps (near the
#: reference's derivatives, so the error coordinates stay small), each pass
#: from the initial estimates; the two loops alternate.
DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "controller.h"
#ifdef WITH_HAND
#include "hand_controller.h"
#endif

#define STEPS %(steps)d
#define REPEATS %(repeats)d
static controller_real X[STEPS][CONTROLLER_N_X];
static volatile double sink;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* one pass of STEPS steps from the initial estimates: its time in s */
static double time_generated(void)
{
    controller_state s;
    controller_real u[CONTROLLER_N_U];
    double acc = 0.0, t0;
    long k;
    controller_init(&s);
    t0 = now();
    for (k = 0; k < STEPS; ++k) {
        controller_step(&s, k * CONTROLLER_TS, X[k], u);
        acc += (double)u[0];
    }
    t0 = now() - t0;
    sink = acc;
    return t0;
}

static double time_hand(void)
{
#ifdef WITH_HAND
    hand_state h;
    hand_real v[2];
    double acc = 0.0, t0;
    long k;
    hand_init(&h);
    t0 = now();
    for (k = 0; k < STEPS; ++k) {
        hand_step(&h, k * CONTROLLER_TS, X[k], v);
        acc += (double)v[0];
    }
    t0 = now() - t0;
    sink = acc;
    return t0;
#else
    return 0.0;
#endif
}

int main(void)
{
    double tg[REPEATS], th[REPEATS];
    long k;
    int i, r;
    for (k = 0; k < STEPS; ++k) {
        const double t = k * CONTROLLER_TS;
        for (i = 0; i < CONTROLLER_N_X; ++i)
            X[k][i] = (controller_real)(i < %(rho)d ?
                pow(3.0, i) * sin(3.0 * t + i * 1.5707963267948966) + 1e-3 : 0.1);
#ifdef WITH_HAND
        /* the paper's: z1 = z2 = 1e-3 at a_hat = 1.5, c1 = 60, (5)-(6) */
        X[k][1] = (controller_real)(3.0 * cos(3.0 * t) - 60e-3
                                    - (1.0 + X[k][0] * X[k][0]) * 1.5 + 1e-3);
#endif
    }
    time_generated();  /* warm up */
    time_hand();
    for (r = 0; r < REPEATS; ++r) {  /* side by side, in alternating order */
        if (r %% 2) {
            th[r] = time_hand();
            tg[r] = time_generated();
        } else {
            tg[r] = time_generated();
            th[r] = time_hand();
        }
    }
    qsort(tg, REPEATS, sizeof(double), cmp);
    qsort(th, REPEATS, sizeof(double), cmp);
    printf("{\"generated_ns\": %%.6g, \"hand_ns\": %%.6g, "
           "\"generated_min_ns\": %%.6g, \"hand_min_ns\": %%.6g}\n",
           1e9 * tg[REPEATS / 2] / STEPS, 1e9 * th[REPEATS / 2] / STEPS,
           1e9 * tg[0] / STEPS, 1e9 * th[0] / STEPS);
    return 0;
}
"""

#: The two steps on the same signals for 10^5 steps (100 s) near the
#: reference (z = 1e-3): the final estimates and the sum of the commands.
AGREE = r"""
#include <math.h>
#include <stdio.h>
#include "controller.h"
#include "hand_controller.h"
int main(void)
{
    controller_state s;
    hand_state h;
    controller_real x[2], u[2], a[1], kk[3];
    hand_real v[2];
    double su = 0.0, sv = 0.0;
    long k;
    controller_init(&s);
    hand_init(&h);
    for (k = 0; k < 100000; ++k) {
        const double t = k * CONTROLLER_TS;
        const double x1 = sin(3.0 * t) + 1e-3;   /* z1 = z2 = 1e-3 at a_hat = 1.5 */
        x[0] = (controller_real)x1;
        x[1] = (controller_real)(3.0 * cos(3.0 * t) - 60e-3 - (1.0 + x1 * x1) * 1.5 + 1e-3);
        controller_step(&s, t, x, u);
        hand_step(&h, t, x, v);
        su += (double)u[0] + (double)u[1];
        sv += (double)v[0] + (double)v[1];
    }
    controller_estimates(&s, a, kk);
    printf("%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
           (double)a[0], (double)h.a_hat, (double)kk[0], (double)h.k_hat[0],
           (double)kk[1], (double)h.k_hat[1], (double)kk[2], (double)h.k_hat[2], su, sv);
    return 0;
}
"""


def _run(cmd, **kwargs):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kwargs)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))}\n{proc.stdout}\n{proc.stderr}")
    return proc.stdout


def _flags(precision):
    return STRICT + (["-Wdouble-promotion"] if precision == "float" else [])


def host_times(export, work, *, rho, steps, repeats, hand=False):
    """ns per step of the exported step (and of the hand-written one)."""
    cc = shutil.which("cc") or shutil.which("gcc")
    work.mkdir(parents=True, exist_ok=True)
    main = work / "driver.c"
    main.write_text(DRIVER % dict(steps=steps, repeats=repeats, rho=rho))
    defs = (["-DWITH_HAND"] + (["-DHAND_FLOAT"] if export.precision == "float" else [])
            if hand else [])
    objs = []
    sources = [export.source] + ([HERE / "hand_controller.c"] if hand else [])
    for src in sources:  # one object each: nothing inlined across them
        obj = work / (Path(src).stem + ".o")
        _run([cc, *_flags(export.precision), "-O2", *defs, "-I", export.directory,
              "-I", HERE, "-c", src, "-o", obj])
        objs.append(obj)
    _run([cc, "-std=c99", "-O2", *defs, "-I", export.directory, "-I", HERE, main, *objs,
          "-lm", "-o", work / "driver"])
    return json.loads(_run([work / "driver"]))


def final_values(export, work):
    """The estimates after 100 s (10^5 steps near the reference, z = 1e-3) and
    the sum of the commands: ``(generated, hand)``, each an array."""
    cc = shutil.which("cc") or shutil.which("gcc")
    work.mkdir(parents=True, exist_ok=True)
    main = work / "agree.c"
    main.write_text(AGREE)
    defs = ["-DHAND_FLOAT"] if export.precision == "float" else []
    _run([cc, "-std=c99", "-O2", *defs, "-I", export.directory, "-I", HERE, main,
          export.source, HERE / "hand_controller.c", "-lm", "-o", work / "agree"])
    v = np.array(_run([work / "agree"]).split(), float).reshape(-1, 2)
    return v[:, 0], v[:, 1]


def _off(values, reference):
    return float(np.max(np.abs(values - reference) / np.abs(reference)))


def m4f(source, work, *, defines=(), include=()):
    """(text bytes, stack bytes of each function) on a Cortex-M4F, single precision."""
    gcc, size = shutil.which("arm-none-eabi-gcc"), shutil.which("arm-none-eabi-size")
    if gcc is None or size is None:
        return None, {}
    work.mkdir(parents=True, exist_ok=True)
    obj = work / (Path(source).stem + ".o")
    _run([gcc, *CORTEX_M4F, *_flags("float"), *defines,
          *[f"-I{d}" for d in include], "-fstack-usage", "-c", source, "-o", obj], cwd=work)
    text = int(_run([size, obj]).splitlines()[1].split()[0])
    usage = obj.with_suffix(".su").read_text()
    stack = {m.group(1): int(m.group(2))
             for m in re.finditer(r":(\w+)\s+(\d+)\s+\w+", usage)}
    return text, stack


def compare_with_hand(out, repeats):
    from hysteresis_ftc.codegen import export_c
    from hysteresis_ftc.systems import paper

    loop = paper.closed_loop_case(1)
    rows, finals = {}, {}
    for precision in ("double", "float"):
        export = export_c(loop, out / f"paper_{precision}", Ts=1e-3, precision=precision)
        times = host_times(export, out / f"time_{precision}", rho=2, steps=100_000,
                           repeats=repeats, hand=True)
        finals[precision] = final_values(export, out / f"agree_{precision}")
        rows[precision] = dict(times, ratio=times["generated_ns"] / times["hand_ns"],
                               ratio_min=times["generated_min_ns"] / times["hand_min_ns"])
    reference = finals["double"][0]
    for precision in ("double", "float"):
        rows[precision]["generated_off"] = _off(finals[precision][0], reference)
        rows[precision]["hand_off"] = _off(finals[precision][1], reference)
    export = export_c(loop, out / "paper_m4f", Ts=1e-3, precision="float")
    gen_text, gen_stack = m4f(export.source, out / "m4f_generated")
    hand_text, hand_stack = m4f(HERE / "hand_controller.c", out / "m4f_hand",
                                defines=["-DHAND_FLOAT"], include=[HERE])
    rows["m4f"] = dict(generated_text=gen_text, hand_text=hand_text,
                       generated_stack=gen_stack.get("controller_step"),
                       hand_stack=hand_stack.get("hand_step"))
    print("\nThe paper's controller, generated against written by hand (Ts = 1 ms, (26)):")
    print(f"{'':8s} {'generated ns/step':>18s} {'hand ns/step':>13s} {'ratio':>6s} "
          f"{'(of minima)':>11s}   after 100 s, off the double generated step by")
    for precision in ("double", "float"):
        r = rows[precision]
        print(f"{precision:8s} {r['generated_ns']:18.1f} {r['hand_ns']:13.1f} "
              f"{r['ratio']:6.2f} {r['ratio_min']:11.2f}   {r['generated_off']:.1e} "
              f"(generated), {r['hand_off']:.1e} (by hand)")
    m = rows["m4f"]
    if m["generated_text"] is not None:
        print(f"Cortex-M4F, -Os, single precision: text {m['generated_text']} B generated, "
              f"{m['hand_text']} B by hand; stack of the step {m['generated_stack']} B "
              f"generated, {m['hand_stack']} B by hand")
    return rows


def chains(out, rhos, repeats):
    sys.path.insert(0, str(HERE))
    from bench_build import chain_model

    from hysteresis_ftc.codegen import export_c
    from hysteresis_ftc.systems import closed_loop

    rows = []
    print("\nThe chain plant of bench_build.py (q = 1, m = 2), exported at Ts = 1 ms:")
    print(f"{'rho':>4s} {'assignments':>12s} {'M4F text B':>11s} {'M4F stack B':>12s} "
          f"{'host ns/step (double)':>22s}")
    for rho in rhos:
        loop = closed_loop(chain_model(rho), a=[0.5], b=[1.0, 0.8], iss="off")
        single = export_c(loop, out / f"chain{rho}_float", Ts=1e-3, precision="float")
        double = export_c(loop, out / f"chain{rho}_double", Ts=1e-3)
        text, stack = m4f(single.source, out / f"chain{rho}_m4f")
        times = host_times(double, out / f"chain{rho}_time", rho=rho, steps=50_000,
                           repeats=repeats)
        row = dict(rho=rho, assignments=len(double.step.program), m4f_text=text,
                   m4f_stack=stack.get("controller_step"), host_ns=times["generated_ns"])
        rows.append(row)
        print(f"{rho:4d} {row['assignments']:12d} {text or 0:11d} "
              f"{row['m4f_stack'] or 0:12d} {row['host_ns']:22.1f}", flush=True)
    return rows


def floors(out, t_final=10.0):
    from hysteresis_ftc.codegen import export_c
    from hysteresis_ftc.sensing import simulate_sampled
    from hysteresis_ftc.systems import paper

    rows = []
    estimates = ("a_hat[0]", "k_hat[0]", "k_hat[1]", "k_hat[2]")
    print(f"\nSingle precision in the loop (Cases 1-3, {t_final:g} s, Ts = 1 ms, lag 1 ms):")
    for case in (1, 2, 3):
        loop = paper.closed_loop_case(case, lag=1e-3)
        double = export_c(loop, out / f"floors{case}_double", Ts=1e-3)
        single = export_c(loop, out / f"floors{case}_float", Ts=1e-3, precision="float")
        plain = export_c(loop, out / f"floors{case}_plain", Ts=1e-3, precision="float",
                         compensated=False)
        runs = {"double": double, "float": single, "float, plain sums": plain}
        res = {k: simulate_sampled(loop, t_final, Ts=1e-3, computer=v)
               for k, v in runs.items()}
        ref = res["double"]
        windows = [(0.5, 3.0), (3.5, 6.0), (6.5, t_final)]
        row = dict(case=case, floors={}, changes={}, increments={})
        for name, r in res.items():
            row["floors"][name] = [float(np.max(np.abs(r.outputs["e"][(r.time >= a)
                                                                     & (r.time <= b)])))
                                   for a, b in windows]
            row["changes"][name] = {s: float(r.outputs[s][-1] - r.outputs[s][0])
                                    for s in estimates}
        for s in estimates:
            v = np.asarray(ref.outputs[s])
            ulp = np.spacing(np.abs(v[:-1]).astype(np.float32)).astype(float)
            steps = np.abs(np.diff(v)) / ulp
            row["increments"][s] = dict(
                median_ulp=float(np.median(steps)),
                below_half_ulp=float(np.mean(steps < 0.5)),
                median_relative=float(np.median(np.abs(np.diff(v))
                                                / np.maximum(np.abs(v[:-1]), 1e-300))))
        rows.append(row)
        print(f"Case {case}: max|e| on " + ", ".join(f"[{a:g}, {b:g}]" for a, b in windows))
        for name, fl in row["floors"].items():
            print(f"  {name:18s} " + "  ".join(f"{f:.6e}" for f in fl))
        for s in estimates:
            ch, inc = row["changes"], row["increments"][s]
            err = {k: abs(ch[k][s] - ch["double"][s]) / abs(ch["double"][s])
                   for k in ("float", "float, plain sums")}
            print(f"  {s}: per period a median {inc['median_relative']:.2g} of itself "
                  f"({inc['median_ulp']:.3g} float ulp; {100 * inc['below_half_ulp']:.1f} % "
                  f"below half an ulp); change over {t_final:g} s off double's by "
                  f"{err['float']:.1e} (compensated), {err['float, plain sums']:.1e} (plain)")
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="rho <= 3, 5 repeats")
    parser.add_argument("--floors", action="store_true",
                        help="add the single-precision study in the loop (minutes)")
    parser.add_argument("--out", type=Path, default=None, help="write results.json here")
    args = parser.parse_args(argv)
    repeats = 5 if args.quick else 41
    print(f"load average at the start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        report = dict(hand=compare_with_hand(work, repeats),
                      chains=chains(work, [2, 3] if args.quick else [2, 3, 4, 5, 6],
                                    repeats))
        if args.floors:
            report["floors"] = floors(work)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "results.json").write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
