"""The output folder of a study: nothing finished is lost, nothing foreign mixed in.

Each test drives the command line (``hysteresis_ftc.cli.main``) or
:meth:`Study.run` on a real folder; the processes, kills and races are in
``test_studies_processes.py``.
"""

import errno
import hashlib
import json
import os
import re
import socket
import stat
import subprocess
import sys

import _sweep_helpers as H
import pandas as pd
import pytest

from hysteresis_ftc.cli import main
from hysteresis_ftc.studies.sweep import OneAtATime, Study, load_study, read_results
from hysteresis_ftc.studies.sweep._lock import LOCK_NAME
from hysteresis_ftc.studies.sweep._results import ForeignResultsError, StudyFolderError, read_chunk

SHORT = dict(t_final=0.2, n_points=21)


def _snapshot(folder):
    """Every file under ``folder`` (the lock aside): relative path -> content hash."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != LOCK_NAME}


def _sweep(spec, out, *args):
    return main(["sweep", str(spec), "--engine", "serial", "--out", str(out),
                 "--no-progress", *args])


def _one_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("hysteresis-ftc sweep: error: ")
    return lines[0]


# --------------------------------------------------------------- item 1
@pytest.mark.parametrize("damage", ["missing", "truncated"])
def test_without_study_json_the_chunks_of_another_spec_are_refused(tmp_path, capsys,
                                                                     damage):
    out = tmp_path / "out"
    long = H.study_file(tmp_path / "long.toml", t_final=0.2)
    assert _sweep(long, out) == 0
    meta = out / "study.json"
    if damage == "missing":
        meta.unlink()
    else:
        meta.write_text(meta.read_text()[:120])
    before = _snapshot(out)
    capsys.readouterr()

    short = H.study_file(tmp_path / "short.toml", t_final=0.1)
    assert _sweep(short, out) == 2
    line = _one_line(capsys.readouterr().err)
    assert ("holds 3 chunk(s) of another specification and its study.json is missing "
            "or unreadable") in line
    assert "Nothing was changed" in line
    assert _snapshot(out) == before

    # its own specification resumes from the same chunks, with nothing to redo
    assert _sweep(long, out) == 0
    meta = json.loads((out / "study.json").read_text())
    assert meta["status"] == "complete"
    assert meta["spec"]["simulation"]["t_final"] == 0.2
    assert meta["sessions"][-1]["runs"] == []
    assert [s["runs"] for s in meta["sessions"][:-1]] == [[[0, 2]]]
    table = pd.read_csv(out / "results.csv")
    assert len(table) == 3 and (table["t_reached"] == 0.2).all()


def test_a_folder_of_another_spec_is_refused_with_the_difference(tmp_path):
    loop = H.tiny_loop()
    Study(loop, OneAtATime({"controller.c[0]": [2.0]}), **SHORT).run(
        tmp_path, engine="serial", progress=False)
    before = _snapshot(tmp_path)
    other = Study(loop, OneAtATime({"controller.c[0]": [2.0]}), t_final=0.1, n_points=21)
    with pytest.raises(ForeignResultsError,
                       match=r"its specification differs: simulation\.t_final: 0\.2 -> 0\.1"):
        other.run(tmp_path, engine="serial", progress=False)
    assert _snapshot(tmp_path) == before
    # what only names, describes or analyses the study is not a difference
    renamed = Study(loop, OneAtATime({"controller.c[0]": [2.0]}), name="renamed",
                    outputs=["ise"], **SHORT)
    assert renamed.run(tmp_path, engine="serial", progress=False).table["status"][0] == "ok"


@pytest.mark.parametrize("kind", ["arrow", "json"])
def test_a_chunk_without_a_fingerprint_is_refused(tmp_path, kind):
    loop = H.tiny_loop()
    study = Study(loop, OneAtATime({"controller.c[0]": [2.0, 3.0]}), **SHORT)
    study.run(tmp_path, engine="serial", progress=False)
    chunk = sorted((tmp_path / "chunks").glob("chunk-*.arrow"))[0]
    record, rows = read_chunk(chunk)
    del record["fingerprint"]  # a chunk as the package wrote them before fingerprints
    del record["checksum"]     # (and before checksums: format 3 and earlier)
    record["format"] = 3
    if kind == "arrow":
        H.write_arrow_chunk(chunk, record, rows, checksum=False)
    else:  # and in the JSON format of before (format 2)
        chunk.unlink()
        chunk = chunk.with_suffix(".json")
        chunk.write_text(json.dumps(dict(record, rows=rows)))
    with pytest.raises(ForeignResultsError,
                       match=r"holds 1 chunk\(s\) of another specification \(for example "
                             rf"'{chunk.name}', fingerprint None"):
        study.run(tmp_path, engine="serial", progress=False)


# --------------------------------------------------------------- item 2
def test_fresh_moves_the_results_of_another_study_aside(tmp_path, capsys):
    out = tmp_path / "out"
    assert _sweep(H.study_file(tmp_path / "long.toml", t_final=0.2), out) == 0
    before = _snapshot(out)
    assert _sweep(H.study_file(tmp_path / "short.toml", t_final=0.1), out, "--fresh") == 0
    aside = list(out.glob("previous-*"))
    assert len(aside) == 1
    assert _snapshot(aside[0]) == before  # every file of the old study, untouched
    meta = json.loads((out / "study.json").read_text())
    assert meta["spec"]["simulation"]["t_final"] == 0.1 and meta["status"] == "complete"
    assert (pd.read_csv(out / "results.csv")["t_reached"] == 0.1).all()
    assert (read_results(out)["t_reached"] == 0.1).all()
    assert len(list((out / "chunks").glob("chunk-*.arrow"))) == 3
    # a second --fresh keeps the first one aside too
    assert _sweep(H.study_file(tmp_path / "short.toml", t_final=0.1), out, "--fresh") == 0
    assert len(list(out.glob("previous-*"))) == 2


# --------------------------------------------------------------- item 3
def _hold_lock(folder):
    code = ("import sys, time\n"
            "from hysteresis_ftc.studies.sweep._lock import FolderLock\n"
            "FolderLock(sys.argv[1], study='other').acquire()\n"
            "print('held', flush=True)\n"
            "time.sleep(120)\n")
    proc = subprocess.Popen([sys.executable, "-c", code, str(folder)],
                            stdout=subprocess.PIPE, text=True, env=H.env())
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_a_folder_in_use_is_refused_and_a_killed_owners_lock_taken_over(tmp_path, capsys):
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "tiny.toml")
    assert _sweep(spec, out) == 0
    holder = _hold_lock(out)
    try:
        before = _snapshot(out)
        capsys.readouterr()
        for extra in ([], ["--fresh"]):
            assert _sweep(spec, out, *extra) == 2
            line = _one_line(capsys.readouterr().err)
            assert (f"is in use by the sweep 'other' of pid {holder.pid} on host "
                    f"{socket.gethostname()!r} since ") in line
            assert _snapshot(out) == before  # --fresh moved nothing aside
    finally:
        holder.kill()
        holder.wait()
    # the owner died with kill -9: its lock is stale and taken over, said in one line
    capsys.readouterr()
    assert _sweep(spec, out) == 0
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert re.fullmatch(rf"hysteresis-ftc sweep: note: The output folder .* held the lock of "
                        rf"the sweep 'other' of pid {holder.pid} .* ended without releasing it "
                        r"\(killed\?\); this sweep takes it over and resumes from the saved "
                        r"runs\.", line), line
    assert json.loads((out / LOCK_NAME).read_text() or "null") is None  # released


# --------------------------------------------------------------- item 6
def test_a_run_stopped_by_its_time_limit_is_retried_on_resume(tmp_path, capsys,
                                                                monkeypatch):
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "slow.toml", factory="_sweep_helpers:slow_loop",
                        values=(1.0, 2.0))
    spec.write_text(spec.read_text().replace("n_points = 21", "n_points = 21\ntimeout = 0.3"))
    monkeypatch.setitem(H.SLOW, "d", 0.05)  # every right-hand side call sleeps
    assert _sweep(spec, out) == 1  # no run is ok
    table = pd.read_csv(out / "results.csv", keep_default_na=False)
    assert list(table["status"]) == ["timeout", "timeout"]
    assert "the time limit of 0.3 s was reached" in table["message"][0]
    captured = capsys.readouterr()
    assert "2 not ok" in captured.out
    assert "the commonest failure (2 of 2): " in _one_line(captured.err)

    monkeypatch.setitem(H.SLOW, "d", 0.0)
    assert _sweep(spec, out, "--no-retry-timeouts") == 1  # kept as they are
    assert list(pd.read_csv(out / "results.csv")["status"]) == ["timeout", "timeout"]
    assert _sweep(spec, out) == 0  # made again by default
    assert list(pd.read_csv(out / "results.csv")["status"]) == ["ok", "ok"]
    meta = json.loads((out / "study.json").read_text())
    assert [s["runs"] for s in meta["sessions"]] == [[[0, 1]], [], [[0, 1]]]


# --------------------------------------------------------------- item 8
@pytest.mark.parametrize("umask, mode", [(0o002, 0o664), (0o022, 0o644), (0o077, 0o600)])
def test_the_files_of_a_study_follow_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        Study(H.tiny_loop(), OneAtATime({"controller.c[0]": [2.0]}), **SHORT).run(
            tmp_path, engine="serial", progress=False)
    finally:
        os.umask(old)
    files = [tmp_path / "study.json", tmp_path / "results.csv", tmp_path / "results.parquet",
             *(tmp_path / "chunks").glob("chunk-*.arrow")]
    assert len(files) == 4
    assert {f.name: oct(stat.S_IMODE(f.stat().st_mode)) for f in files} == \
        {f.name: oct(mode) for f in files}


# --------------------------------------------------------------- item 9
@pytest.mark.parametrize("name", ["../../x", "a/b", "..", "a\\b"])
def test_a_study_name_cannot_leave_the_results_folder(tmp_path, capsys, monkeypatch, name):
    with pytest.raises(ValueError, match=r"The 'name' parameter of Study must be a "
                                         r"non-empty string without path separators"):
        Study(H.tiny_loop(), OneAtATime({"controller.c[0]": [2.0]}), name=name)
    spec = H.study_file(tmp_path / "bad.toml")
    spec.write_text(spec.read_text().replace('name = "tiny"', f"name = {json.dumps(name)}"))
    work = tmp_path / "deep" / "er"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    assert main(["sweep", str(spec), "--engine", "serial", "--no-progress"]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "key 'study.name' must be a name without path separators" in line
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["bad.toml", "deep", "er"]


# -------------------------------------------------------------- item 12
def test_a_results_folder_that_is_a_file_is_one_line(tmp_path, capsys):
    out = tmp_path / "results"
    out.write_text("not a folder\n")
    assert _sweep(H.study_file(tmp_path / "tiny.toml"), out) == 2
    line = _one_line(capsys.readouterr().err)
    assert f"The output folder {str(out)!r} is a file, not a folder" in line
    assert out.read_text() == "not a folder\n"


def test_a_full_disk_is_one_line_and_keeps_what_was_saved(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "tiny.toml")
    real_fsync = os.fsync
    saved = []

    def full_after_one_chunk(fd):  # the disk fills up after the first chunk
        path = os.readlink(f"/proc/self/fd/{fd}")
        if f"{os.sep}chunks{os.sep}" in path:
            if saved:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            saved.append(path)
        return real_fsync(fd)

    monkeypatch.setattr(os, "fsync", full_after_one_chunk)
    assert _sweep(spec, out) == 2
    line = _one_line(capsys.readouterr().err)
    assert "Could not write runs 1..1 to the chunk" in line
    assert "No space left on device. The 1 chunk(s) of results saved before are kept" in line
    assert "run the same command again to resume" in line
    chunks = list((out / "chunks").iterdir())
    assert len(chunks) == 1 and chunks[0].name.startswith("chunk-0000000")  # no torn file
    meta = json.loads((out / "study.json").read_text())  # (the injected fault spares it)
    assert meta["status"] == "interrupted"
    assert meta["sessions"][-1]["reason"].startswith("StudyFolderError: Could not write")

    monkeypatch.setattr(os, "fsync", real_fsync)
    assert _sweep(spec, out) == 0
    meta = json.loads((out / "study.json").read_text())
    assert meta["status"] == "complete"
    assert [s["runs"] for s in meta["sessions"]] == [[[0, 0]], [[1, 2]]]


@pytest.mark.parametrize("name, body, what", [
    ("json", "{}", "it has no key 'rows'"),
    ("json", '{"rows": [{"status": "ok"}]}', "its row 0 has no key 'run'"),
    ("json", '{"rows": "many"}', "its key 'rows' is not a list"),
    ("json", "[1, 2]", "it holds a list, not a table with key 'rows'"),
    ("json", '{"rows": [{"run": "3"}]}',
     "its row 0 has a key 'run' that is not an integer ('3')"),
    ("json", '{"rows": [', "it is not valid JSON"),
    ("arrow", "not arrow", "it is not an Arrow file"),
    ("arrow", {"rows": [{"status": "ok"}]}, "it has no column 'run'"),
    ("arrow", {"rows": [{"run": "3"}]},
     "its row 0 has a key 'run' that is not an integer ('3')"),
    ("arrow", {"rows": [{"run": 3}], "record": None},
     "its metadata has no record under the key 'hysteresis_ftc'"),
])
def test_a_chunk_that_is_not_one_is_one_line_naming_it(tmp_path, capsys, name, body, what):
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "tiny.toml")
    assert _sweep(spec, out) == 0
    bad = out / "chunks" / f"chunk-0000009-deadbeef.{name}"
    if isinstance(body, str):
        bad.write_text(body)
    else:
        H.write_arrow_chunk(bad, body.get("record", {"fingerprint": "x"}), body["rows"])
    capsys.readouterr()
    assert _sweep(spec, out) == 2
    line = _one_line(capsys.readouterr().err)
    assert f"The chunk {str(bad)!r} is not a chunk of results: {what}" in line
    with pytest.raises(StudyFolderError, match="is not a chunk of results"):
        load_study(spec).run(out, engine="serial", progress=False)


def test_an_unknown_output_is_refused_before_any_run(tmp_path, capsys):
    study = Study(H.tiny_loop(), OneAtATime({"controller.c[0]": [2.0]}), outputs=["isee"],
                  **SHORT)
    with pytest.raises(ValueError, match=r"The 'outputs' parameter of Study must name "
                                         r"metrics of the runs \(ise, .*max_abs_e_final, .*\)"
                                         r"\. Got \['isee'\] instead"):
        study.run(tmp_path / "out", engine="serial", progress=False)
    assert not (tmp_path / "out").exists()
    spec = H.study_file(tmp_path / "bad.toml")
    spec.write_text(spec.read_text().replace('design = "oat"',
                                             'design = "oat"\noutputs = ["ise", "isee"]'))
    assert _sweep(spec, tmp_path / "out") == 2
    line = _one_line(capsys.readouterr().err)
    assert "key 'study.outputs' names 'isee', not a metric of the runs; the metrics are: " \
        "ise, " in line and ", max_abs_e_final, uc_peak[0]" in line
    assert not (tmp_path / "out").exists()


def peak(response, params):
    return {"peak": 1.0}


def test_an_output_a_dict_metric_does_not_make_stops_after_the_first_chunk(tmp_path):
    study = Study(H.tiny_loop(), OneAtATime({"controller.c[0]": [1.0, 2.0, 3.0]}),
                  functions=[peak], outputs=["peak", "peek"], **SHORT)
    with pytest.raises(ValueError, match=r"must name metrics of the runs \(ise, .*peak\)\. "
                                         r"Got \['peek'\] instead \(the runs saved so far"):
        study.run(tmp_path, engine="serial", batch_size=1, progress=False)
    assert len(list((tmp_path / "chunks").glob("chunk-*.arrow"))) == 1
    fixed = Study(H.tiny_loop(), OneAtATime({"controller.c[0]": [1.0, 2.0, 3.0]}),
                  functions=[peak], outputs=["peak"], **SHORT)
    result = fixed.run(tmp_path, engine="serial", batch_size=1, progress=False)
    assert list(result.table["peak"]) == [1.0, 1.0, 1.0]


# ------------------------------------------------- the columnar store (issue 13)
def _many_chunks_study(values, **kw):
    return Study(H.tiny_loop(), OneAtATime({"controller.c[0]": values}), t_final=0.05,
                 n_points=6, **kw)


def test_a_complete_study_of_many_chunks_is_compacted_into_one(tmp_path):
    from hysteresis_ftc.studies.sweep._results import COMPACT_FROM

    values = [1.0 + 0.1 * k for k in range(COMPACT_FROM + 4)]
    study = _many_chunks_study(values)
    result = study.run(tmp_path, engine="serial", batch_size=1, progress=False)
    chunks = list((tmp_path / "chunks").glob("chunk-*"))
    assert len(chunks) == 1 and chunks[0].suffix == ".arrow"
    record, rows = read_chunk(chunks[0])
    assert record["compacted"] == len(values) and record["fingerprint"] == study.fingerprint()
    assert sorted(r["run"] for r in rows) == list(range(len(values)))
    # the table, the files and a resume all see the same rows
    table = read_results(tmp_path)
    pd.testing.assert_frame_equal(table, result.table, check_dtype=False)
    again = study.run(tmp_path, engine="serial", progress=False)
    pd.testing.assert_frame_equal(again.table, result.table)
    meta = json.loads((tmp_path / "study.json").read_text())
    assert [s["runs"] for s in meta["sessions"]] == [[[0, len(values) - 1]], []]
    assert meta["sessions"][0]["engine"]["engine"] == "serial"


def test_an_interrupted_compaction_loses_nothing(tmp_path, monkeypatch):
    from pathlib import Path

    from hysteresis_ftc.studies.sweep._results import COMPACT_FROM

    values = [1.0 + 0.1 * k for k in range(COMPACT_FROM)]
    study = _many_chunks_study(values)
    real_unlink = Path.unlink
    removed = []

    def unlink_twice(self, *args, **kwargs):  # the process dies after two removals
        if "chunks" in self.parts and self.suffix == ".arrow":
            if len(removed) == 2:
                raise KeyboardInterrupt("killed while compacting")
            removed.append(self)
        return real_unlink(self, *args, **kwargs)

    monkeypatch.setattr(Path, "unlink", unlink_twice)
    with pytest.raises(KeyboardInterrupt, match="killed while compacting"):
        study.run(tmp_path, engine="serial", batch_size=1, progress=False)
    monkeypatch.setattr(Path, "unlink", real_unlink)
    left = sorted((tmp_path / "chunks").glob("chunk-*.arrow"))
    assert len(left) == len(values) + 1 - 2  # the compacted one, and duplicates of it
    resumed = study.run(tmp_path, engine="serial", progress=False)
    assert list(resumed.table["run"]) == list(range(len(values)))
    meta = json.loads((tmp_path / "study.json").read_text())
    assert meta["sessions"][-1]["runs"] == []  # nothing made again
    assert len(list((tmp_path / "chunks").glob("chunk-*.arrow"))) == 1


def mixed(response, params):
    """A metric that is a number for some runs and a string for others."""
    return 1.5 if params["controller.c[0]"] < 2.5 else "diverged"


def test_a_column_of_mixed_types_round_trips_through_the_chunks(tmp_path):
    study = Study(H.tiny_loop(), OneAtATime({"controller.c[0]": [2.0, 3.0]}),
                  functions=[mixed], **SHORT)
    first = study.run(tmp_path, engine="serial", batch_size=2, progress=False)
    assert list(first.table["mixed"]) == [1.5, "diverged"]
    record, rows = read_chunk(next((tmp_path / "chunks").glob("chunk-*.arrow")))
    assert record["json_columns"] == ["mixed"]
    assert [r["mixed"] for r in rows] == [1.5, "diverged"]
    resumed = study.run(tmp_path, engine="serial", progress=False)  # from the chunk
    assert list(resumed.table["mixed"]) == [1.5, "diverged"]
    assert list(read_results(tmp_path)["mixed"]) == [1.5, "diverged"]
