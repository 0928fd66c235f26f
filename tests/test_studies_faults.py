"""A study folder under faults: bit rot, a full disk at the end, leftovers, lost records.

Each fault is made deterministically in the test: a bit flipped at a byte
found in the file, a write that fails with ``ENOSPC`` at a chosen file of
the end of a study (the real :func:`write_atomic` runs, its ``fsync``
fails), leftovers written by hand. One test fills a real 204 kB tmpfs (it
needs root to mount it: it is skipped without, and fails under ``CI=true``).
"""

import errno
import json
import os
import shutil
import struct
import subprocess
import sys
import uuid

import _sweep_helpers as H
import pandas as pd
import pyarrow as pa
import pyarrow.feather as feather
import pyarrow.ipc as ipc
import pytest
from _required import missing

from hysteresis_ftc.cli import main
from hysteresis_ftc.studies.sweep import _results
from hysteresis_ftc.studies.sweep._results import COMPACT_FROM, read_chunk


def _sweep(spec, out, *args):
    return main(["sweep", str(spec), "--engine", "serial", "--out", str(out),
                 "--no-progress", *args])


def _one_line(err, kind="error"):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"hysteresis-ftc sweep: {kind}: "), err
    return lines[0]


def _values(n):
    return [round(1.0 + 0.1 * k, 6) for k in range(n)]


def _leftovers(out):
    return sorted(p.name for p in out.rglob("*.tmp"))


def _chunk_of(out, run):
    for path in sorted((out / "chunks").glob("chunk-*.arrow")):
        if any(r["run"] == run for r in read_chunk(path)[1]):
            return path
    raise AssertionError(f"no chunk holds run {run}")


