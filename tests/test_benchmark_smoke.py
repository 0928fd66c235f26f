"""A fast smoke run of the simulation benchmark (timings are not checked)."""

import json
import subprocess
import sys
from pathlib import Path

import _benchmarks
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
        assert set(entry["rows"]) == set("asipbcdvwe")
        # (w) steps the same function on the same SUNDIALS as (v), from
        # compiled code instead of through scikit-sundae: the same steps
        assert entry["rows"]["w"]["rhs"] == entry["rows"]["v"]["rhs"]
        assert entry["agree"]["w"] == entry["agree"]["v"]
        # the toolbox is as accurate as the one-function right-hand side on
        # the same solver: CVODE (a, s against v), LSODA (i, p against c),
        # judged by the geometric means of the errors on the benchmark's
        # ladder of nine tolerances (one run's error is a draw on the stiff
        # loops); and (a) converges to the reference at rtol 1e-10
        accuracy = entry["accuracy"]
        for mine, theirs in (("a", "v"), ("s", "v"), ("i", "c"), ("p", "c")):
            assert len(accuracy["ladder"][mine]) == 9
            assert accuracy["ladder"][mine][4] == entry["agree"][mine]  # rtol 1e-6
            assert accuracy["typical"][mine] <= 10 * accuracy["typical"][theirs] + 1e-9
        assert accuracy["tight"] <= 1e-3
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
                 "(nu)   prediction in numpy", "k/r =", "s/c =", "k/r0 =", "s/c0 =",
                 "(r0) the same through scikit-sundae", "filter  0."):
        assert line in run.stdout, run.stdout


def test_the_benchmark_judges_accuracy_on_the_ladder_not_on_one_run():
    bench = _benchmarks.load("bench_simulation")
    assert len(bench.LADDER) == 9 and bench.LADDER[4] == 1.0

    def verdict(ladders, tight=1e-5):
        # each column's errors on the ladder, served as the runs would be:
        # a "trajectory" here is its own error, looked up by the run's rtol
        agree = {k: v[4] for k, v in ladders.items()}  # LADDER[4] is RTOL itself
        at = {f * bench.RTOL: i for i, f in enumerate(bench.LADDER)}

        def states_at(k, rtol, atol=bench.ATOL):
            return tight if rtol == bench.TIGHT[0] else ladders[k][at[rtol]]

        acc = bench.accuracy(agree, states_at, lambda error: error)
        assert acc["ladder"] == {k: ladders[k] for k in acc["ladder"]}
        return bench.less_accurate(agree, acc)

    good, bad = [0.01] * 9, [0.3] * 9
    # the rho = 4 pattern: one run at rtol 1e-6 is 25x worse, the ladders agree
    drawn = [0.004, 0.006, 0.3, 0.006, 0.287, 0.006, 0.3, 0.004, 0.01]
    floor = [0.005, 0.012, 0.012, 0.36, 0.0119, 0.005, 0.3, 0.02, 0.01]
    ok, lines = verdict({"a": drawn, "s": drawn, "v": floor, "i": good, "p": good,
                         "c": good})
    assert ok, lines
    assert [line.split(":")[0].strip() for line in lines] == ["note", "note"]
    assert "(a) 0.287 against (v) 0.0119" in lines[0]
    # a toolbox column 30x worse at every tolerance is a failure, named
    ok, lines = verdict({"a": good, "s": good, "v": good, "i": bad, "p": good, "c": good})
    assert not ok and len(lines) == 1, lines
    assert "!! the toolbox's (i) is less accurate than (c)" in lines[0]
    # and so is a default path that does not converge to the reference
    ok, lines = verdict({k: good for k in "asvipc"}, tight=0.02)
    assert not ok and "at rtol 1e-10" in lines[0], lines
