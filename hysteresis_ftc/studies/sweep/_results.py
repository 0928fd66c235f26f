"""Results of a study: the tidy table, its files, and resuming.

An output directory holds::

    study.json        the specification, its fingerprint, the versions
                      (provenance), the seed, every session that worked on
                      the study (engine, host, runs made) and, once
                      complete, the analysis of the design
    chunks/           one Arrow file per finished batch of runs; once the
                      study is complete, one file with every run
    results.parquet   the consolidated table, one row per run (columnar:
                      what pandas, Dask and Arrow read directly)
    results.csv       the same table as text
    .sweep.lock       held while a sweep works in the folder

Every file is written to a temporary file in the same directory, flushed
to disk and moved into place with ``os.replace``, so a crash leaves either
the old file or the new one, never a torn one. A chunk is an Arrow IPC
file (Feather v2: columnar, read by pyarrow and pandas without a parse,
0.03 ms for a batch of 32 runs against 0.3 ms for JSON and 0.8 ms for
Parquet) whose schema metadata holds its fingerprint, session, engine and
time; chunks of the JSON format of earlier versions are still read (and,
being of an older specification, refused as foreign). The consolidated
table is Parquet.

When a study completes with many chunks (:data:`COMPACT_FROM`), they are
compacted into one: the new file
(with the session of every row, so that the sessions' record survives) is
written first, then the files it replaces are removed; a crash between
the two leaves duplicates, of which the newest file wins. So a study of
10^5 runs keeps one chunk file of a few megabytes instead of thousands,
and resuming or consolidating it reads that one file.

Nothing finished is lost, nothing foreign is mixed in:

* every chunk carries the fingerprint of the rows' specification (see
  :func:`~._provenance.run_fingerprint`: the loop, the simulation, the
  metrics and the code of the user's functions, the design and its
  parameters). A study started again in the same folder reuses the
  chunks of its own fingerprint and runs only what is missing;
* a folder whose ``study.json`` or chunks belong to another fingerprint is
  refused before anything is touched, with the keys that differ -- also
  when ``study.json`` is missing or torn;
* starting afresh (``resume=False``, ``--fresh``) never deletes: the
  previous results (``study.json``, ``chunks/``, ``results.csv``,
  ``plot.png``) are moved aside into ``previous-<UTC time>/`` inside the
  folder;
* one sweep at a time per folder (:class:`~._lock.FolderLock`);
* every chunk carries a checksum of its content (:func:`content_checksum`:
  its rows, column by column, and its metadata), checked whenever it is
  read: a chunk changed after it was written (one flipped bit of a stored
  number) is refused in one line naming it, never read as it is;
* every chunk carries the record of the session that wrote it (host,
  process, start, engine, versions), so that a ``study.json`` that cannot
  be read is rebuilt with the history of every session (the unreadable one
  is moved aside to ``study.json.unreadable``, and this is said in one line);
* the temporary files an interrupted write left (``.<name>.<hex>.tmp``) are
  removed when a sweep takes the folder's lock: only the names of a
  study's own files, and only by the one sweep that holds the folder;
* a failure at the end of a study (the Parquet file, the CSV, ``study.json``,
  the compaction, the plot) is one :class:`StudySaveError` that says what
  is saved and how to finish: running the same command again, which
  makes no run again.
"""

from __future__ import annotations

import dataclasses
import errno
import hashlib
import json
import os
import re
import time
import uuid
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...declare import fail
from .._files import write_atomic
from ._lock import FolderLock
from ._notices import notify
from ._provenance import spec_differences

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["StudyResult", "ResultStore", "fingerprint", "ForeignResultsError",
           "StudyFolderError", "StudySaveError", "read_chunk", "read_results",
           "rows_to_arrow", "content_checksum"]

#: The files of a study that starting afresh moves aside.
STUDY_FILES = ("study.json", "chunks", "results.parquet", "results.csv", "plot.png")
#: Format 4: every chunk carries a checksum of its content and its session's
#: record (format 3, the first Arrow chunks, had neither and is still read).
CHUNK_FORMAT = 4
#: The temporary files of :func:`~hysteresis_ftc.studies._files.write_atomic`
#: for a study's own files, in the folder and in ``chunks/``.
_LEFTOVER = re.compile(r"^\.(study\.json|results\.parquet|results\.csv|plot\.png"
                       r"|chunk-\d{7}-[0-9a-f]{8}\.(arrow|json))\.[0-9a-f]{12}\.tmp$")
#: The key of a Parquet chunk's metadata that holds the store's own record.
_META_KEY = b"hysteresis_ftc"
#: The column of a compacted chunk that holds each row's session.
_SESSION = "__session"
#: A complete study's chunks are compacted into one from this many files on
#: (each Parquet file carries a few kilobytes of schema and footer).
COMPACT_FROM = 16


class ForeignResultsError(ValueError):
    """The output folder holds results of another specification."""


