"""A study: its runs, made on an engine, saved as they finish, analysed."""

from __future__ import annotations

import math
import numbers
import os
import pickle
import socket
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ...declare import check_int, check_real, discontinuous_blocks, fail
from ...simulation import SimulationError, check_run_options, simulate
from ..metrics import study_metrics
from . import _objects, _spec
from ._designs import DESIGNS, Design, LocalSensitivity
from ._engines import (
    ENGINES,
    ClusterError,
    DaskEngine,
    batch_length,
    get_engine,
    iter_batches,
)
from ._loop import Loop, ParameterError, built_signature
from ._provenance import callable_id, provenance, run_fingerprint
from ._results import ResultStore, StudyResult, _ranges, rows_to_table
from ._size import StudySize

__all__ = ["Study", "run_study", "load_study", "study_from_spec", "evaluate_run",
           "RunParams"]

_SOLVER_KEYS = _spec.SOLVER_KEYS
_DEFAULT_OUTPUTS = ("ise", "max_abs_e_final")


def _version():
    from ... import __version__
    return __version__


def _resolve_function(ref, what="metric function"):
    """A function (a metric, by default) from a callable or a ``"module:function"`` string."""
    if callable(ref):
        return ref
    if not isinstance(ref, str) or ":" not in ref:
        raise ValueError(f"A {what} must be a callable or a 'module:function' "
                         f"string. Got {ref!r} instead.")
    obj = _objects.import_ref(ref, f"The {what}")
    if not callable(obj):
        raise ValueError(f"The {what} {ref!r} is not callable.")
    return obj


def _function_name(ref):
    if isinstance(ref, str):
        return ref.rpartition(":")[2].rpartition(".")[2]
    return getattr(ref, "__name__", type(ref).__name__)


def _function_ref(ref):
    """``"module:qualname"`` of a metric function (its code is in the fingerprint)."""
    if isinstance(ref, str):
        return ref
    mod, qual = getattr(ref, "__module__", None), getattr(ref, "__qualname__", None)
    return f"{mod}:{qual}" if mod and qual else callable_id(ref)


def _where(exc):
    """``"Type: message (file:line)"`` of an exception, for a row's message."""
    tb = traceback.extract_tb(exc.__traceback__)
    at = f" ({Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
    return f"{type(exc).__name__}: {exc}{at}"


def run_solver(solver, system):
    """The solver keywords of one run: ``solver``, with its ``discontinuous``
    options on top when ``system`` has a block whose output jumps
    (:func:`~._spec.discontinuous_options`)."""
    if solver.get("discontinuous") and discontinuous_blocks(system):
        return _spec.discontinuous_options(solver)
    return {k: v for k, v in solver.items() if k != "discontinuous"}


def evaluate_run(loop: Loop, values: dict[str, Any], *, t_final: float, n_points: int,
                 solver: dict[str, Any], window: float = 1.0, recovery_tol: float = 0.05,
                 functions: Sequence[Any] = ()) -> dict[str, Any]:
    """Build the loop with ``values``, simulate it and compute the metrics.

    Never raises for a bad run: a :class:`~hysteresis_ftc.SimulationError`
    gives ``status = "failed"`` (``"timeout"`` when the wall-clock
    ``timeout`` stopped it), any other exception while building or
    simulating ``status = "error"``, each with its message; the metrics are
    then absent (NaN in the table). A user metric function that raises
    leaves the run ``"ok"`` with the built-in metrics and the other
    functions' values: its message goes into the column
    ``<function>_error`` (empty for a function that worked) and the row's
    ``message``.

    Parameters
    ----------
    loop : Loop
    values : dict
        Parameter values by name.
    t_final, n_points, solver
        Horizon, grid and the solver keywords of :func:`hysteresis_ftc.simulate`;
        ``solver["discontinuous"]``, if given, holds the keywords that replace
        them for a loop with a discontinuous block (see :class:`Study`).
    window, recovery_tol
        Options of :func:`~hysteresis_ftc.studies.metrics.study_metrics`.
    functions : sequence of callables or "module:function" strings
        User metrics ``f(response, params) -> float or dict``, where
        ``params`` maps every parameter name to its value in the run (a
        :class:`RunParams`: the run's values, the loop's fixed ones, and the
        loop's own value of any other name). A float goes in the column named after the
        function, a dict's items in columns named by their keys.

    Returns
    -------
    dict
        The row: metrics, ``success``, ``status``, ``message``, ``t_reached``,
        ``wall_s``.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop, evaluate_run
    >>> row = evaluate_run(Loop.paper(1), {"adaptation.Gamma": 0.05}, t_final=0.05,
    ...                    n_points=11, solver={})
    >>> row["status"], f"{row['ise']:.3g}"
    ('ok', '0.00174')
    """
    start = time.perf_counter()
    row = {"status": "ok", "message": "", "t_reached": math.nan}
    stage = "build"
    try:
        system = loop.build(values)
        stage = "simulate"
        solver = run_solver(solver, system)
        response = simulate(system, t_final, n_points=n_points, **solver)
        row["t_reached"] = float(response.time[-1])
        stage = "metrics"
        metrics = study_metrics(response, window=window,
                                failure_times=loop.failure_times(values),
                                recovery_tol=recovery_tol)
        params = RunParams(loop, {**loop.fixed, **values})
        response.params = params
        response.loop = loop
        response.solver = dict(solver, t_final=t_final, n_points=n_points)
    except SimulationError as exc:
        status = "timeout" if getattr(exc, "reason", None) == "timeout" else "failed"
        row.update(status=status, message=str(exc), t_reached=float(exc.t_reached))
    except Exception as exc:  # noqa: BLE001 - one bad run must not stop the study
        where = _where(exc)
        timeout = solver.get("timeout", 120.0)
        if (stage == "simulate" and timeout is not None
                and time.perf_counter() - start >= timeout):
            # simulate's wall-clock event can make scipy's event location raise
            # instead of stopping; it is the time limit all the same
            row.update(status="timeout", message=f"simulate: the time limit of "
                                                 f"{timeout:g} s was reached ({where})")
        else:
            row.update(status="error", message=f"{stage}: {where}")
    else:
        row.update(metrics)
        errors = []
        for ref in functions:
            name = _function_name(ref)
            try:
                out = _resolve_function(ref)(response, params)
                if isinstance(out, dict):
                    cols = {str(k): _scalar(v) for k, v in out.items()}
                else:
                    cols = {name: _scalar(out)}
            except Exception as exc:  # noqa: BLE001 - the run's other metrics stay
                row[f"{name}_error"] = _where(exc)
                errors.append(f"metric function {name!r}: {_where(exc)}")
            else:
                row.update(cols)
                row[f"{name}_error"] = ""
        row["message"] = "; ".join(errors)
    row["success"] = row["status"] == "ok"
    row["wall_s"] = time.perf_counter() - start
    return row


