"""Results: failed runs recorded, resume after an interruption, atomic files."""

import json
import os

import numpy as np
import pandas as pd
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc.studies.sweep import Grid, Loop, OneAtATime, Study, _results, read_results

x1, t = sp.symbols("x1 t")
MODEL = hf.StrictFeedbackModel(x=[x1], phi=[x1], beta=[1, 1], b_sign=[1, 1], t=t)
SHORT = dict(t_final=0.2, n_points=21)


@pytest.fixture(scope="module")
def loop():
    return Loop(MODEL, a=[0.5], c=[2.0], gain={"name": "constant", "g": 1.0}, Gamma=1.0,
                Gamma_k=1.0, reference=sp.sin(t), x0=[0.3])


CALLS = []
STOP_AT = {"value": None}


def interrupting(response, params):
    """Counts its calls; raises KeyboardInterrupt at one chosen run."""
    c = params["controller.c[0]"]
    CALLS.append(c)
    if STOP_AT["value"] is not None and c == STOP_AT["value"]:
        raise KeyboardInterrupt("simulated interruption")
    return c


def fragile(response, params):
    if params["controller.c[0]"] == 3.0:
        raise ZeroDivisionError("metric blew up")
    return 1.0


def test_a_diverging_run_is_recorded_and_the_study_carries_on(loop):
    # x' = a x + u: with a = 1000 the state leaves |x| <= 5 within milliseconds
    study = Study(loop, OneAtATime({"plant.a[0]": [0.5, 1000.0, 0.25]}),
                  solver={"timeout": 30.0, "state_bound": 5.0}, **SHORT)
    result = study.run(engine="serial", progress=False)
    assert list(result.table["status"]) == ["ok", "failed", "ok"]
    assert list(result.table["success"]) == [True, False, True]
    bad = result.table.iloc[1]
    assert "stopped at t = " in bad["message"]  # the SimulationError's own message
    assert "a state exceeded state_bound = 5" in bad["message"]
    assert bad["t_reached"] < SHORT["t_final"]
    assert np.isnan(bad["ise"])
    assert result.n_failed == 1
    assert np.all(np.isfinite(result.table["ise"][[0, 2]]))


def peak_e(response, params):
    return {"peak_e": float(np.max(np.abs(response.outputs["e"])))}


def test_a_failing_metric_function_keeps_the_run_and_its_other_metrics(loop, tmp_path):
    study = Study(loop, OneAtATime({"controller.c[0]": [2.0, 3.0]}),
                  functions=[fragile, peak_e], **SHORT)
    result = study.run(tmp_path, engine="serial", progress=False)
    table = result.table
    assert list(table["status"]) == ["ok", "ok"]  # the run itself was fine
    assert np.all(np.isfinite(table["ise"])) and np.all(np.isfinite(table["peak_e"]))
    assert table["fragile"][0] == 1.0 and np.isnan(table["fragile"][1])
    assert table["fragile_error"][0] == "" and table["peak_e_error"].tolist() == ["", ""]
    assert table["fragile_error"][1].startswith("ZeroDivisionError: metric blew up (")
    assert "metric function 'fragile': ZeroDivisionError" in table["message"][1]
    saved = pd.read_csv(tmp_path / "results.csv", keep_default_na=False)
    assert saved["fragile_error"][1].startswith("ZeroDivisionError: metric blew up")
    assert saved["ise"].astype(float).notna().all()