class StudyFolderError(OSError):
    """The output folder cannot be used or written (one line, naming the path)."""

    def __init__(self, message: str) -> None:
        super().__init__(message)

    def __str__(self):
        return self.args[0]


class StudySaveError(StudyFolderError):
    """A write at the end of a study failed; the message says what is saved.

    Attributes
    ----------
    stage : str
        What could not be written: ``"results.parquet"``, ``"results.csv"``,
        ``"study.json"``, ``"compaction"`` or ``"plot.png"``.
    result : StudyResult or None
        The study's result when every run is made (its table is complete
        even though a file of it could not be written).
    """

    def __init__(self, message: str, *, stage: str, result: StudyResult | None = None) -> None:
        super().__init__(message)
        self.stage, self.result = stage, result


_PLAIN = (str, int, float, bool, type(None))


def _clean_rows(rows):
    """:func:`_clean` of a list of flat rows, fast when their values are plain."""
    out = []
    for row in rows:
        if all(type(v) in _PLAIN for v in row.values()):
            out.append(row)
        else:
            out.append(_clean(row))
    return out


def _clean(value):
    """JSON-ready: numpy to Python, non-finite floats kept (Python's json allows them)."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def _missing(value):
    return value is None or (isinstance(value, float) and value != value)


def fingerprint(spec):
    """A canonical JSON string of a specification, to compare two of them."""
    return json.dumps(_clean(spec), sort_keys=True, default=repr)


def _ranges(runs):
    """``[[first, last], ...]`` of a set of run numbers."""
    out = []
    for r in sorted(runs):
        if out and r == out[-1][1] + 1:
            out[-1][1] = r
        else:
            out.append([r, r])
    return out


def _reason(exc):
    return exc.strerror or str(exc) if isinstance(exc, OSError) else str(exc)


def rows_to_arrow(rows, metadata=None):
    """A ``pyarrow.Table`` of ``rows`` (dicts), one column per key.

    A key missing from a row is a null. A column whose values Arrow cannot
    hold in one type (a user metric returning a number for some runs and a
    string for others) is stored as JSON text and named in the metadata's
    ``json_columns``, so that :func:`read_chunk` restores it exactly.
    ``metadata`` (a dict) is stored as JSON under the key
    ``hysteresis_ftc`` of the table's schema.
    """
    import pyarrow as pa

    rows = _clean_rows(rows)
    names = list(dict.fromkeys(k for r in rows for k in r))
    arrays, as_json = [], []
    for name in names:
        values = [r.get(name) for r in rows]
        try:
            arrays.append(pa.array(values))
        except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, OverflowError):
            as_json.append(name)
            arrays.append(pa.array([None if v is None else json.dumps(v) for v in values],
                                   type=pa.string()))
    record = dict(metadata or {}, json_columns=as_json)
    return pa.Table.from_arrays(arrays, names=names).replace_schema_metadata(
        {_META_KEY: json.dumps(record).encode()})


def _table_bytes(table):
    """``table`` as a Parquet file (zstd-compressed columns)."""
    import io

    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(table, buf, compression="zstd")
    return buf.getvalue()


def _chunk_bytes(table, compress=False):
    """``table`` as an Arrow IPC file (zstd-compressed buffers with ``compress``)."""
    import pyarrow as pa
    import pyarrow.ipc as ipc

    sink = pa.BufferOutputStream()
    options = ipc.IpcWriteOptions(compression="zstd" if compress else None)
    with ipc.new_file(sink, table.schema, options=options) as writer:
        writer.write_table(table)
    return sink.getvalue().to_pybytes()


def content_checksum(table, record):
    """``"sha256:<hex>"`` of a chunk's content: its metadata and its rows.

    The digest covers ``record`` (the chunk's metadata, less its
    ``checksum``, as canonical JSON) and every column of ``table`` in order:
    its name, its Arrow type, which entries are null, and its values (the
    bytes of a numeric column, the JSON of any other). It depends on what
    the chunk holds, not on how Arrow lays the file out, so a chunk that is
    compressed, or written by another version of pyarrow, has the same one;
    and one flipped bit of a stored number changes it.
    """
    import pyarrow as pa

    digest = hashlib.sha256()
    body = {k: v for k, v in record.items() if k != "checksum"}
    digest.update(json.dumps(body, sort_keys=True, default=repr).encode())
    for name, column in zip(table.column_names, table.columns):
        array = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
        kind = array.type
        digest.update(f"\0{name}\0{kind}\0{len(array)}\0".encode())
        digest.update(np.asarray(array.is_null().to_numpy(zero_copy_only=False),
                                 dtype=np.uint8).tobytes())
        if pa.types.is_floating(kind) or pa.types.is_integer(kind) \
                or pa.types.is_boolean(kind):
            filled = array.fill_null(False if pa.types.is_boolean(kind) else 0)
            values = np.asarray(filled.to_numpy(zero_copy_only=False))
            digest.update(values.astype(values.dtype.newbyteorder("<")).tobytes())
        elif not pa.types.is_null(kind):
            digest.update(json.dumps(array.to_pylist(), default=repr).encode())
    return "sha256:" + digest.hexdigest()


def _arrow_record(table):
    raw = (table.schema.metadata or {}).get(_META_KEY)
    if raw is None:
        return None
    try:
        record = json.loads(raw)
    except ValueError:
        return None
    return record if isinstance(record, dict) else None


def read_chunk(path):
    """``(record, rows)`` of a chunk file: its metadata (``fingerprint``,
    ``session``, ``engine``, ``written`` ...) and its rows as dicts.

    Reads the Arrow chunks of this version and the JSON ones of earlier
    versions. Raises :class:`StudyFolderError`, naming the file and what is
    wrong, for a file that is not a chunk of results.
    """
    path = Path(path)

    def bad(what):
        raise StudyFolderError(
            f"The chunk {str(path)!r} is not a chunk of results: {what}. Move it "
            "out of the folder, or use --fresh (resume=False) to move the "
            "folder's results aside.")

    if path.suffix == ".json":
        try:
            chunk = json.loads(path.read_text())
        except (ValueError, UnicodeDecodeError) as exc:
            bad(f"it is not valid JSON ({exc})")
        except OSError as exc:
            bad(f"it cannot be read ({_reason(exc)})")
        if not isinstance(chunk, dict):
            bad(f"it holds a {type(chunk).__name__}, not a table with key 'rows'")
        if "rows" not in chunk:
            bad("it has no key 'rows'")
        rows = chunk["rows"]
        if not isinstance(rows, list):
            bad("its key 'rows' is not a list")
        record = {k: v for k, v in chunk.items() if k != "rows"}
    else:
        import pyarrow as pa
        import pyarrow.ipc as ipc

        try:
            with pa.memory_map(str(path)) as source:
                table = ipc.open_file(source).read_all()
            table.validate(full=True)  # offsets, lengths, UTF-8: before any value is read
        except (pa.ArrowException, ValueError, IndexError, MemoryError,
                OverflowError) as exc:  # (a damaged length can ask for exabytes)
            bad(f"it is not an Arrow file ({exc})" if isinstance(exc, ValueError) else
                f"it is not an Arrow file ({type(exc).__name__}: {exc})")
        except OSError as exc:
            bad(f"it cannot be read ({_reason(exc)})")
        record = _arrow_record(table)
        if record is None:
            bad(f"its metadata has no record under the key {_META_KEY.decode()!r}")
        _check_content(table, record, bad)
        if "run" not in table.column_names:
            bad("it has no column 'run'")
        rows = []
        as_json = set(record.get("json_columns") or ())
        for row in table.to_pylist():
            rows.append({k: (json.loads(v) if k in as_json else v)
                         for k, v in row.items() if v is not None})
    for i, row in enumerate(rows):
        if not isinstance(row, dict):
            bad(f"its row {i} is not a table")
        if "run" not in row:
            bad(f"its row {i} has no key 'run'")
        if isinstance(row["run"], bool) or not isinstance(row["run"], int):
            bad(f"its row {i} has a key 'run' that is not an integer ({row['run']!r})")
    return record, rows


def _check_content(table, record, bad):
    """Refuse (``bad``) a chunk whose content does not match its checksum.

    Chunks of format 4 on carry one; those of format 3, written before,
    have none and are read as they are.
    """
    stored = record.get("checksum")
    fmt = record.get("format")
    if stored is None:
        if isinstance(fmt, int) and not isinstance(fmt, bool) and fmt < 4:
            return
        bad("it has no checksum of its content, which every chunk of this version "
            "carries")
    if stored != content_checksum(table, record):
        bad("its content does not match its checksum (the file was changed after it "
            "was written: a damaged disk or copy, an edit); its runs are not read")


def read_results(out_dir: str | os.PathLike[str]) -> pd.DataFrame:
    """The consolidated table of a study folder as a pandas DataFrame.

    ``results.parquet``, with its JSON-text columns
    restored.

    Raises
    ------
    hysteresis_ftc.errors.ParameterTypeError
        For an ``out_dir`` that is not a path.
    StudyFolderError
        For a folder without ``results.parquet`` (a study not finished) or
        whose ``results.parquet`` cannot be read, in one line: running the
        study again on the folder writes it from the saved runs.

    Examples
    --------
    >>> import tempfile
    >>> from hysteresis_ftc.studies.sweep import Loop, OneAtATime, Study, read_results
    >>> study = Study(Loop.paper(1), OneAtATime({"adaptation.Gamma": [5e-4, 5e-2]}),
    ...               t_final=0.05, n_points=11, name="doc")
    >>> with tempfile.TemporaryDirectory() as out:
    ...     _ = study.run(out, engine="serial", progress=False, plot=False)
    ...     table = read_results(out)
    >>> len(table), list(table["status"])
    (2, ['ok', 'ok'])
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not isinstance(out_dir, (str, os.PathLike)):
        fail("read_results", "out_dir", "a study folder's path (a str or os.PathLike)",
             out_dir, TypeError)
    path = Path(out_dir) / "results.parquet"
    again = "run the study again with this folder as its output to write it from the " \
            "runs saved in chunks/"
    if not Path(out_dir).is_dir():
        raise StudyFolderError(f"The study folder {str(out_dir)!r} does not exist.")
    if not path.is_file():
        raise StudyFolderError(f"The folder {str(out_dir)!r} holds no results.parquet (a "
                               f"study writes it when its last run is saved): {again}.")
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        why = " ".join(str(exc).split())
        raise StudyFolderError(f"{str(path)!r} cannot be read ({type(exc).__name__}: "
                               f"{why}): {again}.") from None
    record = _arrow_record(table) or {}
    frame = table.to_pandas()
    for name in record.get("json_columns") or ():
        frame[name] = [None if v is None else json.loads(v) for v in frame[name]]
    return frame


