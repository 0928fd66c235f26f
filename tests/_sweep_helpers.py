"""Loops and metrics that study files in the tests name (``_sweep_helpers:...``).

Importable by the worker and command-line processes the tests start: they
get ``tests/`` on ``PYTHONPATH`` (see :func:`env`).
"""

import os
import sys
import time
from pathlib import Path

import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc.studies.sweep import Loop

x1, t = sp.symbols("x1 t")
MODEL = hf.StrictFeedbackModel(x=[x1], phi=[x1], beta=[1, 1], b_sign=[1, 1], t=t)
TESTS = Path(__file__).resolve().parent

#: seconds every call of slow_d sleeps (0: none); a test may change it
SLOW = {"d": 0.0}


def tiny_loop():
    """A one-state loop that simulates in milliseconds."""
    return Loop(MODEL, a=[0.5], c=[2.0], gain={"name": "constant", "g": 1.0}, Gamma=1.0,
                Gamma_k=1.0, reference=sp.sin(t), x0=[0.3])


def slow_d(t):
    """A disturbance that is zero, and slow when ``SLOW["d"] > 0``."""
    if SLOW["d"]:
        time.sleep(SLOW["d"])
    return 0.0


def slow_loop():
    """:func:`tiny_loop` with the disturbance :func:`slow_d`."""
    return Loop(MODEL, a=[0.5], c=[2.0], gain={"name": "constant", "g": 1.0}, Gamma=1.0,
                Gamma_k=1.0, reference=sp.sin(t), x0=[0.3], d=slow_d)


def sleepy(response, params):
    """A metric that takes ``SWEEP_SLEEP`` seconds (default 0.3): runs of known length."""
    time.sleep(float(os.environ.get("SWEEP_SLEEP", "0.3")))
    return float(params["controller.c[0]"])


def gated(response, params):
    """A metric that holds its run until the test says so: a sweep open at a known point.

    In the run whose ``controller.c[0]`` is ``SWEEP_GATE_AT`` (default 2.0,
    the second of :func:`study_file`'s values), it writes the file
    ``SWEEP_GATE + ".waiting"`` (its process id) and waits until the file
    ``SWEEP_GATE`` exists; every other run, and every run without
    ``SWEEP_GATE``, passes at once. However slow the machine, the sweep is
    then held there: not a race the test may lose.
    """
    gate = os.environ.get("SWEEP_GATE")
    value = float(params["controller.c[0]"])
    if gate and value == float(os.environ.get("SWEEP_GATE_AT", "2.0")):
        Path(gate + ".waiting").write_text(str(os.getpid()))
        deadline = time.monotonic() + 600
        while not os.path.exists(gate):
            if time.monotonic() > deadline:
                raise TimeoutError("the test never opened the gate")
            time.sleep(0.02)
    return value


def interrupt(response, params):
    """A metric that stops the study at its first run, as Ctrl-C would.

    Its time (``time.monotonic()``) is kept in ``INTERRUPTED``: when the
    first run of a study had been made.
    """
    INTERRUPTED.append(time.monotonic())
    raise KeyboardInterrupt


#: the times :func:`interrupt` was called
INTERRUPTED = []


def write_arrow_chunk(path, record, rows, *, checksum=True):
    """Write ``rows`` as an Arrow chunk with the store's ``record`` (``None``: none).

    With ``checksum``, the record gets the checksum of the content written
    (as the store writes it), so that the chunk is refused, if it is, for
    what else is wrong with it; ``False`` writes ``record`` as it is.
    """
    import json

    import pyarrow as pa
    import pyarrow.ipc as ipc

    from hysteresis_ftc.studies.sweep._results import content_checksum, rows_to_arrow

    table = rows_to_arrow(rows, record or {})
    if record is None:
        table = table.replace_schema_metadata({})
    elif checksum:
        stored = json.loads(table.schema.metadata[b"hysteresis_ftc"])
        stored["checksum"] = content_checksum(table, stored)
        table = table.replace_schema_metadata({b"hysteresis_ftc": json.dumps(stored)})
    with pa.OSFile(str(path), "wb") as sink, ipc.new_file(sink, table.schema) as writer:
        writer.write_table(table)


def saved_runs(out):
    """Run numbers in the folder's chunks (either format), with repetitions."""
    from hysteresis_ftc.studies.sweep._results import read_chunk

    runs = []
    chunks = out / "chunks"
    for path in [*chunks.glob("chunk-*.arrow"), *chunks.glob("chunk-*.json")]:
        try:
            runs += [row["run"] for row in read_chunk(path)[1]]
        except Exception:  # noqa: BLE001 - a file being written: not a chunk yet
            continue
    return runs


def worker_pid(response, params):
    """A metric: the process that made the run."""
    return float(os.getpid())


def env(**extra):
    """The environment of a child process that can import this module."""
    out = dict(os.environ, MPLBACKEND="Agg", **extra)
    out["PYTHONPATH"] = os.pathsep.join(
        [str(TESTS), *filter(None, [os.environ.get("PYTHONPATH")])])
    return out


def study_file(path, *, name="tiny", factory="_sweep_helpers:tiny_loop", t_final=0.2,
               values=(1.0, 2.0, 3.0), functions=(), extra=""):
    """Write a one-at-a-time study file over ``controller.c[0]``; returns its path."""
    funcs = ", ".join(f'"{f}"' for f in functions)
    path = Path(path)
    path.write_text(
        f'[study]\nname = "{name}"\ndesign = "oat"\n\n'
        f'[loop]\nfactory = "{factory}"\n\n'
        f"[simulation]\nt_final = {t_final}\nn_points = 21\n\n"
        f"[metrics]\nfunctions = [{funcs}]\n\n"
        f'[parameters]\n"controller.c[0]" = {list(values)}\n{extra}')
    return path


#: A study file of two short runs of the paper's Case 1, varying its adaptation gain.
CASE1_STUDY = """
[study]
name = "tiny"
design = "oat"

[loop]
case = 1

[simulation]
t_final = 0.05
n_points = 11

[parameters]
"adaptation.Gamma" = [0.0005, 0.05]
"""


def wait_for(condition, timeout, what, interval=0.05):
    """Poll ``condition()`` until it is true; ``AssertionError`` after ``timeout`` s."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return
        time.sleep(interval)
    raise AssertionError(f"timed out waiting for {what}")


def sweep_command(spec, out, *args):
    """The command line of ``hysteresis-ftc sweep`` in a fresh interpreter."""
    return [sys.executable, "-m", "hysteresis_ftc.cli", "sweep", str(spec), "--out",
            str(out), "--no-progress", *args]
