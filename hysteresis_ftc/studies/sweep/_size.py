"""How large a study is, estimated before any run or any list of runs is made.

A study holds a row per run in memory (the rows, then the table made of
them) and each run holds its output grid while it runs; a design that
resamples (Morris, Sobol, FAST) holds ``num_resamples`` draws of every run's
output when it analyses the table. :class:`StudySize` estimates these from
numbers only -- the design's count of runs, the grid, the loop's signals --
so that a study file asking for ``num = 1e12`` values is refused with the
estimate in one line, before anything is allocated, and a large study that
fits says what it is about to do before it starts.
"""

from __future__ import annotations

import dataclasses

from ...simulation import available_memory, format_bytes, grid_bytes

__all__ = ["StudySize", "too_many_runs", "ROW_BYTES", "COLUMN_BYTES", "WORKER_BYTES",
           "LARGE_RUNS", "LARGE_VALUES"]

#: Bytes of a run's row while a study holds it, for each of its columns (the
#: value in the row's dict, then in the table): measured at 120 for 30 columns.
COLUMN_BYTES = 128
#: Bytes of a row besides its columns (the dict, its run and its task).
ROW_BYTES = 512
#: Bytes of one local worker process (python-control, sympy, numba and the
#: loop's compiled code imported).
WORKER_BYTES = 300_000_000
#: A study is large from this many runs ...
LARGE_RUNS = 10_000
#: ... or this many output values (runs x points x outputs) on: worth a look
#: at :meth:`StudySize.describe` before it starts (``hysteresis-ftc sweep
#: --check``).
LARGE_VALUES = 10**9


def too_many_runs(runs: int, *, columns: int = 32, available: int | None = None) -> str:
    """Why ``runs`` runs of ``columns`` columns do not fit in memory, or ``""``."""
    available = available_memory() if available is None else available
    need = int(runs) * (ROW_BYTES + COLUMN_BYTES * int(columns))
    if available is None or need <= available:
        return ""
    most = available // (ROW_BYTES + COLUMN_BYTES * int(columns))
    return (f"{int(runs):,} runs would hold about {format_bytes(need)} of results in "
            f"memory, and {format_bytes(available)} are available (at most about "
            f"{most:,} runs of {columns} columns fit)")


@dataclasses.dataclass(frozen=True)
class StudySize:
    """The size of a study, estimated from numbers only.

    Attributes
    ----------
    runs : int
        The design's number of runs.
    n_points : int
        Output times of every run.
    outputs : int
        Output signals of the loop (the values a run computes at each time).
    signals : int
        Outputs and states of the loop (what a run's grid holds).
    columns : int
        Columns of a row of the table (parameters, metrics, status ...).
    workers : int
        Local worker processes, each holding one run's grid at a time.
    resamples : int
        Bootstrap draws of every run's output the analysis holds (0: none).

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Grid, Loop, Study
    >>> study = Study(Loop.paper(1), Grid({"adaptation.Gamma": [5e-4, 5e-2]}), n_points=11)
    >>> size = study.size()
    >>> size.runs, size.large
    (2, False)
    >>> size.describe()
    '2 runs of 11 points (528 output values; 8.19 kB of table in memory)'
    """

    runs: int
    n_points: int
    outputs: int
    signals: int
    columns: int
    workers: int = 1
    resamples: int = 0

    @property
    def output_values(self) -> int:
        """Values the runs compute: runs x points x outputs."""
        return self.runs * self.n_points * self.outputs

    @property
    def table_bytes(self) -> int:
        """Memory the rows and the table of the runs take."""
        return self.runs * (ROW_BYTES + COLUMN_BYTES * self.columns)

    @property
    def run_bytes(self) -> int:
        """Memory one run's output grid takes (:func:`~hysteresis_ftc.simulation.grid_bytes`)."""
        return grid_bytes(self.n_points, self.signals)

    @property
    def analysis_bytes(self) -> int:
        """Memory the bootstrap of the analysis takes (indices drawn, outputs)."""
        return 16 * self.resamples * self.runs

    @property
    def large(self) -> bool:
        """Whether the study is worth announcing before it starts."""
        return self.runs >= LARGE_RUNS or self.output_values >= LARGE_VALUES

    def problem(self, available: int | None = None) -> str:
        """Why the study cannot fit in memory (``available`` bytes), or ``""``."""
        available = available_memory() if available is None else available
        if available is None:
            return ""
        for what, need in (("its runs' rows", self.table_bytes),
                           ("the output grids of its workers", self.workers * self.run_bytes),
                           ("the bootstrap of its analysis", self.analysis_bytes)):
            if need > available:
                return (f"{what} would take about {format_bytes(need)} "
                        f"and {format_bytes(available)} are available ({self.describe()})")
        return ""

    def describe(self) -> str:
        """``"4,000,000 runs of 1,001 points (about 8.0e+10 output values; 1.2 GB of
        table in memory)"``: what a study is about to do, in one line."""
        values = self.output_values
        shown = f"{values:,}" if values < 10**7 else f"about {values:.3g}"
        return (f"{self.runs:,} run{'s' if self.runs != 1 else ''} of {self.n_points:,} "
                f"points ({shown} output values; {format_bytes(self.table_bytes)} of table "
                "in memory)")
