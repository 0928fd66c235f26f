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
* one sweep at a time per folder (:class:`~._lock.FolderLock`).
"""

from __future__ import annotations

import dataclasses
import errno
import json
import os
import time
import uuid
from pathlib import Path

import numpy as np

from .._files import write_atomic
from ._lock import FolderLock
from ._provenance import spec_differences

__all__ = ["StudyResult", "ResultStore", "fingerprint", "ForeignResultsError",
           "StudyFolderError", "read_chunk", "read_results", "rows_to_arrow"]

#: The files of a study that starting afresh moves aside.
STUDY_FILES = ("study.json", "chunks", "results.parquet", "results.csv", "plot.png")
CHUNK_FORMAT = 3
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

    def __init__(self, message):
        super().__init__(message)

    def __str__(self):
        return self.args[0]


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
        except (pa.ArrowInvalid, pa.ArrowTypeError, ValueError) as exc:
            bad(f"it is not an Arrow file ({exc})")
        except OSError as exc:
            bad(f"it cannot be read ({_reason(exc)})")
        record = _arrow_record(table)
        if record is None:
            bad(f"its metadata has no record under the key {_META_KEY.decode()!r}")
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


def read_results(out_dir):
    """The consolidated table of a study folder as a pandas DataFrame.

    ``results.parquet``, with its JSON-text columns
    restored.
    """
    import pyarrow.parquet as pq

    table = pq.read_table(Path(out_dir) / "results.parquet")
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
        self._lock = None
        self._rows = {}
        self._sessions = {}
        self._chunk_sessions = {}
        self._engine = None
        self._paths = []          # the chunk files of this study, read or written
        self._run_session = {}    # run -> the session that made its row
        self._compacted = False   # whether a chunk is a compaction (one interrupted?)

    # ---------------------------------------------------------------- open
    def open(self, spec, meta, *, fingerprint, code=(), fresh=False, study=None):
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
            if fresh:
                self.moved_to = self._move_aside()
            old = self._read_meta()
            if old is not None:
                self._check_meta(old, spec, fingerprint, code)
                for s in old.get("sessions", []):
                    if isinstance(s, dict) and "id" in s:
                        self._sessions[s["id"]] = s
            self._rows = self._scan(fingerprint, have_meta=old is not None)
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
        """``study.json`` as a dict, or ``None`` if it is missing or unreadable."""
        path = self.out_dir / "study.json"
        try:
            old = json.loads(path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError, UnicodeDecodeError):
            return None  # torn or foreign: the chunks' fingerprints decide
        return old if isinstance(old, dict) else None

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
            engines = chunk.get("sessions") or {}  # a compacted chunk: every session's
            for row in chunk["rows"]:
                sess = row.pop(_SESSION, None) or chunk.get("session")
                run = int(row["run"])
                rows[run] = row
                if isinstance(sess, str):
                    engine = engines.get(sess, chunk.get("engine"))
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
        numbers, ``[first, last]``) and, when ``study.json`` kept them,
        ``started``, ``host``, ``pid`` and ``provenance``.
        """
        out = []
        ids = list(self._sessions) + [s for s in self._chunk_sessions
                                      if s not in self._sessions]
        for sid in ids:
            if sid == self.session:
                continue
            s = dict(self._sessions.get(sid, {"id": sid}))
            made = self._chunk_sessions.get(sid)
            if made is not None:
                s["runs"] = _ranges(made["runs"])
                s.setdefault("engine", made["engine"])
            out.append(s)
        return out

    # --------------------------------------------------------------- write
    def _write(self, path, text, what):
        try:
            write_atomic(path, text)
        except OSError as exc:
            saved = (len([*self.chunks.glob("chunk-*.arrow"), *self.chunks.glob("chunk-*.json")])
                     if self.chunks.is_dir() else 0)
            hint = ("; free some space and run the same command again to resume"
                    if exc.errno in (errno.ENOSPC, errno.EDQUOT) else "")
            raise StudyFolderError(
                f"Could not write {what} {str(path)!r}: {_reason(exc)}. The {saved} "
                f"chunk(s) of results saved before are kept{hint}.") from exc

    def write_meta(self, spec, meta, *, status, analysis=None):
        """Write ``study.json``: spec, metadata, status and (when done) the analysis."""
        data = {"spec": spec, **meta, "fingerprint": self.fingerprint, "status": status,
                "updated": time.time()}
        if analysis is not None:
            data["analysis"] = analysis
        self._write(self.out_dir / "study.json",
                    json.dumps(_clean(data), indent=2, sort_keys=True) + "\n", "the file")

    def _record(self, **extra):
        return {"format": CHUNK_FORMAT, "fingerprint": self.fingerprint,
                "session": self.session, "engine": self._engine, "written": time.time(),
                **extra}

    def write_chunk(self, rows):
        """Save one finished batch as a new chunk file, with the fingerprint."""
        first = min(int(r["run"]) for r in rows)
        path = self.chunks / f"chunk-{first:07d}-{uuid.uuid4().hex[:8]}.arrow"
        runs = sorted(int(r["run"]) for r in rows)
        self._write(path, _chunk_bytes(rows_to_arrow(rows, self._record())),
                    f"runs {runs[0]}..{runs[-1]} to the chunk")
        self._paths.append(path)
        for row in rows:
            self._rows[int(row["run"])] = row
            self._run_session[int(row["run"])] = self.session
        made = self._chunk_sessions.setdefault(self.session, {"engine": self._engine,
                                                             "runs": set()})
        made["runs"].update(runs)

    def write_table(self, table):
        """The consolidated table: ``results.parquet`` and ``results.csv``."""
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
        self._write(self.out_dir / "results.parquet", _table_bytes(arrow), "the table")
        self._write(self.out_dir / "results.csv", table.to_csv(index=False), "the table")

    def compact(self, least=COMPACT_FROM):
        """Replace the study's chunk files by one holding every row.

        The new chunk (every row, with the session that made it, and every
        session's engine) is written atomically first; only then are the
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
        self._write(path, _chunk_bytes(rows_to_arrow(
            rows, self._record(compacted=len(old), sessions=engines)), compress=True),
            f"runs {runs[0]}..{runs[-1]} to the compacted chunk")
        for p in old:
            try:
                p.unlink()
            except FileNotFoundError:
                pass
        self._paths = [path]
        return path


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
    """

    name: str
    design: str
    table: object
    parameters: tuple
    outputs: tuple
    analysis: dict
    spec: dict
    version: str
    out_dir: str | None = None

    @property
    def n_failed(self):
        """Number of runs whose status is not ``"ok"``."""
        return int((self.table["status"] != "ok").sum())

    def sensitivity(self, metric=None):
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
