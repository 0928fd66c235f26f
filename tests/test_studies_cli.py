"""``hysteresis-ftc sweep`` end to end on a tiny study."""

import json
import subprocess
import sys
import textwrap

import pandas as pd

from hysteresis_ftc.cli import main

TINY = """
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


def test_sweep_writes_the_table_the_spec_and_a_plot(tmp_path, capsys):
    spec = tmp_path / "tiny.toml"
    spec.write_text(TINY)
    out = tmp_path / "out"
    code = main(["sweep", str(spec), "--engine", "serial", "--out", str(out),
                 "--no-progress"])
    assert code == 0
    table = pd.read_csv(out / "results.csv")
    assert list(table["adaptation.Gamma"]) == [0.0005, 0.05]
    assert list(table["status"]) == ["ok", "ok"]
    meta = json.loads((out / "study.json").read_text())
    assert meta["spec"]["study"]["name"] == "tiny" and meta["status"] == "complete"
    assert (out / "plot.png").stat().st_size > 1000
    assert "tiny: 2 runs, 0 not ok" in capsys.readouterr().out


def test_sweep_refuses_a_bad_file_naming_the_key(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text(TINY.replace("t_final = 0.05", "t_final = 0"))
    code = main(["sweep", str(spec), "--out", str(tmp_path / "out")])
    assert code == 2
    assert "key 'simulation.t_final' must be a number > 0" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_sweep_runs_as_a_command(tmp_path):
    spec = tmp_path / "tiny.toml"
    spec.write_text(textwrap.dedent(TINY))
    out = tmp_path / "out"
    proc = subprocess.run(
        # one joblib worker runs in-process: the options are parsed and used, without
        # the start-up of worker processes (test_studies_engines covers those)
        [sys.executable, "-m", "hysteresis_ftc.cli", "sweep", str(spec), "--engine",
         "joblib", "--workers", "1", "--out", str(out)],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "tiny: 2 runs, 0 not ok" in proc.stdout
    assert "run" in proc.stderr  # the progress bar: runs done, failures, time left
    assert "failed=0" in proc.stderr
    assert len(pd.read_csv(out / "results.csv")) == 2


def test_sweep_takes_the_name_of_a_builtin_study(monkeypatch, tmp_path, capsys):
    from hysteresis_ftc.studies.builtin import _registry as _builtin

    spec = tmp_path / "mine.toml"
    spec.write_text(TINY.replace('name = "tiny"', 'name = "mine"'))
    monkeypatch.setattr(_builtin, "SPECS", tmp_path)
    monkeypatch.chdir(tmp_path / "..")
    code = main(["sweep", "mine", "--engine", "serial", "--out", str(tmp_path / "o"),
                 "--no-progress"])
    assert code == 0
    assert "mine: 2 runs" in capsys.readouterr().out