# ------------------------------------------------------------ item 1: bit rot
@pytest.mark.parametrize("bit", [0, 31, 52, 63], ids=["lsb", "mantissa", "exponent", "sign"])
def test_one_flipped_bit_of_a_stored_number_is_refused_naming_the_chunk(tmp_path, capsys,
                                                                         bit):
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "tiny.toml", values=_values(10))
    assert _sweep(spec, out, "--batch-size", "3", "--no-plot") == 0
    csv = (out / "results.csv").read_bytes()
    ise = float(pd.read_csv(out / "results.csv")["ise"][7])
    chunk = _chunk_of(out, 7)
    data = bytearray(chunk.read_bytes())
    stored = struct.pack("<d", ise)
    assert data.count(stored) == 1  # run 7's ise, as Arrow stores it
    at = data.index(stored) + bit // 8
    data[at] ^= 1 << (bit % 8)
    chunk.write_bytes(bytes(data))
    flipped = struct.unpack("<d", bytes(data[at - bit // 8:at - bit // 8 + 8]))[0]
    assert flipped != ise  # what a reader that trusted the file would report
    capsys.readouterr()

    assert _sweep(spec, out, "--no-plot") == 2
    line = _one_line(capsys.readouterr().err)
    assert f"The chunk {str(chunk)!r} is not a chunk of results: its content does not " \
           "match its checksum" in line
    assert (out / "results.csv").read_bytes() == csv  # nothing consolidated from it


def test_a_changed_record_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "tiny.toml", values=_values(3))
    assert _sweep(spec, out, "--batch-size", "1", "--no-plot") == 0
    chunk = _chunk_of(out, 1)
    data = chunk.read_bytes()
    marker = b'"session": "'
    # a hex digit of the session id in the record the reader reads: the file footer's
    # schema (the copy at the start of the stream is not what Arrow's file reader reads)
    at = data.rindex(marker) + len(marker)
    changed = data[:at] + (b"0" if data[at:at + 1] != b"0" else b"1") + data[at + 1:]
    chunk.write_bytes(changed)
    capsys.readouterr()
    assert _sweep(spec, out, "--no-plot") == 2
    assert "its content does not match its checksum" in _one_line(capsys.readouterr().err)



@pytest.mark.parametrize("compacted", [False, True], ids=["chunk", "compacted"])
def test_a_flipped_bit_anywhere_is_refused_or_changes_nothing_read(tmp_path, compacted):
    # every byte of a chunk, one bit each: the chunk is refused (StudyFolderError,
    # naming it) or reads exactly as it was written (the bit was in padding or in
    # the copy of the schema that Arrow's file reader does not read), never changed
    out = tmp_path / "out"
    n = COMPACT_FROM if compacted else 2
    spec = H.study_file(tmp_path / "tiny.toml", values=_values(n))
    assert _sweep(spec, out, "--batch-size", "1", "--no-plot") == 0
    chunk = sorted((out / "chunks").glob("chunk-*.arrow"))[0]
    assert bool(read_chunk(chunk)[0].get("compacted")) is compacted
    pristine = chunk.read_bytes()
    expected = read_chunk(chunk)
    stride = max(1, len(pristine) // 400)
    refused = 0
    for k, at in enumerate(range(0, len(pristine), stride)):
        data = bytearray(pristine)
        data[at] ^= 1 << (k % 8)
        chunk.write_bytes(bytes(data))
        try:
            got = read_chunk(chunk)
        except _results.StudyFolderError as exc:
            assert str(exc).startswith(f"The chunk {str(chunk)!r} is not a chunk of results")
            refused += 1
        else:
            assert got == expected, f"a bit flipped at byte {at} was read as data"
    # (the bytes read are refused when changed: the schema's first copy, which the
    # file reader skips, is about a third of a small chunk)
    assert refused > len(range(0, len(pristine), stride)) // 4


def test_the_checksum_is_of_the_content_not_of_the_file_layout(tmp_path):
    # the same rows and record written by another Arrow writer (Feather v2 with lz4,
    # other buffer layout) read as the same chunk: nothing but the content counts
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "tiny.toml", values=_values(4))
    assert _sweep(spec, out, "--batch-size", "2", "--no-plot") == 0
    chunk = _chunk_of(out, 0)
    before = chunk.read_bytes()
    table = ipc.open_file(pa.BufferReader(before)).read_all()
    feather.write_feather(table, str(chunk), compression="lz4", chunksize=1)
    assert chunk.read_bytes() != before
    assert _sweep(spec, out, "--no-plot") == 0
    meta = json.loads((out / "study.json").read_text())
    assert meta["sessions"][-1]["runs"] == []  # read, not made again


# ---------------------------------------------- item 2: a full disk at the end
class _FullDisk:
    """``fsync`` fails with ENOSPC for the write of one file at the end of a study.

    ``target`` is the file's name (``"study.json"``: its write as complete;
    ``"compaction"``: the compacted chunk); the real :func:`write_atomic`
    runs around the failing ``fsync``, temporary file and all.
    """

    def __init__(self, monkeypatch, target):
        self.target, self.armed, self.failed = target, False, 0
        self.real_write, self.real_fsync = _results.write_atomic, os.fsync
        self.csv_written = False
        monkeypatch.setattr(_results, "write_atomic", self.write)
        monkeypatch.setattr(os, "fsync", self.fsync)

    def write(self, path, data):
        name = path.name
        hit = (name == self.target and (name != "study.json" or '"complete"' in data)) or (
            self.target == "compaction" and path.parent.name == "chunks"
            and self.csv_written)
        self.csv_written |= name == "results.csv"
        self.armed = hit
        try:
            return self.real_write(path, data)
        finally:
            self.armed = False

    def fsync(self, fd):
        if self.armed:
            self.failed += 1
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self.real_fsync(fd)


_END = {
    "results.parquet": ("every one of the {n} runs is saved in its chunks, but "
                        "results.parquet could not be written", "write it"),
    "results.csv": ("the results are complete (results.parquet), but results.csv could "
                    "not be written", "write it"),
    "study.json": ("the results are complete (results.parquet, results.csv), but "
                   "study.json could not be written", "write it"),
    "compaction": ("the results are complete (results.parquet, results.csv, study.json); "
                   "the chunks could not be compacted into one", "compact them"),
    "plot.png": ("the results are complete (results.parquet, results.csv, study.json); "
                 "the plot could not be written", "draw it"),
}


@pytest.mark.parametrize("target", list(_END))
def test_a_full_disk_at_each_write_of_the_end_is_one_line_and_a_clean_resume(
        tmp_path, capsys, monkeypatch, target):
    out = tmp_path / "out"
    n = COMPACT_FROM  # enough chunks to be compacted
    spec = H.study_file(tmp_path / "tiny.toml", values=_values(n))
    disk = _FullDisk(monkeypatch, target)
    assert _sweep(spec, out, "--batch-size", "1") == 2
    assert disk.failed == 1
    line = _one_line(capsys.readouterr().err)
    saved, finish = _END[target]
    assert line == (f"hysteresis-ftc sweep: error: In {str(out)!r} {saved.format(n=n)}: "
                    f"No space left on device. Free some space and run the same command "
                    f"again to {finish} (no run is made again).")
    assert _leftovers(out) == []  # the failed write left no temporary file
    assert sorted(H.saved_runs(out)) == list(range(n))  # every run kept, once

    monkeypatch.undo()
    assert _sweep(spec, out) == 0
    meta = json.loads((out / "study.json").read_text())
    assert meta["status"] == "complete"
    assert meta["sessions"][-1]["runs"] == []  # no run made again
    assert list(pd.read_csv(out / "results.csv")["run"]) == list(range(n))
    assert len(list((out / "chunks").glob("chunk-*.arrow"))) == 1  # compacted
    assert (out / "plot.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _mount_tmpfs(folder, size):
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return "mounting a tmpfs needs root and mount(8)"
    folder.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs",
                           str(folder)], capture_output=True, text=True)
    return "" if done.returncode == 0 else f"mount failed: {done.stderr.strip()}"


@pytest.mark.slow
def test_a_real_full_disk_is_one_line_keeps_the_runs_and_resumes(tmp_path, capsys):
    disk = tmp_path / "disk"
    why = _mount_tmpfs(disk, "204k")
    if why:
        missing(f"the full-disk test must run in CI: {why}")
    try:
        out = disk / "out"
        spec = H.study_file(tmp_path / "tiny.toml", values=_values(20))
        code = _sweep(spec, out, "--batch-size", "1")
        err = capsys.readouterr().err
        assert code == 2, err
        line = _one_line(err)
        assert "No space left on device" in line and "run the same command again" in line
        assert _leftovers(out) == []
        saved = H.saved_runs(out)
        assert len(saved) == len(set(saved))
        subprocess.run(["mount", "-o", "remount,size=4m", str(disk)], check=True)
        assert _sweep(spec, out) == 0
        table = pd.read_csv(out / "results.csv")
        assert list(table["run"]) == list(range(20)) and (table["status"] == "ok").all()
        meta = json.loads((out / "study.json").read_text())
        made = {r for s in meta["sessions"] for a, b in s["runs"] for r in range(a, b + 1)}
        assert made == set(range(20))
        assert not set(saved) & {r for a, b in meta["sessions"][-1]["runs"]
                                 for r in range(a, b + 1)}  # saved runs not made again
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)