def _scalar(v):
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, numbers.Real):
        return float(v)
    if hasattr(v, "item") and getattr(v, "size", 2) == 1:
        return float(v.item())
    if isinstance(v, str):
        return v
    raise TypeError(f"A metric function must return a number or a dict of numbers. "
                    f"Got {v!r} instead.")


class RunParams(dict):
    """The parameter values of one run; other names give the loop's value.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop, RunParams
    >>> params = RunParams(Loop.paper(1), {"adaptation.Gamma": 0.01})
    >>> params["adaptation.Gamma"], params["actuator1.chi1"]
    (0.01, 1.0)
    """

    def __init__(self, loop: Loop, values: dict[str, Any]) -> None:
        super().__init__(values)
        self._loop = loop

    def __missing__(self, name):
        return self._loop.nominal(name)


_WORKER_LOOPS: dict[Any, Any] = {}


def warm_worker(loop=None):
    """A worker's first task: import what runs need and, given a ``loop``, build
    and simulate it for an instant (its design, its generated code), so that
    the study's first batch does not pay for them."""
    if loop is None:
        return None
    loop = _WORKER_LOOPS.setdefault(loop.token, loop)
    return evaluate_run(loop, {}, t_final=1e-3, n_points=2, solver={})["status"]


class _SentLoop:
    """A study's loop as its tasks carry it: the loop here, its token and its
    pickle (made once) in a worker.

    A worker that has met the loop (in a task before, or in the process it
    was forked from) takes its own and leaves the pickle alone: unpickling a
    loop rebuilds its blocks.
    """

    __slots__ = ("token", "loop", "_blob")

    def __init__(self, loop):
        self.token, self.loop, self._blob = loop.token, loop, None

    def __getstate__(self):
        if self._blob is None:
            self._blob = pickle.dumps(self.loop)
        return self.token, self._blob

    def __setstate__(self, state):
        (self.token, self._blob), self.loop = state, None

    def resolve(self):
        if self.loop is None:
            self.loop = _WORKER_LOOPS.get(self.token) or pickle.loads(self._blob)
        return self.loop


def _run_batch(task):
    """Evaluate one batch in a worker: ``task = (loop, options, [(run, values, group)])``
    (the loop, or a :class:`_SentLoop` of it)."""
    loop, options, items = task
    if isinstance(loop, _SentLoop):
        loop = loop.resolve()
    loop = _WORKER_LOOPS.setdefault(loop.token, loop)
    if len(_WORKER_LOOPS) > 16:  # keep the cache small
        _WORKER_LOOPS.pop(next(iter(_WORKER_LOOPS)))
        _WORKER_LOOPS[loop.token] = loop
    rows = []
    for run, values, group in items:
        row = {"run": run, "group": group, **values}
        row.update(evaluate_run(loop, values, **options))
        rows.append(row)
    return rows


