"""A Dask cluster that goes away: unreachable, lost mid-study, without workers.

Each case is one line on stderr with exit 2, naming the scheduler and saying
that the saved runs are kept and how to resume; ``study.json`` then records
the session as interrupted. None depends on timing luck:

* nothing listens on ``tcp://127.0.0.1:1`` (a privileged port), so the
  connection is refused at once and ``--cluster-timeout`` bounds the retries;
* the scheduler and the workers are processes of the test, killed with
  SIGKILL while the sweep is held inside its second run by the ``gated``
  metric (it waits for a file the test writes): the first run is saved, the
  rest pending, whatever the machine's speed; a killed scheduler closes its
  connections, which the client sees at once;
* a cluster without a worker has none for as long as the test wants.
"""

import json
import os
import signal
import subprocess
import sys
import time

import _sweep_helpers as H
import pandas as pd
import pytest

from hysteresis_ftc.cli import main

pytestmark = pytest.mark.slow

VALUES = [float(v) for v in range(1, 7)]
_SCHEDULER = """
import asyncio
from distributed import Scheduler

async def main():
    async with Scheduler(host="127.0.0.1", port=0, dashboard_address=None) as s:
        print(s.address, flush=True)
        await s.finished()

asyncio.run(main())
"""


@pytest.fixture
def processes():
    """Start processes of the test; every one is killed at the end."""
    started = []

    def start(args, **kw):
        proc = subprocess.Popen(args, **kw)
        started.append(proc)
        return proc

    yield start
    for proc in started:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


def _scheduler(start):
    proc = start([sys.executable, "-c", _SCHEDULER], stdout=subprocess.PIPE,
                 stderr=subprocess.DEVNULL, text=True, env=H.env())
    address = proc.stdout.readline().strip()
    assert address.startswith("tcp://127.0.0.1:"), address
    return proc, address


def _worker(start, address, gate):
    return start([sys.executable, "-m", "distributed.cli.dask_worker", address,
                  "--nthreads", "1", "--nworkers", "1", "--no-nanny", "--no-dashboard"],
                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                 env=H.env(SWEEP_GATE=str(gate)))


def _sweep(start, spec, out, address, *args):
    return start(H.sweep_command(spec, out, "--scheduler", address, "--batch-size", "1",
                                 "--no-plot", *args),
                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=H.env())


def _spec(tmp_path):
    return H.study_file(tmp_path / "tiny.toml", values=VALUES,
                        functions=["_sweep_helpers:gated"])


def _held(tmp_path, sweep, out):
    """Wait until the sweep saved its first run and its second is held at the gate."""
    H.wait_for(lambda: ((tmp_path / "gate.waiting").exists() and H.saved_runs(out) == [0])
              or sweep.poll() is not None, 120, "the first run saved, the second held")
    assert sweep.poll() is None, sweep.communicate()


def _one_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hysteresis-ftc sweep: error: "), err
    return lines[0]


def _interrupted(out, reason):
    meta = json.loads((out / "study.json").read_text())
    assert meta["status"] == "interrupted"
    assert meta["sessions"][-1]["status"] == "interrupted"
    assert meta["sessions"][-1]["reason"].startswith(f"ClusterError: {reason}")
    return meta


def _resumes_with_what_is_missing(spec, out, saved):
    assert main(["sweep", str(spec), "--out", str(out), "--engine", "serial", "--no-plot",
                 "--no-progress"]) == 0
    meta = json.loads((out / "study.json").read_text())
    made = {r for a, b in meta["sessions"][-1]["runs"] for r in range(a, b + 1)}
    assert made == set(range(len(VALUES))) - set(saved)
    assert list(pd.read_csv(out / "results.csv")["run"]) == list(range(len(VALUES)))