class ResultStore:
    """The files of one study in ``out_dir`` (see the module docstring).

    Use :meth:`open` before anything else and :meth:`close` at the end; in
    between the folder is locked for this sweep.
    """

    def __init__(self, out_dir):
        self.out_dir = Path(out_dir)
        self.chunks = self.out_dir / "chunks"
        self.session = uuid.uuid4().hex[:12]
        self.fingerprint = None
        self.moved_to = None
        self.completed = False    # whether study.json says so (finish got that far)
        self._lock = None
        self._rows = {}
        self._sessions = {}       # session id -> its record in study.json
        self._session_info = {}   # this session's record, carried by its chunks
        self._chunk_info = {}     # session id -> the record its chunks carry
        self._chunk_sessions = {}
        self._engine = None
        self._paths = []          # the chunk files of this study, read or written
        self._run_session = {}    # run -> the session that made its row
        self._compacted = False   # whether a chunk is a compaction (one interrupted?)

    # ---------------------------------------------------------------- open
    def open(self, spec, meta, *, fingerprint, code=(), fresh=False, study=None,
             session=None):
        """Lock the folder, check what it holds, and mark the study running.

        Parameters
        ----------
        spec : dict
            The specification saved in ``study.json``.
        meta : dict
            Other entries of ``study.json`` (versions, engine, solver ...).
        fingerprint : str
            The fingerprint of the rows (:func:`~._provenance.run_fingerprint`).
        code : sequence of str
            The ids of the user's functions, to say which one changed.
        fresh : bool, default=False
            Move previous results aside instead of resuming them.
        study : str, optional
            The study's name, for the lock's record.
        session : dict, optional
            This session's record (``started``, ``host``, ``pid``,
            ``engine``, ``provenance``), written into every chunk it saves.

        Raises
        ------
        StudyFolderError
            The path is a file, or cannot be created or written.
        FolderInUseError
            Another sweep holds the folder.
        ForeignResultsError
            The folder holds results of another fingerprint (nothing is
            touched then).
        """
        self.fingerprint = fingerprint
        self._engine = meta.get("engine")
        self._session_info = _clean({k: v for k, v in dict(session or {}).items()
                                     if k not in ("id", "runs", "status")})
        out = self.out_dir
        if out.exists() and not out.is_dir():
            raise StudyFolderError(
                f"The output folder {str(out)!r} is a file, not a folder; give another "
                "output folder.")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StudyFolderError(f"The output folder {str(out)!r} cannot be created: "
                                   f"{_reason(exc)}.") from exc
        try:
            self._lock = FolderLock(out, study=study).acquire()
        except OSError as exc:
            if not hasattr(exc, "owner"):  # not FolderInUseError: a plain I/O error
                raise StudyFolderError(f"The output folder {str(out)!r} cannot be "
                                       f"locked: {_reason(exc)}.") from exc
            raise
        try:
            self._remove_leftovers()
            if fresh:
                self.moved_to = self._move_aside()
            old, unreadable = self._read_meta()
            if old is not None:
                self._check_meta(old, spec, fingerprint, code)
                for s in old.get("sessions", []):
                    if isinstance(s, dict) and isinstance(s.get("id"), str):
                        self._sessions[s["id"]] = s
            self._rows = self._scan(fingerprint, have_meta=old is not None)
            if unreadable is not None:
                self._set_aside_meta(unreadable)
            try:
                self.chunks.mkdir(exist_ok=True)
            except OSError as exc:
                raise StudyFolderError(f"The folder {str(self.chunks)!r} cannot be "
                                       f"created: {_reason(exc)}.") from exc
            self.write_meta(spec, meta, status="running")
        except BaseException:
            self.close()
            raise
        return self

    def close(self):
        """Release the folder's lock (idempotent)."""
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def _remove_leftovers(self):
        """Remove the temporary files an interrupted write of a study file left.

        Called with the folder's lock held, so that no other sweep is
        writing them; only names :func:`write_atomic` gives a study's own
        files are touched. Said in one line when there were some.
        """
        removed = []
        for folder in (self.out_dir, self.chunks):
            try:
                names = os.listdir(folder)
            except OSError:
                continue
            for name in names:
                if _LEFTOVER.match(name):
                    try:
                        os.unlink(folder / name)
                    except FileNotFoundError:
                        continue
                    except OSError:
                        continue  # not ours to insist on: it is only a leftover
                    removed.append(name)
        if removed:
            notify(f"Removed {len(removed)} temporary file(s) that an interrupted write "
                   f"left in {str(self.out_dir)!r} (for example {removed[0]!r}); "
                   "nothing saved was in them.")

    def _move_aside(self):
        present = [n for n in STUDY_FILES if (self.out_dir / n).exists()]
        if not present:
            return None
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        dest = self.out_dir / f"previous-{stamp}"
        k = 1
        while dest.exists():
            k += 1
            dest = self.out_dir / f"previous-{stamp}-{k}"
        try:
            dest.mkdir()
            for n in present:
                os.replace(self.out_dir / n, dest / n)
        except OSError as exc:
            raise StudyFolderError(f"The previous results in {str(self.out_dir)!r} cannot "
                                   f"be moved aside to {str(dest)!r}: {_reason(exc)}.") from exc
        return dest

    def _read_meta(self):
        """``(study.json as a dict, None)``, ``(None, None)`` when it is missing,
        or ``(None, why)`` when it cannot be read."""
        path = self.out_dir / "study.json"
        try:
            old = json.loads(path.read_text())
        except FileNotFoundError:
            return None, None
        except UnicodeDecodeError as exc:
            return None, f"it is not UTF-8 text: {exc.reason} at byte {exc.start}"
        except ValueError as exc:
            return None, f"it is not valid JSON: {exc}"
        except OSError as exc:
            return None, f"it cannot be read: {_reason(exc)}"
        if not isinstance(old, dict):
            return None, f"it holds a {type(old).__name__}, not a table"
        return old, None

    def _set_aside_meta(self, why):
        """Move an unreadable ``study.json`` aside; it is rebuilt from the chunks."""
        path = self.out_dir / "study.json"
        aside = self.out_dir / "study.json.unreadable"
        try:
            os.replace(path, aside)
        except OSError as exc:
            raise StudyFolderError(f"The file {str(path)!r} cannot be read ({why}) nor "
                                   f"moved aside: {_reason(exc)}.") from exc
        kept = len(self._chunk_info)
        notify(f"The file {str(path)!r} could not be read ({why}); it was moved to "
               f"{aside.name!r} and is written again from the chunks, which keep the "
               f"record of {kept} session(s) and every saved run.")

    def _check_meta(self, old, spec, fp, code):
        stored = old.get("fingerprint")
        if stored == fp:
            return
        name = (old.get("spec") or {}).get("study", {}).get("name") \
            if isinstance(old.get("spec"), dict) else None
        where = f"The output folder {str(self.out_dir)!r} holds the results of a different study"
        where += f" ({name!r})" if name is not None else ""
        diffs = (spec_differences(old["spec"], spec)
                 if isinstance(old.get("spec"), dict) else [])
        if stored is None:
            why = "made before results carried fingerprints"
        elif diffs:
            why = "its specification differs: " + "; ".join(diffs)
        else:
            changed = sorted(set(code) ^ set(old.get("code", [])))
            why = ("the same specification with other code or solver options"
                   + (f" (functions: {', '.join(changed)})" if changed else
                      f" (solver: {old.get('solver')!r} -> now another)"))
        raise ForeignResultsError(
            f"{where}: {why}. Nothing was changed; use another output folder, or "
            "--fresh (resume=False) to move those results aside and start again.")

    def _scan(self, fp, *, have_meta):
        """The rows of the chunks of fingerprint ``fp``; refuse any other chunk."""
        rows, foreign = {}, []
        if not self.chunks.is_dir():
            return rows
        chunks = []
        paths = sorted([*self.chunks.glob("chunk-*.arrow"), *self.chunks.glob("chunk-*.json")])
        for path in paths:
            record, chunk_rows = read_chunk(path)
            chunk = dict(record, rows=chunk_rows)
            if chunk.get("fingerprint") != fp:
                foreign.append((path, chunk.get("fingerprint")))
                continue
            chunks.append((chunk.get("written", 0.0), path.name, chunk))
            self._paths.append(path)
            self._compacted |= bool(record.get("compacted"))
        if foreign:
            path, other = foreign[0]
            state = ("" if have_meta else
                     " and its study.json is missing or unreadable")
            raise ForeignResultsError(
                f"The output folder {str(self.out_dir)!r} holds {len(foreign)} chunk(s) "
                f"of another specification{state} (for example {path.name!r}, "
                f"fingerprint {other!r}; this study's is {fp!r}). Nothing was changed; "
                "use another output folder, or --fresh (resume=False) to move those "
                "results aside and start again.")
        # later chunks win: a run redone after a timeout replaces the earlier row
        for _, _, chunk in sorted(chunks, key=lambda c: (c[0], c[1])):
            # a compacted chunk: every session's record (format 3: its engine only)
            records = chunk.get("session_records") or {}
            engines = chunk.get("sessions") or {}
            for sid, info in records.items():
                if isinstance(info, dict):
                    self._chunk_info.setdefault(sid, info)
            if isinstance(chunk.get("session"), str) and isinstance(
                    chunk.get("session_info"), dict):
                self._chunk_info.setdefault(chunk["session"], chunk["session_info"])
            for row in chunk["rows"]:
                sess = row.pop(_SESSION, None) or chunk.get("session")
                run = int(row["run"])
                rows[run] = row
                if isinstance(sess, str):
                    engine = (self._chunk_info.get(sess) or {}).get(
                        "engine", engines.get(sess, chunk.get("engine")))
                    self._chunk_sessions.setdefault(sess, {"engine": engine, "runs": set()})
                    self._chunk_sessions[sess]["runs"].add(run)
                    self._run_session[run] = sess
        return rows

    # ----------------------------------------------------------- contents
    def done(self, *, retry=()):
        """The rows already saved for this fingerprint, by run number.

        Rows whose ``status`` is in ``retry`` (``"timeout"``, say) are left
        out, so that they are made again.
        """
        return {r: row for r, row in self._rows.items() if row.get("status") not in retry}

    def sessions(self, runs_now=()):
        """Every session that made rows of this study, this one last.

        Each is a dict with ``id``, ``engine``, ``runs`` (ranges of run
        numbers, ``[first, last]``) and ``started``, ``host``, ``pid`` and
        ``provenance`` (from ``study.json``, or from the chunks when it was
        rebuilt), with ``status`` and ``finished`` when ``study.json`` kept
        them.
        """
        out = []
        ids = list(self._sessions) + [s for s in [*self._chunk_info, *self._chunk_sessions]
                                      if s not in self._sessions]
        for sid in dict.fromkeys(ids):
            if sid == self.session:
                continue
            s = {"id": sid, **dict(self._chunk_info.get(sid, {})),
                 **dict(self._sessions.get(sid, {}))}
            made = self._chunk_sessions.get(sid)
            if made is not None:
                s["runs"] = _ranges(made["runs"])
                s.setdefault("engine", made["engine"])
            out.append(s)
        return out

    def _session_records(self):
        """Every session's record the chunks should keep (for a compacted chunk)."""
        records = {}
        for s in self.sessions():
            records[s["id"]] = {k: v for k, v in s.items() if k not in ("id", "runs")}
        records[self.session] = dict(self._session_info)
        return _clean(records)

    # --------------------------------------------------------------- write
    def _write(self, path, data, what):
        """Write a file atomically; a failure names it and what is kept."""
        try:
            write_atomic(path, data)
        except OSError as exc:
            saved = self._n_chunks()
            hint = ("; free some space and run the same command again to resume"
                    if exc.errno in (errno.ENOSPC, errno.EDQUOT) else "")
            raise StudyFolderError(
                f"Could not write {what} {str(path)!r}: {_reason(exc)}. The {saved} "
                f"chunk(s) of results saved before are kept{hint}.") from exc

    def _n_chunks(self):
        if not self.chunks.is_dir():
            return 0
        return len([*self.chunks.glob("chunk-*.arrow"), *self.chunks.glob("chunk-*.json")])

    def _meta_text(self, spec, meta, status, analysis):
        data = {"spec": spec, **meta, "fingerprint": self.fingerprint, "status": status,
                "updated": time.time()}
        if analysis is not None:
            data["analysis"] = analysis
        return json.dumps(_clean(data), indent=2, sort_keys=True) + "\n"

    def write_meta(self, spec, meta, *, status, analysis=None):
        """Write ``study.json``: spec, metadata, status and (when done) the analysis."""
        self._write(self.out_dir / "study.json", self._meta_text(spec, meta, status, analysis),
                    "the file")

    def mark_interrupted(self, spec, meta, why):
        """Say in ``study.json`` that this session stopped before the end (best effort:
        the disk may be full, and the chunks are what counts)."""
        if self.completed or self._lock is None:
            return
        meta = dict(meta)
        sessions = [dict(s) for s in meta.get("sessions") or []]
        if sessions:
            sessions[-1].update(status="interrupted", finished=time.time(), reason=why)
        meta["sessions"] = sessions
        try:
            write_atomic(self.out_dir / "study.json",
                         self._meta_text(spec, meta, "interrupted", None))
        except OSError:
            pass

    def _record(self, **extra):
        record = {"format": CHUNK_FORMAT, "fingerprint": self.fingerprint,
                  "session": self.session, "session_info": self._session_info,
                  "engine": self._engine, "written": time.time(), **extra}
        return _clean(record)

    def _chunk_file(self, rows, record, compress=False):
        """The bytes of a chunk of ``rows``: Arrow IPC, with ``record`` and its checksum."""
        table = rows_to_arrow(rows, record)
        record = _arrow_record(table)  # as it is stored (with json_columns)
        record["checksum"] = content_checksum(table, record)
        table = table.replace_schema_metadata({_META_KEY: json.dumps(record).encode()})
        return _chunk_bytes(table, compress=compress)

    def write_chunk(self, rows):
        """Save one finished batch as a new chunk file, with the fingerprint."""
        first = min(int(r["run"]) for r in rows)
        path = self.chunks / f"chunk-{first:07d}-{uuid.uuid4().hex[:8]}.arrow"
        runs = sorted(int(r["run"]) for r in rows)
        self._write(path, self._chunk_file(rows, self._record()),
                    f"runs {runs[0]}..{runs[-1]} to the chunk")
        self._paths.append(path)
        for row in rows:
            self._rows[int(row["run"])] = row
            self._run_session[int(row["run"])] = self.session
        made = self._chunk_sessions.setdefault(self.session, {"engine": self._engine,
                                                             "runs": set()})
        made["runs"].update(runs)

    def _table_files(self, table):
        """``[(name, bytes or text)]``: ``results.parquet`` and ``results.csv``."""
        import pyarrow as pa

        try:
            arrow = pa.Table.from_pandas(table, preserve_index=False)
            arrow = arrow.replace_schema_metadata(
                {**(arrow.schema.metadata or {}),
                 _META_KEY: json.dumps({"fingerprint": self.fingerprint,
                                        "json_columns": []}).encode()})
        except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, OverflowError):
            # a column of mixed types: through the chunks' encoder (JSON text)
            records = [{k: v for k, v in r.items() if not _missing(v)}
                       for r in table.to_dict("records")]
            arrow = rows_to_arrow(records, {"fingerprint": self.fingerprint})
        return [("results.parquet", _table_bytes(arrow)),
                ("results.csv", table.to_csv(index=False))]

    def write_table(self, table):
        """The consolidated table: ``results.parquet`` and ``results.csv``."""
        for name, data in self._table_files(table):
            self._write(self.out_dir / name, data, "the table")

    def finish(self, table, spec, meta, analysis, *, result=None):
        """The end of a complete study: the tables, ``study.json``, the compaction.

        Raises
        ------
        StudySaveError
            Naming the file that could not be written and what is saved
            (every run is in the chunks; the files written before it), and
            saying how to finish: the same command again, which makes no run.
        """
        out = str(self.out_dir)
        written = []
        for name, data in [*self._table_files(table), ("study.json", None)]:
            if data is None:
                data = self._meta_text(spec, meta, "complete", analysis)
            try:
                write_atomic(self.out_dir / name, data)
            except OSError as exc:
                have = (f"the results are complete ({', '.join(written)})" if written else
                        f"every one of the {len(table)} runs is saved in its chunks")
                raise StudySaveError(
                    f"In {out!r} {have}, but {name} could not be written: {_reason(exc)}. "
                    f"{_remedy(exc, 'write it')}", stage=name, result=result) from exc
            written.append(name)
        self.completed = True
        try:
            self.compact()
        except OSError as exc:
            reason = _reason(exc.__cause__ if isinstance(exc.__cause__, OSError) else exc)
            raise StudySaveError(
                f"In {out!r} the results are complete ({', '.join(written)}); the chunks "
                f"could not be compacted into one: {reason}. "
                f"{_remedy(exc.__cause__ or exc, 'compact them')}",
                stage="compaction", result=result) from exc

    def write_plot(self, png, *, result=None):
        """Write ``plot.png`` (bytes) atomically, after :meth:`finish`."""
        try:
            write_atomic(self.out_dir / "plot.png", png)
        except OSError as exc:
            raise StudySaveError(
                f"In {str(self.out_dir)!r} the results are complete (results.parquet, "
                f"results.csv, study.json); the plot could not be written: {_reason(exc)}. "
                f"{_remedy(exc, 'draw it')}", stage="plot.png", result=result) from exc

    def compact(self, least=COMPACT_FROM):
        """Replace the study's chunk files by one holding every row.

        The new chunk (every row, with the session that made it, and every
        session's record) is written atomically first; only then are the
        files it replaces removed, so an interruption leaves duplicates that
        the newest file wins, never a loss, and which the next completion of
        the study compacts. Returns the new file's path, or ``None`` when
        there are fewer than ``least`` chunks (and none is compacted).
        """
        old = [p for p in dict.fromkeys(self._paths) if p.exists()]
        if len(old) < 2 or (len(old) < least and not self._compacted):
            return None  # (beside a compacted chunk, others are an interrupted compaction)
        runs = sorted(self._rows)
        rows = [dict(self._rows[r], **{_SESSION: self._run_session.get(r)}) for r in runs]
        engines = {sid: made["engine"] for sid, made in self._chunk_sessions.items()}
        path = self.chunks / f"chunk-{runs[0]:07d}-{uuid.uuid4().hex[:8]}.arrow"
        record = self._record(compacted=len(old), sessions=engines,
                              session_records=self._session_records())
        self._write(path, self._chunk_file(rows, record, compress=True),
                    f"runs {runs[0]}..{runs[-1]} to the compacted chunk")
        for p in old:
            try:
                p.unlink()
            except FileNotFoundError:
                pass
        self._paths = [path]
        return path