class Study:
    """A parameter study of a closed loop.

    Parameters
    ----------
    loop : Loop
        The loop to rebuild per run (:meth:`Loop.paper` for the paper's).
    design : Design
        :class:`OneAtATime`, :class:`Grid`, :class:`LocalSensitivity`,
        :class:`Morris`, :class:`Sobol` or :class:`FAST`.
    name : str, default="study"
    description : str, default=""
    t_final : float, > 0, default=10.0
        Horizon of every run, in seconds.
    n_points : int, >= 2, default=1001
        Output grid of every run.
    solver : dict, optional
        ``method``, ``rtol``, ``atol``, ``max_step``, ``timeout``,
        ``state_bound``, ``max_steps``, ``driver`` of
        :func:`hysteresis_ftc.simulate` (its defaults otherwise; a
        :class:`LocalSensitivity` design tightens ``rtol`` and ``atol``).
        ``discontinuous``, a dict of the same keys, replaces them in the
        runs whose loop has a block whose output jumps (the pure sign of
        :func:`~hysteresis_ftc.blocks.sign_robust_controller`), which stall
        every variable-step method: ``{"method": "RK4", "max_step": 1e-5}``
        runs those on a fixed step and leaves the others on the default.
    window : float, > 0, default=1.0
        Final window of the ``max_abs_e_final`` metric.
    recovery_tol : float, > 0, default=0.05
        Error band of the recovery times.
    functions : sequence of callables or "module:function" strings
        User metrics; see :func:`evaluate_run`.
    outputs : sequence of str, optional
        The metrics the design analyses and the plots show; ``ise`` and
        ``max_abs_e_final`` by default.
    spec : dict, optional
        The specification to save (set by :func:`load_study`; built from
        the arguments otherwise).

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop, OneAtATime, Study
    >>> study = Study(Loop.paper(1), OneAtATime({"adaptation.Gamma": [5e-4, 5e-2]}),
    ...               t_final=0.05, n_points=11, name="doc")
    >>> study.size().runs
    2
    >>> result = study.run(engine="serial", progress=False)
    >>> result.n_failed, [f"{ise:.3g}" for ise in result.table["ise"]]
    (0, ['0.00186', '0.00174'])
    """

    def __init__(self, loop: Loop, design: Design, *, name: str = "study",
                 description: str = "", t_final: float = 10.0, n_points: int = 1001,
                 solver: dict[str, Any] | None = None, window: float = 1.0,
                 recovery_tol: float = 0.05, functions: Sequence[Any] = (),
                 outputs: Sequence[str] | None = None,
                 spec: dict[str, Any] | None = None) -> None:
        if not isinstance(loop, Loop):
            raise TypeError(f"The 'loop' parameter of Study must be a Loop. Got "
                            f"{loop!r} instead.")
        if not isinstance(design, Design):
            raise TypeError(f"The 'design' parameter of Study must be a Design "
                            f"({', '.join(sorted(DESIGNS))}). Got {design!r} instead.")
        self.loop, self.design = loop, design
        problem = _spec.name_problem(name)
        if problem:
            raise ValueError(f"The 'name' parameter of Study must be a non-empty string "
                             f"without path separators ({problem}). Got {name!r} instead.")
        self.name, self.description = str(name), str(description)
        checked = check_run_options("Study", t_final=t_final, n_points=n_points,
                                    n_signals=loop.signals()[1])
        grid = {k: checked[k] for k in ("t_final", "n_points")}
        self.t_final, self.n_points = grid["t_final"], grid["n_points"]
        if solver is not None and not isinstance(solver, dict):
            raise TypeError(f"The 'solver' parameter of Study must be a dict of keywords of "
                            f"simulate. Got {solver!r} instead.")
        solver = dict(solver or {})
        unknown = set(solver) - {*_SOLVER_KEYS, "discontinuous"}
        if unknown:
            raise ValueError(f"The 'solver' parameter of Study takes keys among "
                             f"{[*_SOLVER_KEYS, 'discontinuous']}. Got {sorted(unknown)} "
                             "instead.")
        jumps = solver.get("discontinuous")
        if jumps is not None and (not isinstance(jumps, dict)
                                  or set(jumps) - set(_SOLVER_KEYS)):
            raise ValueError(f"The 'solver' parameter of Study takes as 'discontinuous' a "
                             f"dict with keys among {list(_SOLVER_KEYS)}. Got "
                             f"{jumps!r} instead.")
        base = {k: v for k, v in solver.items() if k != "discontinuous"}
        for where, options in (("solver", base),
                               ("solver['discontinuous']",
                                _spec.discontinuous_options(solver) if jumps else None)):
            if options is None:
                continue
            try:
                check_run_options("simulate", **grid, **options)
            except (TypeError, ValueError) as exc:
                kind = TypeError if isinstance(exc, TypeError) else ValueError
                raise kind(f"The 'solver' parameter of Study gives {where} options that "
                           f"simulate refuses: {exc}") from exc
        self.solver = solver
        self.window = check_real("Study", "window", window, low=0.0, closed="neither")
        self.recovery_tol = check_real("Study", "recovery_tol", recovery_tol, low=0.0,
                                       closed="neither")
        if isinstance(functions, (str, bytes)) or not np.iterable(functions):
            raise TypeError(f"The 'functions' parameter of Study must be a sequence of "
                            f"callables or 'module:function' strings. Got {functions!r} "
                            "instead.")
        self.functions = list(functions)
        for ref in self.functions:
            _resolve_function(ref)
        if outputs is None:
            outputs = list(_DEFAULT_OUTPUTS)
        if isinstance(outputs, (str, bytes)) or not np.iterable(outputs) \
                or not list(outputs) or not all(isinstance(o, str) for o in outputs):
            raise TypeError(f"The 'outputs' parameter of Study must be a non-empty sequence "
                            f"of metric names. Got {outputs!r} instead.")
        self.outputs = list(outputs)
        self._spec = spec

    # ----------------------------------------------------------------- spec
    def spec(self) -> dict[str, Any]:
        """The specification, as a study file holds it (see :doc:`/user_guide/study_files`)."""
        if self._spec is not None:
            return self._spec
        d = self.design.to_dict()
        loop = self.loop.describe()
        return {
            "study": {"name": self.name, "description": self.description,
                      "design": self.design.kind, "outputs": list(self.outputs)},
            "loop": loop,
            "simulation": {"t_final": self.t_final, "n_points": self.n_points,
                           **self.solver},
            "metrics": {"window": self.window, "recovery_tol": self.recovery_tol,
                        "functions": [_function_ref(f) for f in self.functions]},
            "design": {k: v for k, v in d["design"].items() if k != "kind"},
            "parameters": d["parameters"],
        }

    def solver_options(self) -> dict[str, Any]:
        """The solver keywords of every run (with the design's changes).

        ``driver`` is always among them (``"auto"`` by default), so that the
        fingerprint of a study's rows differs from that of rows made before
        :func:`~hysteresis_ftc.simulate` integrated on CVODE.
        """
        solver = {"rtol": 1e-6, "atol": 1e-8, "driver": "auto", **self.solver}
        solver.update(self.design.solver_overrides(solver))
        return solver

    def runs(self) -> list[tuple[int, dict[str, Any], str]]:
        """``[(run, values, group), ...]`` of the design."""
        return list(self.iter_runs())

    def iter_runs(self) -> Iterator[tuple[int, dict[str, Any], str]]:
        """The runs of :meth:`runs` one by one, as the design makes them."""
        return ((i, values, group) for i, (values, group)
                in enumerate(self.design.iter_runs(self.loop)))

    def size(self, workers: int = 1) -> StudySize:
        """The study's size, estimated without listing its runs (a :class:`StudySize`).

        ``workers`` local processes each hold one run's output grid.
        """
        outputs, signals = self.loop.signals()
        known, _ = self.metric_names()
        return StudySize(runs=self.design.count(), n_points=self.n_points, outputs=outputs,
                         signals=signals,
                         columns=len(known) + len(self.design.parameters()) + 8,
                         workers=workers,
                         resamples=int(getattr(self.design, "num_resamples", 0)))

    def check_size(self, workers: int = 1) -> None:
        """Refuse, before anything is listed or allocated, a study that the
        machine's memory cannot hold (``ValueError``, with the estimate)."""
        problem = self.size(workers).problem()
        if problem:
            raise ValueError(f"The study {self.name!r} is too large for this machine: "
                             f"{problem}.")

    def check(self) -> None:
        """Validate every run's names and values; raises :class:`ParameterError`.

        Every distinct value of every parameter is checked, and the loop
        built at the ends of their ranges (:meth:`Loop.check_values`),
        without listing the runs.
        """
        self.loop.check_values(self.design.values_by_name(self.loop),
                               self.design.probe_runs(self.loop))

    # ------------------------------------------------------------------ run
    def code(self) -> list[Any]:
        """The user's functions whose code decides the rows: metrics, loop factory."""
        funcs = [_resolve_function(f) for f in self.functions]
        factory = ((self._spec or {}).get("loop") or {}).get("factory")
        if factory is not None:
            funcs.append(_resolve_function(factory, "loop factory"))
        return funcs

    def fingerprint(self) -> str:
        """The fingerprint of this study's rows, the same in every process.

        It covers the loop, the simulation and solver options, the metrics
        with the code of the user's functions, the design and its
        parameters (not the name, the description or the outputs); every
        saved chunk carries it, and a folder whose results have another is
        refused (:class:`~hysteresis_ftc.studies.sweep.ForeignResultsError`).
        """
        return run_fingerprint(self.spec(), solver=self.solver_options(),
                               functions=self.code(), model=self.loop.model)

    def metric_names(self) -> tuple[list[str], bool]:
        """``(names, open_ended)``: the metrics every run has, and whether user
        functions may add others (a function returning a dict names its own)."""
        import control as ct

        system = self.loop.build({})
        fake = ct.TimeResponseData(
            np.array([0.0, 1.0]), np.zeros((system.noutputs, 2)), None, None,
            issiso=False, output_labels=system.output_labels)
        names = list(study_metrics(fake, window=self.window, recovery_tol=self.recovery_tol,
                                   failure_times={j: 0.5 for j in range(self.loop.model.m)}))
        names += [_function_name(f) for f in self.functions]
        return names, bool(self.functions)

    def check_outputs(self) -> list[str]:
        """The outputs that are not metrics of the runs; raises ``ValueError``
        for those no run can have, returns those a user function may still make."""
        known, open_ended = self.metric_names()
        unknown = [o for o in self.outputs if o not in known]
        if unknown and not open_ended:
            raise ValueError(
                f"The 'outputs' parameter of Study must name metrics of the runs "
                f"({', '.join(known)}). Got {unknown!r} instead.")
        return unknown

    def run(self, out: str | os.PathLike[str] | None = None, *, engine: Any = "joblib",
            workers: int | None = None, scheduler: Any = None,
            batch_size: int | None = None, progress: bool = True, resume: bool = True,
            retry_timeouts: bool = True, plot: bool = False) -> StudyResult:
        """Make the runs and analyse them.

        Parameters
        ----------
        out : path, optional
            Directory for ``study.json``, ``chunks/``, ``results.parquet`` and
            ``results.csv``;
            nothing is written without it. A directory that holds an
            interrupted run of the same study (the same fingerprint, see
            :meth:`fingerprint`) is resumed; one that holds another study's
            results is refused before anything is touched. One sweep at a
            time may use a directory (a lock with the owner's pid and host;
            the lock of a killed sweep is taken over).
        engine : {"joblib", "serial", "dask"} or engine object, default="joblib"
        workers : int, optional
            Worker processes (all cores by default).
        scheduler : str or distributed object, optional
            Dask scheduler address, ``Client`` or cluster (``engine="dask"``);
            it is never shut down by the study. For the timeouts of a
            cluster, give a :class:`~hysteresis_ftc.studies.sweep.DaskEngine`
            as ``engine``.
        batch_size : int, optional
            Runs per task; by default about ten tasks per worker, at most 32
            runs each.
        progress : bool, default=True
            Show a progress bar (runs done, failures, time left) on stderr.
        resume : bool, default=True
            Reuse the finished runs saved in ``out``. ``False`` starts
            afresh, without deleting anything: the previous results
            (``study.json``, ``chunks/``, ``results.parquet``, ``results.csv``,
            ``plot.png``)
            are moved into ``out/previous-<UTC time>/``.
        retry_timeouts : bool, default=True
            On resume, make again the runs saved with ``status =
            "timeout"`` (stopped by the wall-clock ``timeout``, which
            depends on the machine's load); ``False`` keeps them.
        plot : bool, default=False
            Also draw every output (:func:`plot_study`) into ``out/plot.png``,
            written atomically like the other files, while the folder is
            still this sweep's.

        Returns
        -------
        StudyResult

        Raises
        ------
        ParameterError
            Before any run, for an unknown name or a value outside its domain.
        hysteresis_ftc.errors.ParameterError
            Before anything starts, for an argument here outside its domain
            (``workers`` and ``batch_size`` integers >= 1, ``engine`` a known
            name), naming it;
            :class:`~hysteresis_ftc.errors.ParameterTypeError` for one of the
            wrong kind (the switches are ``True`` or ``False``).
        ValueError
            Before any run, for an output that no run can have, a study too
            large for the machine's memory (:meth:`size` says why), or a
            folder that holds another study's results
            (:class:`~hysteresis_ftc.studies.sweep.ForeignResultsError`).
        OSError
            :class:`~hysteresis_ftc.studies.sweep.StudyFolderError` for a
            folder that is a file or cannot be written (a full disk: the
            runs saved so far are kept; at the end of the study,
            :class:`~hysteresis_ftc.studies.sweep.StudySaveError`, which says
            what is saved and carries the result), and
            :class:`~hysteresis_ftc.studies.sweep.FolderInUseError` for a
            folder another sweep holds.
        ClusterError
            A Dask scheduler that cannot be reached, is lost, or has no
            worker left (the runs saved so far are kept; the message says
            how to resume).
        """
        _check_run_arguments(out=out, engine=engine, workers=workers,
                             batch_size=batch_size, progress=progress, resume=resume,
                             retry_timeouts=retry_timeouts, plot=plot)
        eng = get_engine(engine, workers=workers, scheduler=scheduler)
        self.check_size(1 if isinstance(eng, DaskEngine) and scheduler is not None
                        else eng.workers)
        if hasattr(eng, "start"):
            eng.start(warm_worker, self.loop)  # the workers start while this process works
        self.check()
        n_runs, columns = self.design.count(), self.design.columns()
        pending_outputs = self.check_outputs()
        spec = self.spec()
        solver = self.solver_options()
        options = dict(t_final=self.t_final, n_points=self.n_points, solver=solver,
                       window=self.window, recovery_tol=self.recovery_tol,
                       functions=list(self.functions))
        code = self.code()
        fp = run_fingerprint(spec, solver=solver, functions=code, model=self.loop.model)
        store = None
        done: dict[int, dict[str, Any]] = {}
        session = {"id": None, "started": time.time(), "host": socket.gethostname(),
                   "pid": os.getpid(), "engine": eng.describe(), "provenance": provenance()}
        meta = {"version": _version(), "engine": eng.describe(), "n_runs": n_runs,
                "solver": solver, "seed": getattr(self.design, "seed", None),
                "provenance": provenance(), "code": [callable_id(f) for f in code]}
        key_spec = {k: v for k, v in spec.items() if k != "engine"}
        made: set[int] = set()

        def sessions(status):
            if store is None:
                return []
            now = dict(session, id=store.session, engine=eng.describe(),
                       runs=_ranges(made), status=status)
            return [*store.sessions(), now]

        if out is not None:
            store = ResultStore(out)
            store.open(key_spec, dict(meta, sessions=[]), fingerprint=fp,
                       code=meta["code"], fresh=not resume, study=self.name,
                       session=session)
        try:
            if store is not None:
                store.write_meta(key_spec, dict(meta, sessions=sessions("running")),
                                 status="running")
                retry = ("timeout",) if retry_timeouts else ()
                saved = store.done(retry=retry)
                done = _matching(saved, self.iter_runs()) if saved else {}
            todo = (r for r in self.iter_runs() if r[0] not in done)
            rows = list(done.values())
            n_failed = sum(r.get("status") != "ok" for r in rows)
            bar = _progress(progress, total=n_runs, initial=len(rows), desc=self.name)
            bar.set_postfix(failed=n_failed)
            try:
                if len(done) < n_runs:
                    size = batch_length(n_runs - len(done), eng.workers, batch_size)
                    sent = _SentLoop(self.loop)
                    tasks = ((sent, options, b) for b in iter_batches(todo, size))
                    try:
                        if isinstance(eng, DaskEngine):
                            eng.client()
                        for chunk in eng.map(_run_batch, tasks):
                            if store is not None:
                                store.write_chunk(chunk)
                            made.update(int(r["run"]) for r in chunk)
                            rows.extend(chunk)
                            n_failed += sum(r["status"] != "ok" for r in chunk)
                            bar.update(len(chunk))
                            bar.set_postfix(failed=n_failed)
                            if pending_outputs:
                                pending_outputs = _check_pending(pending_outputs, chunk,
                                                                 columns)
                    except ClusterError as exc:
                        raise _cluster_gone(exc, out, len(rows), n_runs) from exc
            finally:
                bar.close()
                eng.close()
            table = rows_to_table(rows, columns)
            analysis = self.design.analyse(table, self.loop, self.outputs, solver)
            result = StudyResult(name=self.name, design=self.design.kind, table=table,
                                 parameters=tuple(self.design.parameters()),
                                 outputs=tuple(self.outputs), analysis=analysis, spec=spec,
                                 version=_version(),
                                 out_dir=None if out is None else str(out))
            if store is not None:
                meta.update(engine=eng.describe(), sessions=sessions("complete"))
                meta["sessions"][-1]["finished"] = time.time()
                store.finish(table, key_spec, meta, analysis, result=result)
                if plot:
                    result = _write_plot(store, result)
        except BaseException as exc:
            if store is not None:
                store.mark_interrupted(key_spec, dict(meta, sessions=sessions("interrupted")),
                                       _one_line(exc))
            raise
        finally:
            if store is not None:
                store.close()
        return result

    def __repr__(self):
        return (f"Study({self.name!r}, {self.loop!r}, {type(self.design).__name__}, "
                f"{len(self.runs())} runs, t_final={self.t_final:g})")


