"""Compilers and emulators for the tests of the exported C.

Under CI (``CI=true``) a missing tool fails its test: ``scripts/setup-and-test``
installs them (gcc, clang, arm-linux-gnueabihf-gcc, qemu-arm,
arm-none-eabi-gcc with newlib, cmake). Elsewhere the test skips, saying which
tool is missing.
"""

from __future__ import annotations

import shutil
import subprocess

from _required import missing

#: What every build of the exported code must pass.
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
#: Cortex-M4F, single precision, as the issue measures it.
CORTEX_M4F = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-Os"]


def need(tool):
    """The path of ``tool``; fails under CI, skips elsewhere, when it is missing."""
    path = shutil.which(tool)
    if path is None:
        missing(f"{tool} is not installed (scripts/setup-and-test installs it when it "
                "runs as root)")
    return path


def run(cmd, **kwargs):
    """Run ``cmd``; a failure shows its output."""
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kwargs)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))}\n{proc.stdout}\n{proc.stderr}"
    return proc


def precision_flags(precision):
    """``-Wdouble-promotion`` in single precision: a stray double is an error."""
    return STRICT + (["-Wdouble-promotion"] if precision == "float" else [])
