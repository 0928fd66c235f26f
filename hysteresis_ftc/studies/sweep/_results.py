"""Results of a study: the tidy table, its files, and resuming.

An output directory holds::

    study.json        the specification, the package version, the engine,
                      and (once complete) the analysis of the design
    chunks/           one JSON file per finished batch of runs
    results.csv       the consolidated table, one row per run

Every file is written to a temporary file in the same directory, flushed
to disk and moved into place with ``os.replace``, so a crash leaves either
the old file or the new one, never a torn one. The chunk files are
append-only: an interrupted study started again with the same
specification and directory reads them and runs only what is missing. A
directory that holds a different study is refused.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
import uuid
from pathlib import Path

import numpy as np

from ..._files import write_atomic

__all__ = ["StudyResult", "ResultStore", "fingerprint"]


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


def fingerprint(spec):
    """A canonical JSON string of a specification, to compare two of them."""
    return json.dumps(_clean(spec), sort_keys=True, default=repr)


class ResultStore:
    """The files of one study in ``out_dir`` (see the module docstring)."""

    def __init__(self, out_dir):
        self.out_dir = Path(out_dir)
        self.chunks = self.out_dir / "chunks"

    def open(self, spec, meta):
        """Create the directory, or check that it holds the same study."""
        self.chunks.mkdir(parents=True, exist_ok=True)
        path = self.out_dir / "study.json"
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except json.JSONDecodeError:
                old = None
            if old is not None and fingerprint(old.get("spec")) != fingerprint(spec):
                raise ValueError(
                    f"The output directory {str(self.out_dir)!r} holds the results of "
                    f"a different study ({old.get('spec', {}).get('study', {}).get('name')!r}); "
                    "use another --out directory or delete it to start afresh.")
        self.write_meta(spec, meta, status="running")

    def write_meta(self, spec, meta, *, status, analysis=None):
        """Write ``study.json``: spec, metadata, status and (when done) the analysis."""
        data = {"spec": spec, **meta, "status": status, "updated": time.time()}
        if analysis is not None:
            data["analysis"] = analysis
        write_atomic(self.out_dir / "study.json",
                     json.dumps(_clean(data), indent=2, sort_keys=True) + "\n")

    def done(self):
        """The rows already saved, by run number."""
        rows = {}
        for path in sorted(self.chunks.glob("chunk-*.json")):
            try:
                chunk = json.loads(path.read_text())
            except (json.JSONDecodeError, OSError):
                continue  # cannot happen with atomic writes; ignore defensively
            for row in chunk.get("rows", []):
                rows[int(row["run"])] = row
        return rows

    def write_chunk(self, rows):
        """Save one finished batch as a new chunk file."""
        first = min(int(r["run"]) for r in rows)
        name = f"chunk-{first:07d}-{uuid.uuid4().hex[:8]}.json"
        write_atomic(self.chunks / name, json.dumps({"rows": _clean(rows)}) + "\n")

    def write_table(self, table):
        """The consolidated ``results.csv``."""
        write_atomic(self.out_dir / "results.csv", table.to_csv(index=False))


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
        metrics, ``status`` (``"ok"``, ``"failed"`` for a
        :class:`~hysteresis_ftc.SimulationError`, ``"error"`` for any other
        exception), ``message``, ``t_reached`` and ``wall_s``.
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