def _check_run_arguments(*, out, engine, workers, batch_size, **flags):
    """Refuse an argument of :meth:`Study.run` of the wrong kind or outside its
    domain, naming it, before anything is started or written."""
    caller = "Study.run"
    if out is not None and not isinstance(out, (str, os.PathLike)):
        fail(caller, "out", "a folder's path (a str or os.PathLike) or None", out, TypeError)
    if isinstance(engine, str) or not (hasattr(engine, "map") and hasattr(engine, "close")):
        if not isinstance(engine, str) or engine not in ENGINES:
            fail(caller, "engine", f"one of {sorted(ENGINES)} or an engine object", engine,
                 ValueError if isinstance(engine, str) else TypeError)
    for name, value in (("workers", workers), ("batch_size", batch_size)):
        if value is not None:
            check_int(caller, name, value, low=1)
    for name, value in flags.items():
        if not isinstance(value, (bool, np.bool_)):
            fail(caller, name, "True or False", value, TypeError)


def _one_line(exc):
    """What stopped a session, for its record: ``"Type: first line of the message"``."""
    text = str(exc).strip().splitlines()
    line = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
    return line if len(line) <= 300 else line[:297] + "..."


def _cluster_gone(exc, out, saved, total):
    """:class:`ClusterError` ``exc`` with what is kept and how to resume."""
    if exc.reason == "no_workers":
        how = (f"start workers for it (dask worker {exc.scheduler}) and run the same "
               "command again to resume (--wait-for-workers waits for them)")
    elif exc.reason == "workers_died":
        how = "see the workers' logs, then run the same command again to resume"
    else:
        how = "run the same command again once the scheduler is up to resume"
    kept = (f"the {saved} of {total} runs saved in {str(out)!r} are kept"
            if out is not None else f"{saved} of {total} runs were made (no folder kept them)")
    return ClusterError(f"{exc}; {kept}: {how}.", scheduler=exc.scheduler, reason=exc.reason)


