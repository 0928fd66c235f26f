"""``hysteresis-ftc sweep`` end to end on a tiny study."""

import json
import subprocess
import sys
import textwrap

import _sweep_helpers as H
import pandas as pd
import pytest

from hysteresis_ftc.cli import main
from hysteresis_ftc.studies.sweep import _size

TINY = H.CASE1_STUDY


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
    assert "key 'simulation.t_final' must be a finite float > 0" in capsys.readouterr().err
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


# -- a newcomer's mistakes: one error line, exit 2, no traceback ------------------

def _run_cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "hysteresis_ftc.cli", *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("args, option", [
    (["reproduce", "--t-final", "-1"], "argument --t-final: must be a number > 0; got '-1'"),
    (["reproduce", "--t-final", "nan"], "argument --t-final: must be a number > 0"),
    (["reproduce", "--t-final", "ten"], "argument --t-final: must be a number > 0"),
    (["sweep", "tiny.toml", "--workers", "0"], "argument --workers: must be an integer >= 1"),
    (["sweep", "tiny.toml", "--batch-size", "-2"],
     "argument --batch-size: must be an integer >= 1"),
], ids=["t_final_negative", "t_final_nan", "t_final_text", "workers_zero", "batch_negative"])
def test_a_bad_option_value_is_one_error_line_and_exit_2(args, option):
    proc = _run_cli(*args)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith(f"hysteresis-ftc {args[0]}: error: ")
    assert option in lines[-1]


def test_reproduce_into_a_file_is_an_error_not_a_traceback(tmp_path):
    target = tmp_path / "results"
    target.write_text("not a directory")
    proc = _run_cli("reproduce", "--case", "1", "--t-final", "0.1", "--out", str(target))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == (f"hysteresis-ftc reproduce: error: argument --out: "
                                   f"{str(target)!r} is a file, not a directory")


def test_sweep_list_gives_one_line_per_builtin_study(capsys):
    from hysteresis_ftc.studies import builtin

    assert main(["sweep", "--list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1 + len(builtin.names())
    for line, (name, description) in zip(lines[1:], builtin.describe().items()):
        assert line.split()[0] == name and line.endswith(description)


def test_sweep_on_an_unknown_name_lists_the_builtin_studies(tmp_path, monkeypatch, capsys):
    from hysteresis_ftc.studies import builtin

    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "adaptation-gain"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hysteresis-ftc sweep: error: 'adaptation-gain' is neither a "
                          "study file nor a built-in study; the built-in studies are:")
    for name in builtin.names():
        assert f"\n  {name} " in err


def test_sweep_without_a_study_says_what_is_missing(capsys):
    assert main(["sweep"]) == 2
    assert "required: STUDY.toml (or --list)" in capsys.readouterr().err


def test_sweep_help_documents_the_format_and_points_to_the_docs_page():
    proc = _run_cli("sweep", "--help")
    assert proc.returncode == 0
    text = proc.stdout
    assert "docs/user_guide/study_files.rst" in text
    assert "[study]" in text and "[parameters]" in text and "--list" in text
    assert "_spec" not in text  # no private module
    from pathlib import Path

    assert (Path(__file__).parent.parent / "docs" / "user_guide" / "study_files.rst").is_file()


def test_sweep_plot_draws_every_output(tmp_path):
    import matplotlib.image

    spec = tmp_path / "tiny.toml"
    spec.write_text(TINY.replace('design = "oat"',
                                 'design = "oat"\noutputs = ["ise", "max_abs_e_final", '
                                 '"uc_peak[0]"]'))
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--engine", "serial", "--out", str(out),
                 "--no-progress"]) == 0
    height, width = matplotlib.image.imread(str(out / "plot.png")).shape[:2]
    assert width >= 1600


# -- expected failures: said in the file and in the summary line ----------------

FAILING = TINY.replace('design = "oat"', 'design = "oat"\nexpected_failures = '
                       '{ count = 1, reason = "the second run has a 1-step limit" }')
FAILING = FAILING.replace("n_points = 11", "n_points = 11\nmax_steps = 1")