# ------------------------------------------------------- item 6: leftovers
def _tmp_name(name):
    return f".{name}.{uuid.uuid4().hex[:12]}.tmp"


def test_the_leftovers_of_interrupted_writes_are_removed_by_the_next_sweep(tmp_path,
                                                                           capsys):
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "tiny.toml")
    assert _sweep(spec, out, "--no-plot") == 0
    ours = [out / _tmp_name("study.json"), out / _tmp_name("plot.png"),
            out / "chunks" / _tmp_name("chunk-0000001-deadbeef.arrow")]
    foreign = [out / ".notes.txt.tmp", out / "chunks" / ".mine.tmp", out / "data.tmp"]
    for p in ours + foreign:
        p.write_bytes(b"half written")

    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\n"
         "from hysteresis_ftc.studies.sweep._lock import FolderLock\n"
         "FolderLock(sys.argv[1], study='other').acquire()\n"
         "print('held', flush=True)\ntime.sleep(120)\n", str(out)],
        stdout=subprocess.PIPE, text=True, env=H.env())
    try:
        assert holder.stdout.readline().strip() == "held"
        capsys.readouterr()
        assert _sweep(spec, out) == 2  # another process holds the folder: nothing removed
        assert all(p.exists() for p in ours + foreign)
    finally:
        holder.kill()
        holder.wait()
    capsys.readouterr()
    assert _sweep(spec, out, "--no-plot") == 0
    notes = capsys.readouterr().err.strip().splitlines()
    assert any(line.startswith("hysteresis-ftc sweep: note: Removed 3 temporary file(s) "
                               "that an interrupted write left in ") for line in notes), notes
    assert not any(p.exists() for p in ours)
    assert all(p.exists() for p in foreign)  # only a study's own names are touched


