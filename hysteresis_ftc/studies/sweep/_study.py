"""A study: its runs, made on an engine, saved as they finish, analysed."""

from __future__ import annotations

import math
import numbers
import os
import socket
import time
import traceback
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ...declare import discontinuous_blocks
from ...simulation import DRIVER_CLASSES, SimulationError, method_conflict, simulate
from ..metrics import study_metrics
from . import _objects, _spec
from ._designs import DESIGNS, Design, LocalSensitivity
from ._engines import DaskEngine, batches, get_engine
from ._loop import Loop, ParameterError
from ._provenance import callable_id, provenance, run_fingerprint
from ._results import ResultStore, StudyResult, _ranges, rows_to_table

__all__ = ["Study", "run_study", "load_study", "study_from_spec", "evaluate_run",
           "RunParams"]

_SOLVER_KEYS = ("method", "rtol", "atol", "max_step", "timeout", "state_bound",
                "max_steps", "driver", "discontinuous")
_DEFAULT_OUTPUTS = ("ise", "max_abs_e_final")


def _version():
    from ... import __version__
    return __version__


def _resolve_function(ref):
    """A metric function from a callable or a ``"module:function"`` string."""
    if callable(ref):
        return ref
    if not isinstance(ref, str) or ":" not in ref:
        raise ValueError(f"A metric function must be a callable or a 'module:function' "
                         f"string. Got {ref!r} instead.")
    obj = _objects.import_ref(ref, "The metric function")
    if not callable(obj):
        raise ValueError(f"The metric function {ref!r} is not callable.")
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
    options on top when ``system`` has a block whose output jumps (a
    ``method`` there without a ``driver`` takes the first driver that
    offers it: ``"RK4"`` its own compiled driver, the others ``solve_ivp``)."""
    solver = dict(solver)
    jumps = solver.pop("discontinuous", None)
    if jumps and discontinuous_blocks(system):
        solver.update(jumps)
        if "method" in jumps and "driver" not in jumps:
            solver["driver"] = next((name for name, cls in DRIVER_CLASSES.items()
                                     if jumps["method"] in cls.methods),
                                    "input_output_response")
    return solver


def evaluate_run(loop, values, *, t_final, n_points, solver, window=1.0,
                 recovery_tol=0.05, functions=()):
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
    """The parameter values of one run; other names give the loop's value."""

    def __init__(self, loop, values):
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