def _write_plot(store, result):
    """Draw every output of ``result`` into ``plot.png`` of the store, atomically.

    Returns the result with ``plot`` set to the file (``plot_note`` saying
    why there is none when the table gives nothing to draw).
    """
    import dataclasses
    import io

    import matplotlib.pyplot as plt

    from ._plots import plot_study

    try:
        fig = plot_study(result)
    except ValueError as exc:
        return dataclasses.replace(result, plot_note=str(exc))
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=200, bbox_inches="tight")
    finally:
        plt.close(fig)
    store.write_plot(buf.getvalue(), result=result)
    return dataclasses.replace(result, plot=str(store.out_dir / "plot.png"))


def _check_pending(pending, chunk, parameters):
    """The outputs still unseen after ``chunk``; raises once an ok row lacks one."""
    ok = [r for r in chunk if r.get("status") == "ok"]
    if not ok:
        return pending
    seen = dict.fromkeys(k for r in ok for k in r)
    missing = [o for o in pending if o not in seen]
    if missing:
        skip = {"run", "group", "status", "message", "success", "t_reached", "wall_s",
                *parameters}
        metrics = [k for k in seen if k not in skip and not k.endswith("_error")]
        raise ValueError(
            f"The 'outputs' parameter of Study must name metrics of the runs "
            f"({', '.join(metrics)}). Got {missing!r} instead (the runs saved so far "
            "are kept and are resumed once 'outputs' is fixed).")
    return []


