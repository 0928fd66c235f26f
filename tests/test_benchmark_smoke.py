"""A fast smoke run of the simulation benchmark (timings are not checked)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_benchmark_quick_run_agrees_and_reports(tmp_path):
    run = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_simulation.py"), "--quick",
         "--out", str(tmp_path)], capture_output=True, text=True, timeout=900,
        cwd=ROOT)
    # exit status 1 means a toolbox trajectory disagreed with the one-function
    # right-hand side on the same solver
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    for loop in ("paper case 1", "paper case 2", "paper case 3", "rho=3, m=2"):
        assert loop in run.stdout
    report = json.loads((tmp_path / "results.json").read_text())
    rows = {entry["loop"]: entry for entry in report if "loop" in entry}
    for entry in rows.values():
        assert set(entry["rows"]) == set("asipbcdve")
        # the toolbox is as accurate as the one-function right-hand side on
        # the same solver: CVODE (a, s against v), LSODA (i, p against c)
        for mine, theirs in (("a", "v"), ("s", "v"), ("i", "c"), ("p", "c")):
            assert entry["agree"][mine] <= 10 * entry["agree"][theirs] + 1e-9
        assert entry["rows"]["a"]["driver"] == "cvode"
        assert entry["rows"]["i"]["driver"] == "input_output_response"
    assert "(a) runs the 'numba' back end" in run.stdout  # the test extra has numba
    assert "load average at the start" in run.stdout


@pytest.mark.slow
def test_discrete_benchmark_quick_run_agrees_and_reports():
    # exit status 1: the compiled RK4 kernel or the compiled sampled-data
    # engine disagreed with the interpreted path it replaces
    run = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_discrete.py"), "--quick",
         "--short", "0.02", "--filtered", "0.05"], capture_output=True, text=True,
        timeout=900, cwd=ROOT)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    for line in ("(k) compiled RK4 kernel", "(f) FixedStepRK4 under solve_ivp",
                 "(s) compiled engine", "(p) interpreted computer",
                 "(su) UKF estimator, compiled", "(pu) UKF estimator, interpreted",
                 "(sd) IMM monitor, compiled", "(pd) IMM monitor, interpreted",
                 "(nu)   prediction in numpy", "k/r =", "s/c =", "filter  0."):
        assert line in run.stdout, run.stdout