def _run_batch(task):
    """Evaluate one batch in a worker: ``task = (loop, options, [(run, values, group)])``."""
    loop, options, items = task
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
    """

    def __init__(self, loop, design, *, name="study", description="", t_final=10.0,
                 n_points=1001, solver=None, window=1.0, recovery_tol=0.05,
                 functions=(), outputs=None, spec=None):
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
        if not (isinstance(t_final, numbers.Real) and t_final > 0):
            raise ValueError(f"The 't_final' parameter of Study must be a float > 0. "
                             f"Got {t_final!r} instead.")
        if not (isinstance(n_points, numbers.Integral) and n_points >= 2):
            raise ValueError(f"The 'n_points' parameter of Study must be an integer >= 2. "
                             f"Got {n_points!r} instead.")
        self.t_final, self.n_points = float(t_final), int(n_points)
        solver = dict(solver or {})
        unknown = set(solver) - set(_SOLVER_KEYS)
        if unknown:
            raise ValueError(f"The 'solver' parameter of Study takes keys among "
                             f"{list(_SOLVER_KEYS)}. Got {sorted(unknown)} instead.")
        jumps = solver.get("discontinuous")
        if jumps is not None and (not isinstance(jumps, dict) or "discontinuous" in jumps
                                  or set(jumps) - set(_SOLVER_KEYS)):
            raise ValueError(f"The 'solver' parameter of Study takes as 'discontinuous' a "
                             f"dict with keys among {list(_SOLVER_KEYS[:-1])}. Got "
                             f"{jumps!r} instead.")
        for where, options in (("solver", solver), ("solver['discontinuous']", jumps or {})):
            why = method_conflict(options.get("driver"), options.get("method"))
            if why:
                raise ValueError(f"The 'solver' parameter of Study gives {where} both "
                                 f"driver='cvode' and method={options['method']!r}: {why}.")
        self.solver = solver
        self.window, self.recovery_tol = float(window), float(recovery_tol)
        self.functions = list(functions)
        for ref in self.functions:
            _resolve_function(ref)
        if outputs is None:
            outputs = list(_DEFAULT_OUTPUTS)
        self.outputs = [str(o) for o in outputs]
        self._spec = spec

    # ----------------------------------------------------------------- spec
    def spec(self):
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

    def solver_options(self):
        """The solver keywords of every run (with the design's changes).

        ``driver`` is always among them (``"auto"`` by default), so that the
        fingerprint of a study's rows differs from that of rows made before
        :func:`~hysteresis_ftc.simulate` integrated on CVODE.
        """
        solver = {"rtol": 1e-6, "atol": 1e-8, "driver": "auto", **self.solver}
        solver.update(self.design.solver_overrides(solver))
        return solver

    def runs(self):
        """``[(run, values, group), ...]`` of the design."""
        return [(i, values, group) for i, (values, group)
                in enumerate(self.design.runs(self.loop))]

    def check(self):
        """Validate every run's names and values; raises :class:`ParameterError`."""
        runs = self.runs()
        self.loop.check([values for _, values, _ in runs])
        return runs

    # ------------------------------------------------------------------ run
    def code(self):
        """The user's functions whose code decides the rows: metrics, loop factory."""
        funcs = [_resolve_function(f) for f in self.functions]
        factory = ((self._spec or {}).get("loop") or {}).get("factory")
        if factory is not None:
            funcs.append(_resolve_function(factory))
        return funcs

    def fingerprint(self):
        """The fingerprint of this study's rows, the same in every process.

        It covers the loop, the simulation and solver options, the metrics
        with the code of the user's functions, the design and its
        parameters (not the name, the description or the outputs); every
        saved chunk carries it, and a folder whose results have another is
        refused (:class:`~hysteresis_ftc.studies.sweep.ForeignResultsError`).
        """
        return run_fingerprint(self.spec(), solver=self.solver_options(),
                               functions=self.code(), model=self.loop.model)

    def metric_names(self):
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

    def check_outputs(self):
        """The outputs that are not metrics of the runs; raises ``ValueError``
        for those no run can have, returns those a user function may still make."""
        known, open_ended = self.metric_names()
        unknown = [o for o in self.outputs if o not in known]
        if unknown and not open_ended:
            raise ValueError(
                f"The 'outputs' parameter of Study must name metrics of the runs "
                f"({', '.join(known)}). Got {unknown!r} instead.")
        return unknown

    def run(self, out=None, *, engine="joblib", workers=None, scheduler=None,
            batch_size=None, progress=True, resume=True, retry_timeouts=True):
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
            it is never shut down by the study.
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

        Returns
        -------
        StudyResult

        Raises
        ------
        ParameterError
            Before any run, for an unknown name or a value outside its domain.
        ValueError
            Before any run, for an output that no run can have, or a folder
            that holds another study's results
            (:class:`~hysteresis_ftc.studies.sweep.ForeignResultsError`).
        OSError
            :class:`~hysteresis_ftc.studies.sweep.StudyFolderError` for a
            folder that is a file or cannot be written (a full disk: the
            runs saved so far are kept), and
            :class:`~hysteresis_ftc.studies.sweep.FolderInUseError` for a
            folder another sweep holds.
        """
        eng = get_engine(engine, workers=workers, scheduler=scheduler)
        if hasattr(eng, "start"):
            eng.start(warm_worker, self.loop)  # the workers start while this process works
        runs = self.check()
        pending_outputs = self.check_outputs()
        spec = self.spec()
        solver = self.solver_options()
        options = dict(t_final=self.t_final, n_points=self.n_points, solver=solver,
                       window=self.window, recovery_tol=self.recovery_tol,
                       functions=list(self.functions))
        code = self.code()
        fp = run_fingerprint(spec, solver=solver, functions=code, model=self.loop.model)
        store = None
        done = {}
        session = {"id": None, "started": time.time(), "host": socket.gethostname(),
                   "pid": os.getpid(), "engine": eng.describe(), "provenance": provenance()}
        meta = {"version": _version(), "engine": eng.describe(), "n_runs": len(runs),
                "solver": solver, "seed": getattr(self.design, "seed", None),
                "provenance": provenance(), "code": [callable_id(f) for f in code]}
        key_spec = {k: v for k, v in spec.items() if k != "engine"}
        made = set()

        def sessions(status):
            if store is None:
                return []
            now = dict(session, id=store.session, engine=eng.describe(),
                       runs=_ranges(made), status=status)
            return [*store.sessions(), now]

        if out is not None:
            store = ResultStore(out)
            store.open(key_spec, dict(meta, sessions=[]), fingerprint=fp,
                       code=meta["code"], fresh=not resume, study=self.name)
        try:
            if store is not None:
                store.write_meta(key_spec, dict(meta, sessions=sessions("running")),
                                 status="running")
                retry = ("timeout",) if retry_timeouts else ()
                done = _matching(store.done(retry=retry), runs)
            todo = [r for r in runs if r[0] not in done]
            rows = list(done.values())
            n_failed = sum(r.get("status") != "ok" for r in rows)
            bar = _progress(progress, total=len(runs), initial=len(rows), desc=self.name)
            bar.set_postfix(failed=n_failed)
            try:
                if todo:
                    if isinstance(eng, DaskEngine):
                        eng.client()
                    tasks = [(self.loop, options, b)
                             for b in batches(todo, eng.workers, batch_size)]
                    for chunk in eng.map(_run_batch, tasks):
                        if store is not None:
                            store.write_chunk(chunk)
                        made.update(int(r["run"]) for r in chunk)
                        rows.extend(chunk)
                        n_failed += sum(r["status"] != "ok" for r in chunk)
                        bar.update(len(chunk))
                        bar.set_postfix(failed=n_failed)
                        if pending_outputs:
                            pending_outputs = _check_pending(
                                pending_outputs, chunk, _parameter_columns(runs))
            finally:
                bar.close()
                eng.close()
            table = rows_to_table(rows, _parameter_columns(runs))
            analysis = self.design.analyse(table, self.loop, self.outputs, solver)
            if store is not None:
                store.write_table(table)
                meta.update(engine=eng.describe(), sessions=sessions("complete"))
                meta["sessions"][-1]["finished"] = time.time()
                store.write_meta(key_spec, meta, status="complete", analysis=analysis)
                try:
                    store.compact()
                except OSError as exc:  # the chunks are intact: only not compacted
                    warnings.warn(f"The chunks of {str(out)!r} were not compacted: {exc}",
                                  RuntimeWarning, stacklevel=2)
        finally:
            if store is not None:
                store.close()
        return StudyResult(name=self.name, design=self.design.kind, table=table,
                           parameters=tuple(self.design.parameters()),
                           outputs=tuple(self.outputs), analysis=analysis, spec=spec,
                           version=_version(), out_dir=None if out is None else str(out))

    def __repr__(self):
        return (f"Study({self.name!r}, {self.loop!r}, {type(self.design).__name__}, "
                f"{len(self.runs())} runs, t_final={self.t_final:g})")


def _parameter_columns(runs):
    cols = {}
    for _, values, _ in runs:
        for k in values:
            cols[k] = None
    return list(cols)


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


def load_study(path_or_spec, *, source=None):
    """A :class:`Study` from a study file (TOML) or an already parsed dict.

    ``source`` names a dict's origin in error messages (a file's path is
    its own name).

    Raises
    ------
    SpecError
        Naming the offending key (also for an unknown parameter name or a
        value outside its domain).
    """
    spec, source = _spec.load(path_or_spec, name=source)
    return study_from_spec(spec, source)


def run_study(study, out=None, **kwargs):
    """Run a :class:`Study`, a study file or a parsed spec; see :meth:`Study.run`.

    The ``[engine]`` table of a study file gives the defaults of ``engine``,
    ``workers``, ``scheduler`` and ``batch_size``; keywords given here win.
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
            except (TypeError, ValueError) as exc:
                c.error(f"loop.{keyword}", f"is not usable: {exc}")
    if "lag" in lp:
        overrides["lag"] = lp["lag"]
    for keyword, alternatives in lp.get("choices", {}).items():
        choices[keyword] = {}
        for name, value in alternatives.items():
            try:
                choices[keyword][name] = convert[keyword](value, m)
            except (TypeError, ValueError) as exc:
                c.error(_spec.qualified_key("loop", "choices", keyword, name),
                        f"is not usable: {exc}")
    if not overrides and not choices:
        return loop
    try:
        if "case" in lp:
            return Loop.paper(lp["case"], gain=lp["gain"], choices=choices or None,
                              **overrides)
        return Loop(loop.model, choices=choices or None, **{**loop.kwargs, **overrides})
    except (TypeError, ValueError) as exc:
        c.error("loop.choices" if choices else f"loop.{next(iter(overrides))}",
                f"does not make a loop: {exc}")


