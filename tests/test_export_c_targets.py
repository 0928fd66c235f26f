"""The exported controller on targets other than this machine.

* ARM Linux: the same code cross-compiled with ``arm-linux-gnueabihf-gcc``
  and run under ``qemu-arm`` gives the host's numbers (the estimates and
  the commands after 10^6 steps, to 1e-12).
* Cortex-M4F, single precision (``arm-none-eabi-gcc -mcpu=cortex-m4
  -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os``): the step of the
  paper's controller fits the issue's budget of 4 KB of text and 512 bytes
  of stack (``arm-none-eabi-size``, ``-fstack-usage``), and a program calling
  it links against newlib's libm.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from _c_tools import CORTEX_M4F, need, precision_flags, run

from hysteresis_ftc.codegen import export_c
from hysteresis_ftc.systems import paper

STEPS = 1_000_000

#: A driver: the controller in the loop around the plant (25) with ideal
#: actuators (u = uc, theta = 2), integrated by forward Euler in 2 sub-steps of
#: each period under the held command, for STEPS periods; then the estimates,
#: the last command and the sum of all commands in hexadecimal (exact).
DRIVER = """\
#include <math.h>
#include <stdio.h>
#include "controller.h"

int main(void)
{
    controller_state s;
    controller_real x[CONTROLLER_N_X], u[CONTROLLER_N_U];
    controller_real a_hat[CONTROLLER_N_A_HAT], k_hat[CONTROLLER_N_K_HAT];
    double x1 = 0.3, x2 = 0.0, total = 0.0;
    const double h = CONTROLLER_TS / 2.0;
    long k;
    int i, j, bad = 0;
    controller_init(&s);
    for (k = 0; k < %(steps)d; ++k) {
        x[0] = (controller_real)x1;
        x[1] = (controller_real)x2;
        bad += controller_step(&s, k * CONTROLLER_TS, x, u) != CONTROLLER_OK;
        for (i = 0; i < CONTROLLER_N_U; ++i) total += (double)u[i];
        for (j = 0; j < 2; ++j) {
            const double dx1 = x2 + 2.0 * (1.0 + x1 * x1);
            const double dx2 = 2.0 * (1.0 + sin(x1)) + (1.9 + 0.1 * sin(x1)) * (double)u[0]
                + exp(x1) * (double)u[1];
            x1 += h * dx1;
            x2 += h * dx2;
        }
    }
    controller_estimates(&s, a_hat, k_hat);
    printf("%%d\\n%%a\\n%%a\\n", bad, x1, x2);
    for (i = 0; i < CONTROLLER_N_A_HAT; ++i) printf("%%a\\n", (double)a_hat[i]);
    for (i = 0; i < CONTROLLER_N_K_HAT; ++i) printf("%%a\\n", (double)k_hat[i]);
    for (i = 0; i < CONTROLLER_N_U; ++i) printf("%%a\\n", (double)u[i]);
    printf("%%a\\n", total);
    return 0;
}
"""


def _numbers(text):
    bad, *values = text.split()
    return int(bad), np.array([float.fromhex(v) for v in values])


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    loop = paper.closed_loop_case(1)
    return {p: export_c(loop, tmp_path_factory.mktemp(p), Ts=1e-3, precision=p)
            for p in ("double", "float")}


def test_arm_linux_under_qemu_gives_the_hosts_numbers(exports, tmp_path):
    cc, arm_cc, qemu = need("gcc"), need("arm-linux-gnueabihf-gcc"), need("qemu-arm")
    export = exports["double"]
    main = tmp_path / "main.c"
    main.write_text(DRIVER % {"steps": STEPS})
    flags = [*precision_flags("double"), "-O2", "-I", export.directory]
    run([cc, *flags, main, export.source, "-lm", "-o", tmp_path / "host"])
    run([arm_cc, *flags, "-static", main, export.source, "-lm", "-o", tmp_path / "arm"])
    bad_host, host = _numbers(run([tmp_path / "host"]).stdout)
    bad_arm, arm = _numbers(run([qemu, tmp_path / "arm"], timeout=120).stdout)
    assert bad_host == bad_arm == 0
    assert np.all(np.isfinite(host))
    # the estimates moved, and every number agrees (measured: to 1e-15)
    assert np.all(np.abs(host[2:6] - np.array([1.5, 0.4, 0.0, 0.0])) > 1e-6)
    np.testing.assert_allclose(arm, host, rtol=1e-12, atol=0)


def _m4f_object(export, tmp_path):
    gcc, size = need("arm-none-eabi-gcc"), need("arm-none-eabi-size")
    obj = tmp_path / "controller.o"
    run([gcc, *CORTEX_M4F, *precision_flags("float"), "-fstack-usage",
         "-c", export.source, "-o", obj], cwd=tmp_path)
    text = int(run([size, obj]).stdout.splitlines()[1].split()[0])
    usage = (tmp_path / "controller.su").read_text()
    stack = {m.group(1): int(m.group(2)) for m in
             re.finditer(r":(\w+)\s+(\d+)\s+\w+", usage)}
    return text, stack


def test_cortex_m4f_single_precision_step_fits_4_kb_and_512_bytes_of_stack(exports,
                                                                           tmp_path):
    text, stack = _m4f_object(exports["float"], tmp_path)
    print(f"\nCortex-M4F, -Os, single precision: text {text} B, stack of "
          f"controller_step {stack['controller_step']} B")
    assert set(stack) == {"controller_init", "controller_step", "controller_estimates",
                          "controller_errors"}
    assert text <= 4096
    assert stack["controller_step"] <= 512
    assert all(v == 0 or v <= 512 for v in stack.values())


def test_cortex_m4f_program_links_with_newlib(exports, tmp_path):
    gcc = need("arm-none-eabi-gcc")
    export = exports["float"]
    main = tmp_path / "main.c"
    main.write_text("""\
#include "controller.h"
static controller_state s;
int main(void)
{
    controller_real x[CONTROLLER_N_X] = {0.3f, 0.0f}, u[CONTROLLER_N_U];
    int k, bad = 0;
    controller_init(&s);
    for (k = 0; k < 1000; ++k) bad += controller_step(&s, k * CONTROLLER_TS, x, u);
    return bad;
}
""")
    run([gcc, *CORTEX_M4F, *precision_flags("float"), "--specs=nosys.specs",
         "-I", export.directory, main, export.source, "-lm", "-o", tmp_path / "m4f.elf"])
    assert (tmp_path / "m4f.elf").stat().st_size > 0


@pytest.mark.slow
def test_the_benchmark_runs_and_reports(tmp_path):
    # a quick run of benchmarks/bench_export_c.py: its tables, and the hand
    # written step computing what the generated one does (timings unchecked)
    import json
    import subprocess
    import sys
    from pathlib import Path

    need("gcc")
    need("arm-none-eabi-gcc")
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run([sys.executable, str(root / "benchmarks" / "bench_export_c.py"),
                           "--quick", "--out", str(tmp_path)], capture_output=True,
                          text=True, timeout=600, cwd=root)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "generated against written by hand" in proc.stdout
    report = json.loads((tmp_path / "results.json").read_text())
    assert report["hand"]["double"]["generated_off"] == 0.0
    assert report["hand"]["double"]["hand_off"] < 1e-12
    assert report["hand"]["m4f"]["generated_text"] <= 4096
    assert [row["rho"] for row in report["chains"]] == [2, 3]