def test_expected_failures_are_said_so_in_the_summary(tmp_path, capsys):
    spec = tmp_path / "failing.toml"
    spec.write_text(FAILING)
    code = main(["sweep", str(spec), "--engine", "serial", "--out", str(tmp_path / "o"),
                 "--no-progress"])
    assert code == 1  # every run failed, one was expected to: said in one line
    captured = capsys.readouterr()
    assert "tiny: 2 runs, 2 not ok (1 expected: the second run has a 1-step limit;" \
        in captured.out
    (line,) = captured.err.strip().splitlines()
    assert line.startswith("hysteresis-ftc sweep: error: every one of the 2 runs failed; "
                           "the commonest failure (2 of 2): Simulation of ")
    assert "max_steps = 1" in line
    spec.write_text(FAILING.replace("count = 1", "count = 2"))
    assert main(["sweep", str(spec), "--engine", "serial", "--out", str(tmp_path / "o2"),
                 "--no-progress"]) == 0
    assert ("tiny: 2 runs, 2 not ok, as expected (the second run has a 1-step limit)"
            in capsys.readouterr().out)


def test_expected_failures_must_say_why(tmp_path, capsys):
    spec = tmp_path / "bad.toml"
    spec.write_text(FAILING.replace('reason = "the second run has a 1-step limit"',
                                    'reason = " "'))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o")]) == 2
    assert "key 'study.expected_failures.reason' must say why" in capsys.readouterr().err


@pytest.mark.parametrize("name, count", [("actuator_lag", 2), ("gain_readings", 3)])
def test_builtin_studies_that_fail_by_design_say_so_in_their_file(name, count):
    from hysteresis_ftc.studies import builtin
    from hysteresis_ftc.studies.sweep import load_spec

    text = builtin.spec_path(name).read_text()
    assert "EXPECTED TO FAIL" in text
    spec, _ = load_spec(builtin.spec_path(name))
    assert spec["study"]["expected_failures"]["count"] == count


def test_an_interrupted_command_exits_130_without_a_traceback(monkeypatch, capsys):
    from hysteresis_ftc.cli import _reproduce as command

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(command, "run", interrupted)
    assert main(["reproduce"]) == 130
    assert capsys.readouterr().err == "hysteresis-ftc reproduce: interrupted\n"


def test_a_bad_study_file_is_one_line_even_with_the_workers_started_ahead(tmp_path):
    """The command line starts the joblib workers before it reads the study;
    an error in the file then ends it with the error alone (no warning about
    the head start's unused results, no traceback)."""
    study = tmp_path / "bad.toml"
    study.write_text('[study]\nname = "bad"\ndesign = "grid"\n[loop]\ncase = 1\n'
                     '[simulation]\nt_final = 0.1\ndriver = "cvode"\nmethod = "Radau"\n'
                     '[engine]\nname = "joblib"\nworkers = 2\n'
                     '[parameters]\n"plant.a[0]" = [2.0]\n')
    proc = _run_cli("sweep", str(study), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "key 'simulation.method'" in lines[0] and "CVODE" in lines[0]


def test_a_study_of_four_million_runs_starts_within_seconds(tmp_path, monkeypatch):
    """The line that says what the study does, the progress bar and the first
    run come within seconds, not after a list of 4,000,000 runs is made: the
    study is stopped at its first run (the metric raises KeyboardInterrupt)."""
    import contextlib
    import io
    import time

    spec = tmp_path / "big.toml"
    spec.write_text(TINY.replace('"oat"', '"grid"').replace(
        "case = 1", 'factory = "_sweep_helpers:tiny_loop"').replace(
        '"adaptation.Gamma" = [0.0005, 0.05]',
        '"controller.c[0]" = { low = 1.0, high = 3.0, num = 2000 }\n'
        '"plant.a[0]" = { low = 0.1, high = 1.0, num = 2000 }').replace(
        "[parameters]", '[metrics]\nfunctions = ["_sweep_helpers:interrupt"]\n\n[parameters]'))
    # its table would take about 19.5 GB: what this machine holds at the moment
    # must not decide whether the test runs (the refusal has its own tests)
    monkeypatch.setattr(_size, "available_memory", lambda: 64 * 10**9)
    H.INTERRUPTED.clear()
    stdout, stderr = io.StringIO(), io.StringIO()
    start = time.monotonic()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["sweep", str(spec), "--engine", "serial", "--out",
                     str(tmp_path / "out"), "--no-plot"])
    assert code == 130, stderr.getvalue()
    assert "Traceback" not in stderr.getvalue()
    assert stdout.getvalue().startswith("tiny: 4,000,000 runs of 11 points (about 9.68e+08 "
                                        "output values; ")
    assert "starting" in stdout.getvalue().splitlines()[0]
    assert "0/4000000" in stderr.getvalue()  # the progress bar, before the first run ended
    assert len(H.INTERRUPTED) == 1
    print(f"the first of 4,000,000 runs made after {H.INTERRUPTED[0] - start:.1f} s")
    assert H.INTERRUPTED[0] - start < 30, H.INTERRUPTED[0] - start  # about 2 s measured
