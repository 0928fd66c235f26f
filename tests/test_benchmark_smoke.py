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
    # exit status 1 means the toolbox's trajectory disagreed with (c)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    for loop in ("paper case 1", "paper case 2", "paper case 3", "rho=3, m=2"):
        assert loop in run.stdout
    report = json.loads((tmp_path / "results.json").read_text())
    rows = {entry["loop"]: entry for entry in report if "loop" in entry}
    for entry in rows.values():
        assert set(entry["rows"]) == {"a", "p", "b", "c", "d", "e"}
        # both back ends are as accurate as the one-function right-hand side
        assert entry["agree"]["a"] <= 10 * entry["agree"]["c"] + 1e-9
        assert entry["agree"]["p"] <= 10 * entry["agree"]["c"] + 1e-9
    assert "(a) runs the 'numba' back end" in run.stdout  # the test extra has numba