def study_from_spec(spec, source="<spec>"):
    """The :class:`~hysteresis_ftc.studies.sweep.Study` of a parsed spec.

    Parameter names and the ends of every range are checked against the
    loop here; errors name the key.
    """
    c = _spec.Checker(source)
    lp = spec["loop"]
    if "case" in lp:
        loop = Loop.paper(lp["case"], gain=lp["gain"])
    else:
        try:
            factory = _resolve_function(lp["factory"])
            loop = factory()
        except Exception as exc:  # noqa: BLE001 - reported with the key
            c.error("loop.factory", f"could not make a Loop: {exc}")
        if not isinstance(loop, Loop):
            c.error("loop.factory", f"must return a Loop; got {loop!r}")
    loop = _with_objects(c, loop, lp)
    for name, value in lp["set"].items():
        try:
            loop = loop.fix({name: value})
        except ParameterError as exc:
            c.error(_spec.qualified_key("loop", "set", name), f"is not usable: {exc}")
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
        nums = [v for v in ends if isinstance(v, numbers.Real)]
        probes = ([min(nums), max(nums)] if len(nums) == len(ends) else list(ends))
        for v in dict.fromkeys(probes):
            try:
                loop.build({name: v})
            except ParameterError as exc:
                c.error(_spec.qualified_key("parameters", name),
                        f"has a value outside its domain: {exc}")

    d = spec["design"]
    if kind in ("oat", "grid"):
        design = DESIGNS[kind](params)
    elif kind == "local":
        at = {n: v for n, v in params.items() if v != "loop"}
        design = LocalSensitivity(list(params), at=at, **d)
    else:
        bounds = {n: (v["low"], v["high"]) for n, v in params.items()}
        design = DESIGNS[kind](bounds, **d)
    st, sim, met = spec["study"], spec["simulation"], spec["metrics"]
    solver = {k: v for k, v in sim.items() if k not in ("t_final", "n_points")}
    study = Study(loop, design, name=st["name"], description=st["description"],
                  t_final=sim["t_final"], n_points=sim["n_points"], solver=solver,
                  window=met["window"], recovery_tol=met["recovery_tol"],
                  functions=met["functions"], outputs=st["outputs"], spec=spec)
    known, open_ended = study.metric_names()
    unknown = [o for o in study.outputs if o not in known]
    if unknown and not open_ended:
        c.error("study.outputs", f"names {', '.join(map(repr, unknown))}, not a metric of "
                f"the runs; the metrics are: {', '.join(known)}")
    return study