def _matching(saved, runs):
    """The saved rows whose parameters are those of the same run now."""
    out = {}
    for run, values, _ in runs:
        row = saved.get(run)
        if row is None:
            continue
        if all(_same(row.get(k), v) for k, v in values.items()):
            out[run] = row
    return out


def _same(a, b):
    if isinstance(a, numbers.Real) and isinstance(b, numbers.Real):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


class _NoBar:
    def update(self, n):
        pass

    def set_postfix(self, **kw):
        pass

    def close(self):
        pass


def _progress(enabled, **kw):
    if not enabled:
        return _NoBar()
    from tqdm.auto import tqdm
    return tqdm(unit="run", smoothing=0.1, **kw)


def load_study(path_or_spec: str | os.PathLike[str] | dict[str, Any], *,
               source: str | None = None) -> Study:
    """A :class:`Study` from a study file (TOML) or an already parsed dict.

    ``source`` names a dict's origin in error messages (a file's path is
    its own name).

    Raises
    ------
    SpecError
        Naming the offending key (also for an unknown parameter name or a
        value outside its domain).

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import load_study
    >>> study = load_study({"study": {"name": "doc", "design": "oat"}, "loop": {"case": 1},
    ...                     "simulation": {"t_final": 0.05, "n_points": 11},
    ...                     "parameters": {"adaptation.Gamma": [5e-4, 5e-2]}})
    >>> study
    Study('doc', Loop.paper(1, gain='bounded'), OneAtATime, 2 runs, t_final=0.05)
    """
    spec, source = _spec.load(path_or_spec, name=source)
    return study_from_spec(spec, source)