def test_a_plot_interrupted_while_written_leaves_the_previous_one_whole(tmp_path,
                                                                        monkeypatch):
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "tiny.toml")
    assert _sweep(spec, out) == 0
    before = (out / "plot.png").read_bytes()
    real_fsync = os.fsync

    def killed_while_plotting(fd):
        if ".plot.png." in os.readlink(f"/proc/self/fd/{fd}"):
            raise KeyboardInterrupt("killed while the plot is written")
        return real_fsync(fd)

    monkeypatch.setattr(os, "fsync", killed_while_plotting)
    spec.write_text(spec.read_text().replace('design = "oat"',
                                             'design = "oat"\noutputs = ["ise"]'))
    assert _sweep(spec, out) == 130
    assert (out / "plot.png").read_bytes() == before  # never a torn plot
    assert _leftovers(out) == []


@pytest.mark.parametrize("n", [4, COMPACT_FROM], ids=["chunks", "compacted"])
def test_an_unreadable_study_json_is_rebuilt_with_every_session(tmp_path, capsys,
                                                                monkeypatch, n):
    out = tmp_path / "out"
    spec = H.study_file(tmp_path / "tiny.toml", values=_values(n))
    # two sessions: the first makes runs 0 and 1 and is interrupted, the next finishes
    with pytest.raises(KeyboardInterrupt, match="interrupted after the saved runs"):
        _interrupted_after(monkeypatch, spec, out, 2)
    assert _sweep(spec, out, "--batch-size", "1", "--no-plot") == 0
    good = json.loads((out / "study.json").read_text())
    assert [s["runs"] for s in good["sessions"]] == [[[0, 1]], [[2, n - 1]]]
    (out / "study.json").write_text(json.dumps(good)[:-40])  # torn: not JSON any more
    capsys.readouterr()

    assert _sweep(spec, out, "--no-plot") == 0
    note = _one_line(capsys.readouterr().err, "note")
    assert f"The file {str(out / 'study.json')!r} could not be read (it is not valid " \
           "JSON: " in note
    assert "it was moved to 'study.json.unreadable' and is written again from the " \
           "chunks, which keep the record of 2 session(s) and every saved run." in note
    assert (out / "study.json.unreadable").exists()
    rebuilt = json.loads((out / "study.json").read_text())
    keys = ("id", "host", "pid", "started", "provenance", "engine", "runs")
    assert [{k: s[k] for k in keys} for s in rebuilt["sessions"][:2]] == \
        [{k: s[k] for k in keys} for s in good["sessions"]]
    assert len(rebuilt["sessions"]) == 3 and rebuilt["sessions"][-1]["runs"] == []
    assert rebuilt["status"] == "complete"


def _interrupted_after(monkeypatch, spec, out, runs):
    """Run the study of ``spec`` in ``out``, interrupted once ``runs`` runs are saved."""
    from hysteresis_ftc.studies.sweep import load_study

    real = _results.ResultStore.write_chunk
    made = []

    def write_chunk(self, rows):
        real(self, rows)
        made.extend(rows)
        if len(made) >= runs:
            raise KeyboardInterrupt("interrupted after the saved runs")

    monkeypatch.setattr(_results.ResultStore, "write_chunk", write_chunk)
    try:
        load_study(spec).run(out, engine="serial", batch_size=1, progress=False)
    finally:
        monkeypatch.setattr(_results.ResultStore, "write_chunk", real)