def _remedy(exc, what):
    """How to finish after a failed write at the end of a study."""
    full = isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)
    return (("Free some space and run" if full else "Run") +
            f" the same command again to {what} (no run is made again).")


@dataclasses.dataclass(frozen=True)
class StudyResult:
    """What a study returns: the table, the analysis, and what made them.

    Attributes
    ----------
    name : str
    design : str
        ``"oat"``, ``"grid"``, ``"local"``, ``"morris"``, ``"sobol"`` or
        ``"fast"``.
    table : pandas.DataFrame
        One row per run: ``run``, ``group``, the parameters by name, the
        metrics, ``status`` (``"ok"``; ``"failed"`` for a
        :class:`~hysteresis_ftc.SimulationError`; ``"timeout"`` for a run
        stopped by the wall-clock ``timeout``, which depends on the
        machine's load and is made again on resume; ``"error"`` for any
        other exception while building or simulating), ``message``,
        ``t_reached`` and ``wall_s``. A user metric function that raises
        leaves the run ``"ok"`` with its built-in metrics, and its message
        in the column ``<function>_error`` (empty when it worked).
    parameters : tuple of str
        The names the design varies.
    outputs : tuple of str
        The metrics the design analyses.
    analysis : dict
        The design's conclusions per metric (see each design).
    spec : dict
        The specification (as in a study file).
    version : str
        The package version that made the results.
    out_dir : str or None
        Where the files are.
    plot : str or None
        The figure of every output, when the study drew it (``plot=True``).
    plot_note : str
        Why there is no figure, when the table gave nothing to draw.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop, OneAtATime, Study
    >>> study = Study(Loop.paper(1), OneAtATime({"adaptation.Gamma": [5e-4, 5e-2]}),
    ...               t_final=0.05, n_points=11, name="doc")
    >>> result = study.run(engine="serial", progress=False)
    >>> result.design, result.parameters, result.outputs, result.n_failed
    ('oat', ('adaptation.Gamma',), ('ise', 'max_abs_e_final'), 0)
    >>> result.table[["adaptation.Gamma", "status"]].values.tolist()
    [[0.0005, 'ok'], [0.05, 'ok']]
    """

    name: str
    design: str
    table: pd.DataFrame
    parameters: tuple
    outputs: tuple
    analysis: dict
    spec: dict
    version: str
    out_dir: str | None = None
    plot: str | None = None
    plot_note: str = ""

    @property
    def n_failed(self) -> int:
        """Number of runs whose status is not ``"ok"``."""
        return int((self.table["status"] != "ok").sum())

    def sensitivity(self, metric: str | None = None) -> pd.DataFrame:
        """The analysis of ``metric`` (the first output by default) as a DataFrame."""
        import pandas as pd

        metric = metric or self.outputs[0]
        if metric not in self.analysis:
            raise ValueError(f"The 'metric' parameter of sensitivity must be one of "
                             f"{sorted(self.analysis)}. Got {metric!r} instead.")
        entry = self.analysis[metric]
        if "error" in entry:
            raise ValueError(f"No sensitivity of {metric!r}: {entry['error']}")
        if self.design == "local":
            return pd.DataFrame(entry).T
        cols = {k: v for k, v in entry.items() if k != "names" and np.ndim(v) == 1}
        return pd.DataFrame(cols, index=entry["names"])


def rows_to_table(rows, parameters):
    """The tidy DataFrame of ``rows``: run, group, parameters, metrics, status."""
    import pandas as pd

    table = pd.DataFrame(sorted(rows, key=lambda r: int(r["run"])))
    if table.empty:
        return table
    lead = ["run", "group"] + [p for p in parameters if p in table]
    tail = [c for c in ("success", "status", "message", "t_reached", "wall_s") if c in table]
    metrics = [c for c in table.columns if c not in lead and c not in tail]
    return table[lead + metrics + tail].reset_index(drop=True)
