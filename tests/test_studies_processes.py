"""Sweeps as processes: kill -9, races on one folder, clusters that are not ours.

Every test starts ``hysteresis-ftc sweep`` in fresh interpreters on a
one-state loop whose runs take a known time (the ``sleepy`` metric), and
checks the folder and the processes afterwards.
"""

import json
import os
import signal
import subprocess
import time

import _sweep_helpers as H
import pandas as pd
import psutil
import pytest

pytestmark = pytest.mark.slow

VALUES = [float(v) for v in range(1, 13)]


def _start(spec, out, *args, sleep="0.4"):
    log = open(out.parent / f"{out.name}-{time.monotonic_ns()}.log", "w+")
    proc = subprocess.Popen(H.sweep_command(spec, out, *args), stdout=log,
                            stderr=subprocess.STDOUT, text=True,
                            env=H.env(SWEEP_SLEEP=sleep))
    proc.log = log
    return proc


def _output(proc):
    proc.log.seek(0)
    return proc.log.read()


def _saved_runs(out):
    """Run numbers in the folder's chunks, with repetitions."""
    return H.saved_runs(out)


def _gone(procs):
    def dead(p):
        try:
            return p.status() == psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return True
    return all(dead(p) for p in procs)


def _spec(tmp_path):
    return H.study_file(tmp_path / "tiny.toml", values=VALUES,
                        functions=["_sweep_helpers:sleepy"])


# --------------------------------------------------------------- item 7
@pytest.mark.parametrize("engine", ["joblib", "dask"])
def test_kill_9_loses_no_finished_run_and_leaves_no_worker_behind(tmp_path, engine):
    out, spec = tmp_path / "out", _spec(tmp_path)
    proc = _start(spec, out, "--engine", engine, "--workers", "2", "--batch-size", "1")
    H.wait_for(lambda: len(_saved_runs(out)) >= 3 or proc.poll() is not None, 180,
              "three saved runs")
    assert proc.poll() is None, _output(proc)
    workers = psutil.Process(proc.pid).children(recursive=True)
    assert len(workers) >= 2  # the pool (and its helpers) of this sweep
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    try:
        H.wait_for(lambda: _gone(workers), 30, "the workers to end")
    finally:
        for p in workers:  # never leave them to the next test
            try:
                p.kill()
            except psutil.NoSuchProcess:
                pass
    saved = _saved_runs(out)
    assert len(saved) == len(set(saved)) >= 3

    # the next sweep takes the killed one's lock over and makes only what is missing
    resumed = subprocess.run(H.sweep_command(spec, out, "--engine", "serial"),
                             capture_output=True, text=True, timeout=300,
                             env=H.env(SWEEP_SLEEP="0"))
    assert resumed.returncode == 0, resumed.stderr
    assert f"pid {proc.pid}" in resumed.stderr and "ended without releasing" in resumed.stderr
    meta = json.loads((out / "study.json").read_text())
    made = {r for first, last in meta["sessions"][-1]["runs"] for r in range(first, last + 1)}
    assert made == set(range(len(VALUES))) - set(saved)
    assert meta["sessions"][0]["engine"]["engine"] == engine
    table = pd.read_csv(out / "results.csv")
    assert list(table["run"]) == list(range(len(VALUES)))
    assert (table["status"] == "ok").all()


# --------------------------------------------------------------- item 3
def test_two_sweeps_racing_on_one_folder_make_every_run_once(tmp_path):
    out, spec = tmp_path / "out", _spec(tmp_path)
    a = _start(spec, out, "--engine", "serial")
    b = _start(spec, out, "--engine", "serial")
    assert a.wait(timeout=300) is not None and b.wait(timeout=300) is not None
    codes = {a.pid: a.returncode, b.pid: b.returncode}
    assert sorted(codes.values()) == [0, 2], (_output(a), _output(b))
    winner, loser = (a, b) if a.returncode == 0 else (b, a)
    assert (f"is in use by the sweep 'tiny' of pid {winner.pid} on host"
            in _output(loser))
    assert sorted(_saved_runs(out)) == list(range(len(VALUES)))  # each run once


def test_fresh_while_a_sweep_runs_is_refused_and_deletes_nothing(tmp_path):
    # deterministic by construction (issue 23, item 8): the running sweep is held
    # inside its second run (the gated metric) until the --fresh one has been refused,
    # so it cannot finish first however slow or loaded the machine is
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "tiny.toml", values=VALUES,
                        functions=["_sweep_helpers:gated"])
    gate = tmp_path / "gate"
    running = subprocess.Popen(H.sweep_command(spec, out, "--engine", "serial",
                                               "--batch-size", "1"),
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env=H.env(SWEEP_GATE=str(gate)))
    try:
        H.wait_for(lambda: (tmp_path / "gate.waiting").exists() or running.poll() is not None,
                  300, "the sweep to reach its second run")
        assert running.poll() is None, running.stdout.read()
        assert _saved_runs(out) == [0]  # the first run is saved; the second is held
        before = {p.name for p in out.rglob("*")}
        fresh = subprocess.run(H.sweep_command(spec, out, "--engine", "serial", "--fresh"),
                               capture_output=True, text=True, timeout=300, env=H.env())
        assert fresh.returncode == 2
        assert f"is in use by the sweep 'tiny' of pid {running.pid}" in fresh.stderr
        assert len(fresh.stderr.strip().splitlines()) == 1
        assert not list(out.glob("previous-*"))
        assert {p.name for p in out.rglob("*")} == before  # nothing moved or deleted
    finally:
        gate.write_text("open")
    assert running.wait(timeout=300) == 0, running.stdout.read()
    assert sorted(_saved_runs(out)) == list(range(len(VALUES)))
    assert len(pd.read_csv(out / "results.csv")) == len(VALUES)


# --------------------------------------------------------------- item 7
def test_a_given_dask_cluster_is_never_shut_down(tmp_path):
    from distributed import Client, LocalCluster

    spec = _spec(tmp_path)
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)
        address = cluster.scheduler_address
        done = subprocess.run(H.sweep_command(spec, tmp_path / "a", "--scheduler", address),
                              capture_output=True, text=True, timeout=300,
                              env=H.env(SWEEP_SLEEP="0"))
        assert done.returncode == 0, done.stderr
        killed = _start(spec, tmp_path / "b", "--scheduler", address, "--batch-size", "1")
        H.wait_for(lambda: len(_saved_runs(tmp_path / "b")) >= 2 or killed.poll() is not None,
                  120, "two saved runs")
        os.kill(killed.pid, signal.SIGKILL)
        killed.wait()
        time.sleep(2.0)  # four times the workers' watch interval, were they watched
        assert client.run(os.getpid) == pids  # the same workers, alive
        assert all(psutil.pid_exists(p) for p in pids.values())
        assert sum(client.nthreads().values()) == 2


# ------------------------------------------------------------ issue 13
def test_the_workers_started_early_are_the_ones_that_make_the_runs(tmp_path):
    # the command line starts the joblib workers before it imports the study
    # machinery; the study's engine must reuse them, not start a second pool
    spec = H.study_file(tmp_path / "tiny.toml", values=VALUES,
                        functions=["_sweep_helpers:worker_pid"])
    out = tmp_path / "out"
    done = subprocess.run(H.sweep_command(spec, out, "--engine", "joblib", "--workers", "2",
                                          "--batch-size", "1"),
                          capture_output=True, text=True, timeout=300, env=H.env())
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(out / "results.csv")
    assert (table["status"] == "ok").all()
    pids = set(table["worker_pid"].astype(int))
    assert 1 <= len(pids) <= 2, pids  # two workers at most, whoever started them