def run_study(study: Study | str | os.PathLike[str] | dict[str, Any],
              out: str | os.PathLike[str] | None = None, **kwargs: Any) -> StudyResult:
    """Run a :class:`Study`, a study file or a parsed spec; see :meth:`Study.run`.

    The ``[engine]`` table of a study file gives the defaults of ``engine``,
    ``workers``, ``scheduler`` and ``batch_size``; keywords given here win.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import run_study
    >>> spec = {"study": {"name": "doc", "design": "oat"}, "loop": {"case": 1},
    ...         "simulation": {"t_final": 0.05, "n_points": 11},
    ...         "parameters": {"adaptation.Gamma": [5e-4, 5e-2]}}
    >>> result = run_study(spec, engine="serial", progress=False)
    >>> list(result.table["status"])
    ['ok', 'ok']
    """
    if not isinstance(study, Study):
        study = load_study(study)
    eng = dict((study._spec or {}).get("engine", {}))
    defaults = {"engine": eng.get("name", "joblib"), "workers": eng.get("workers"),
                "scheduler": eng.get("scheduler"), "batch_size": eng.get("batch_size")}
    for k, v in defaults.items():
        if kwargs.get(k) is None and v is not None:
            kwargs[k] = v
    return study.run(out, **kwargs)


def _error_text(exc):
    """An exception as one line for a study file's message: its own message for
    the errors of bad input, with its type for any other."""
    text = " ".join(str(exc).split())
    if isinstance(exc, (TypeError, ValueError)) and text:
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _with_objects(c, loop, lp):
    """``loop`` with the actuators, failures and choices of the ``[loop]`` table."""
    m = loop.model.m
    convert = {"actuators": _objects.actuators_from_spec,
               "failures": _objects.failures_from_spec,
               "controller": lambda spec, m: _objects.controller_from_spec(spec, loop.model)}
    overrides, choices = {}, {}
    for keyword in ("actuators", "failures", "controller"):
        if keyword in lp:
            try:
                overrides[keyword] = convert[keyword](lp[keyword], m)
            except Exception as exc:  # noqa: BLE001 - a user's factory may raise anything
                c.error(f"loop.{keyword}", f"is not usable: {_error_text(exc)}")
    if "lag" in lp:
        overrides["lag"] = lp["lag"]
    for keyword, alternatives in lp.get("choices", {}).items():
        choices[keyword] = {}
        for name, value in alternatives.items():
            try:
                choices[keyword][name] = convert[keyword](value, m)
            except Exception as exc:  # noqa: BLE001 - as above
                c.error(_spec.qualified_key("loop", "choices", keyword, name),
                        f"is not usable: {_error_text(exc)}")
    if not overrides and not choices:
        return loop
    try:
        if "case" in lp:
            return Loop.paper(lp["case"], gain=lp["gain"], choices=choices or None,
                              **overrides)
        return Loop(loop.model, choices=choices or None, **{**loop.kwargs, **overrides})
    except Exception as exc:  # noqa: BLE001 - reported with the key
        c.error("loop.choices" if choices else f"loop.{next(iter(overrides))}",
                f"does not make a loop: {_error_text(exc)}")


def _base_loop(c, lp):
    """The loop of the ``[loop]`` table's ``case`` or ``factory``, with its gain."""
    if "case" in lp:
        try:
            return Loop.paper(lp["case"], gain=lp["gain"])
        except Exception as exc:  # noqa: BLE001 - reported with the key
            c.error("loop.gain", f"does not make the paper's loop: {_error_text(exc)}")
    try:
        factory = _resolve_function(lp["factory"], "loop factory")
    except ValueError as exc:
        c.error("loop.factory", f"is not usable: {_error_text(exc)}")
    try:
        loop = factory()
    except Exception as exc:  # noqa: BLE001 - the user's factory, reported with the key
        c.error("loop.factory", f"could not make a Loop: {_error_text(exc)}")
    if not isinstance(loop, Loop):
        c.error("loop.factory", f"must return a Loop; got {loop!r}")
    return loop