def test_an_interrupted_study_resumes_without_redoing_finished_runs(loop, tmp_path):
    values = [1.0, 2.0, 3.0, 4.0, 5.0]
    study = Study(loop, OneAtATime({"controller.c[0]": values}), functions=[interrupting],
                  **SHORT)
    out = tmp_path / "study"
    CALLS.clear()
    STOP_AT["value"] = 4.0
    with pytest.raises(KeyboardInterrupt, match="simulated interruption"):
        study.run(out, engine="serial", batch_size=1, progress=False)
    assert CALLS == [1.0, 2.0, 3.0, 4.0]
    # three finished runs are on disk, each chunk a whole Arrow file; no table yet
    chunks = sorted((out / "chunks").glob("chunk-*.arrow"))
    assert len(chunks) == 3
    assert [_results.read_chunk(p)[1][0]["controller.c[0]"] for p in chunks] == \
        [1.0, 2.0, 3.0]
    assert not (out / "results.csv").exists() and not (out / "results.parquet").exists()
    meta = json.loads((out / "study.json").read_text())
    assert meta["status"] == "interrupted"  # not "running": this session ended
    assert meta["sessions"][-1]["status"] == "interrupted"
    assert meta["sessions"][-1]["reason"] == "KeyboardInterrupt: simulated interruption"

    CALLS.clear()
    STOP_AT["value"] = None
    resumed = study.run(out, engine="serial", batch_size=1, progress=False)
    assert CALLS == [4.0, 5.0]
    fresh = study.run(engine="serial", progress=False)
    metric_cols = [c for c in fresh.table.columns if c not in ("wall_s",)]
    pd.testing.assert_frame_equal(resumed.table[metric_cols], fresh.table[metric_cols])
    saved = pd.read_csv(out / "results.csv", keep_default_na=False, na_values=[""])
    np.testing.assert_array_equal(saved["ise"], resumed.table["ise"])
    columnar = read_results(out)
    np.testing.assert_array_equal(columnar["ise"], resumed.table["ise"])
    assert list(columnar.columns) == list(resumed.table.columns)
    meta = json.loads((out / "study.json").read_text())
    assert meta["status"] == "complete"
    assert meta["version"] == hf.__version__
    assert meta["spec"]["parameters"] == {"controller.c[0]": values}

    CALLS.clear()  # a third call has nothing left to do
    study.run(out, engine="serial", progress=False)
    assert CALLS == []


def test_a_directory_of_another_study_is_refused(loop, tmp_path):
    Study(loop, OneAtATime({"controller.c[0]": [2.0]}), **SHORT).run(
        tmp_path, engine="serial", progress=False)
    other = Study(loop, OneAtATime({"controller.c[0]": [3.0]}), **SHORT)
    with pytest.raises(ValueError, match="holds the results of a different study"):
        other.run(tmp_path, engine="serial", progress=False)


def test_a_crash_while_writing_leaves_the_old_file_whole(tmp_path, monkeypatch):
    path = tmp_path / "results.csv"
    _results.write_atomic(path, "old,complete\n")

    def crash(fd):
        raise OSError("disk gone")

    monkeypatch.setattr(os, "fsync", crash)
    with pytest.raises(OSError, match="disk gone"):
        _results.write_atomic(path, "new,half" * 1000)
    assert path.read_text() == "old,complete\n"
    assert [p.name for p in tmp_path.iterdir()] == ["results.csv"]


def test_the_table_is_tidy(loop):
    result = Study(loop, Grid({"controller.c[0]": [1.0, 2.0], "plant.a[0]": [0.1, 0.2]}),
                   **SHORT).run(engine="serial", progress=False)
    t = result.table
    assert list(t["run"]) == [0, 1, 2, 3]
    assert list(t.columns[:4]) == ["run", "group", "controller.c[0]", "plant.a[0]"]
    assert list(t.columns[-5:]) == ["success", "status", "message", "t_reached", "wall_s"]
    for col in ("ise", "max_abs_e_final", "uc_peak[0]", "uc_tv[1]", "a_hat_final[0]",
                "k_hat_final[2]"):
        assert col in t
    assert (t["wall_s"] > 0).all()


def test_read_results_refuses_in_one_line_and_a_second_run_writes_the_table_again(
        loop, tmp_path):
    from hysteresis_ftc.errors import ParameterTypeError
    from hysteresis_ftc.studies.sweep import StudyFolderError

    with pytest.raises(ParameterTypeError, match="'out_dir' parameter of read_results"):
        read_results(5)
    with pytest.raises(StudyFolderError, match="does not exist"):
        read_results(tmp_path / "nowhere")
    with pytest.raises(StudyFolderError, match="holds no results.parquet"):
        read_results(tmp_path)
    study = Study(loop, OneAtATime({"controller.c[0]": [2.0, 3.0]}), **SHORT)
    first = study.run(tmp_path, engine="serial", progress=False).table
    (tmp_path / "results.parquet").write_bytes(b"not parquet")  # bit rot of the table
    with pytest.raises(StudyFolderError, match="cannot be read") as info:
        read_results(tmp_path)
    assert "\n" not in str(info.value) and "cannot be read (ArrowInvalid: " in str(info.value)
    assert "run the study again with this folder" in str(info.value)
    study.run(tmp_path, engine="serial", progress=False)  # as the message says
    cols = [c for c in first.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(read_results(tmp_path)[cols], first[cols])