def test_a_scheduler_that_cannot_be_reached_is_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    start = time.monotonic()
    code = main(["sweep", str(_spec(tmp_path)), "--scheduler", "tcp://127.0.0.1:1",
                 "--cluster-timeout", "1", "--out", str(out), "--no-progress"])
    took = time.monotonic() - start
    assert code == 2
    line = _one_line(capsys.readouterr().err)
    assert line.startswith("hysteresis-ftc sweep: error: The Dask scheduler "
                           "'tcp://127.0.0.1:1' cannot be reached: ")
    assert f"the 0 of {len(VALUES)} runs saved in {str(out)!r} are kept: run the same " \
           "command again once the scheduler is up to resume." in line
    assert "--out" not in line
    assert took < 20, took  # the 1 s timeout, and no 30 s default
    _interrupted(out, "The Dask scheduler 'tcp://127.0.0.1:1' cannot be reached")


def test_a_scheduler_lost_mid_study_is_one_line_and_the_saved_runs_resume(tmp_path,
                                                                          processes):
    out, spec = tmp_path / "out", _spec(tmp_path)
    scheduler, address = _scheduler(processes)
    _worker(processes, address, tmp_path / "gate")
    sweep = _sweep(processes, spec, out, address)
    _held(tmp_path, sweep, out)
    os.kill(scheduler.pid, signal.SIGKILL)
    killed = time.monotonic()
    _, err = sweep.communicate(timeout=60)
    assert time.monotonic() - killed < 15
    assert sweep.returncode == 2
    line = _one_line(err)  # none of Dask's own logged tracebacks
    assert f"The Dask scheduler {address!r} was lost during the study" in line
    assert f"the 1 of {len(VALUES)} runs saved in {str(out)!r} are kept" in line
    assert "run the same command again once the scheduler is up to resume" in line
    assert "--out" not in line and "Stream is closed" not in line
    _interrupted(out, f"The Dask scheduler {address!r} was lost")
    (tmp_path / "gate").write_text("open")
    _resumes_with_what_is_missing(spec, out, saved=[0])


def test_a_cluster_whose_workers_are_all_gone_says_so_within_its_timeout(tmp_path,
                                                                         processes):
    out, spec = tmp_path / "out", _spec(tmp_path)
    _, address = _scheduler(processes)
    worker = _worker(processes, address, tmp_path / "gate")
    sweep = _sweep(processes, spec, out, address, "--cluster-timeout", "1")
    _held(tmp_path, sweep, out)
    os.kill(worker.pid, signal.SIGKILL)  # the only worker, without a nanny to restart it
    killed = time.monotonic()
    _, err = sweep.communicate(timeout=60)
    assert time.monotonic() - killed < 15
    assert sweep.returncode == 2
    line = _one_line(err)
    assert f"The Dask scheduler {address!r} has had no worker for 1 s" in line
    assert f"the 1 of {len(VALUES)} runs saved in {str(out)!r} are kept: start workers " \
           f"for it (dask worker {address}) and run the same command again to resume " \
           "(--wait-for-workers waits for them)." in line
    _interrupted(out, f"The Dask scheduler {address!r} has had no worker")
    (tmp_path / "gate").write_text("open")
    _resumes_with_what_is_missing(spec, out, saved=[0])


def test_a_cluster_without_workers_is_waited_for_only_when_asked(tmp_path, processes):
    spec = _spec(tmp_path)
    (tmp_path / "gate").write_text("open")  # no run is held here
    _, address = _scheduler(processes)
    refused = _sweep(processes, spec, tmp_path / "a", address, "--cluster-timeout", "1")
    waiting = _sweep(processes, spec, tmp_path / "b", address, "--cluster-timeout", "1",
                     "--wait-for-workers")
    _, err = refused.communicate(timeout=60)  # (no worker exists until it has ended)
    assert refused.returncode == 2
    assert f"has had no worker for 1 s; the 0 of {len(VALUES)} runs" in _one_line(err)

    note = waiting.stderr.readline()  # said once, then it waits
    assert note.strip() == (f"hysteresis-ftc sweep: note: The Dask scheduler {address!r} "
                            "has no worker; the study waits for one (start workers with: "
                            f"dask worker {address}).")
    assert waiting.poll() is None
    _worker(processes, address, tmp_path / "gate")
    out, err = waiting.communicate(timeout=120)
    assert waiting.returncode == 0, err
    assert f"tiny: {len(VALUES)} runs, 0 not ok" in out
    assert err.strip() == ""