def _probe(c, loop, name, values):
    """Build ``loop`` at the ends of a parameter's ``values`` (its smallest and
    largest, or each value of a non-numeric one); refuse, naming the key, a
    value outside its domain and a parameter whose values all make one loop."""
    key = _spec.qualified_key("parameters", name)
    nums = [v for v in values if isinstance(v, numbers.Real) and not isinstance(v, bool)]
    probes = [min(nums), max(nums)] if len(nums) == len(values) else list(values)
    built = {}
    for v in dict.fromkeys(probes):
        try:
            built[v] = loop.build({name: v})
        except ParameterError as exc:
            c.error(key, f"has a value outside its domain: {_error_text(exc)}")
        except Exception as exc:  # noqa: BLE001 - any failure to build, with the key
            c.error(key, f"has a value that does not make a loop ({name} = {v!r}): "
                         f"{_error_text(exc)}")
    canonical = loop.canonical(name)
    if len(built) > 1 and len(nums) == len(values) and canonical != "case" \
            and not canonical.startswith("gain") and canonical not in loop.choices:
        signatures = {built_signature(system) for system in built.values()}
        if len(signatures) == 1:
            c.error(key, f"does not act on the loop: its values {probes[0]!r} and "
                         f"{probes[-1]!r} make the same blocks, so every run would be "
                         "the same (is the block it belongs to in this loop?)")


def study_from_spec(spec: dict[str, Any], source: str = "<spec>") -> Study:
    """The :class:`~hysteresis_ftc.studies.sweep.Study` of a parsed spec.

    Everything that can be checked before a run is checked here, each error
    a :class:`~hysteresis_ftc.studies.sweep.SpecError` naming its key: the
    loop, its fixed values and the metric functions; every parameter name;
    the ends of every range, by building the loop there (and a parameter
    whose ends make the same loop, which would not act); the solver options
    against the loop's output grid (:func:`~hysteresis_ftc.simulation.check_run_options`);
    the study's size against the machine's memory.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import parse_spec, study_from_spec
    >>> spec = parse_spec({"study": {"name": "doc", "design": "grid"}, "loop": {"case": 2},
    ...                    "parameters": {"adaptation.Gamma": [5e-4, 5e-2],
    ...                                   "lag.tau": [1e-3, 2e-3]}})
    >>> study = study_from_spec(spec)
    >>> study.design.count(), study.t_final
    (4, 10.0)
    """
    c = _spec.Checker(source)
    lp = spec["loop"]
    loop = _with_objects(c, _base_loop(c, lp), lp)
    for name, value in lp["set"].items():
        try:
            loop = loop.fix({name: value})
        except Exception as exc:  # noqa: BLE001 - reported with the key
            c.error(_spec.qualified_key("loop", "set", name),
                    f"is not usable: {_error_text(exc)}")
    for i, ref in enumerate(spec["metrics"]["functions"]):
        try:
            _resolve_function(ref)
        except ValueError as exc:
            c.error(f"metrics.functions[{i}]", f"is not usable: {exc}")

    kind = spec["study"]["design"]
    params = spec["parameters"]
    for name in params:
        try:
            loop.canonical(name)
        except ParameterError as exc:
            c.error(_spec.qualified_key("parameters", name),
                    f"is not a parameter of the loop: {exc}")
    for name, value in params.items():
        if value == "loop":
            continue
        ends = (value if isinstance(value, list) else
                [value["low"], value["high"]] if isinstance(value, dict) else [value])
        _probe(c, loop, name, ends)

    sim = spec["simulation"]
    solver = {k: v for k, v in sim.items() if k not in ("t_final", "n_points")}
    n_signals = loop.signals()[1]
    checks = [({k: v for k, v in solver.items() if k != "discontinuous"}, None)]
    if solver.get("discontinuous"):
        checks.append((_spec.discontinuous_options(solver), solver["discontinuous"]))
    for options, jumps in checks:
        try:
            check_run_options("simulate", t_final=sim["t_final"], n_points=sim["n_points"],
                              n_signals=n_signals, **options)
        except (TypeError, ValueError) as exc:
            c.error(*_spec.simulate_key(exc, sim, jumps))
    d = spec["design"]
    make: Callable[..., Design] = DESIGNS[kind]  # the constructors differ by design
    try:
        if kind in ("oat", "grid"):
            design = make(params)
        elif kind == "local":
            at = {n: v for n, v in params.items() if v != "loop"}
            design = LocalSensitivity(list(params), at=at, **d)
        else:
            bounds = {n: (v["low"], v["high"]) for n, v in params.items()}
            design = make(bounds, **d)
    except (TypeError, ValueError) as exc:
        c.error("design", f"is not usable: {_error_text(exc)}")
    st, met = spec["study"], spec["metrics"]
    study = Study(loop, design, name=st["name"], description=st["description"],
                  t_final=sim["t_final"], n_points=sim["n_points"], solver=solver,
                  window=met["window"], recovery_tol=met["recovery_tol"],
                  functions=met["functions"], outputs=st["outputs"], spec=spec)
    known, open_ended = study.metric_names()
    unknown = [o for o in study.outputs if o not in known]
    if unknown and not open_ended:
        c.error("study.outputs", f"names {', '.join(map(repr, unknown))}, not a metric of "
                f"the runs; the metrics are: {', '.join(known)}")
    problem = study.size().problem()
    if problem:
        c.error("design" if kind in ("morris", "sobol", "fast") else "parameters",
                f"makes a study too large for this machine: {problem}")
    return study
