"""Parameter studies: sweeps, local and global sensitivity, in parallel.

A :class:`Study` is a closed loop (:class:`Loop`), a design (which runs to
make), the simulation options and the metrics. :meth:`Study.run` checks
every parameter name and value before anything starts, makes the runs on
an engine (serial, joblib by default, Dask), saves each finished batch,
and returns a :class:`StudyResult`: a tidy table with one row per run and
the design's analysis. A study file (TOML, see :doc:`/user_guide/study_files`) describes
the same thing for the command line ``hysteresis-ftc sweep``.

Examples
--------
>>> from hysteresis_ftc.studies.sweep import Loop, OneAtATime, Study
>>> study = Study(Loop.paper(1), OneAtATime({"adaptation.Gamma": [5e-4, 5e-2]}),
...               t_final=0.05, n_points=11, name="doc")
>>> result = study.run(engine="serial", progress=False)
>>> list(result.table["status"])
['ok', 'ok']
"""

import importlib as _importlib

#: The package's names, by the module that defines them (and its name there);
#: loaded when first used, so that :mod:`~hysteresis_ftc.studies.sweep.workers`
#: imports nothing heavy.
_NAMES = {
    "FAST": ("._designs", "FAST"),
    "Design": ("._designs", "Design"),
    "Grid": ("._designs", "Grid"),
    "LocalSensitivity": ("._designs", "LocalSensitivity"),
    "Morris": ("._designs", "Morris"),
    "OneAtATime": ("._designs", "OneAtATime"),
    "Sobol": ("._designs", "Sobol"),
    "ClusterError": ("._engines", "ClusterError"),
    "DaskEngine": ("._engines", "DaskEngine"),
    "JoblibEngine": ("._engines", "JoblibEngine"),
    "SerialEngine": ("._engines", "SerialEngine"),
    "FolderInUseError": ("._lock", "FolderInUseError"),
    "Loop": ("._loop", "Loop"),
    "StudyNotice": ("._notices", "StudyNotice"),
    "ParameterError": ("._loop", "ParameterError"),
    "parameter_label": ("._plots", "parameter_label"),
    "plot_heatmap": ("._plots", "plot_heatmap"),
    "plot_local": ("._plots", "plot_local"),
    "plot_morris": ("._plots", "plot_morris"),
    "plot_result": ("._plots", "plot_result"),
    "plot_sobol": ("._plots", "plot_sobol"),
    "plot_study": ("._plots", "plot_study"),
    "plot_sweep": ("._plots", "plot_sweep"),
    "ForeignResultsError": ("._results", "ForeignResultsError"),
    "StudyFolderError": ("._results", "StudyFolderError"),
    "StudyResult": ("._results", "StudyResult"),
    "StudySaveError": ("._results", "StudySaveError"),
    "read_results": ("._results", "read_results"),
    "SpecError": ("._spec", "SpecError"),
    "load_spec": ("._spec", "load"),
    "parse_spec": ("._spec", "parse"),
    "StudySize": ("._size", "StudySize"),
    "RunParams": ("._study", "RunParams"),
    "Study": ("._study", "Study"),
    "evaluate_run": ("._study", "evaluate_run"),
    "load_study": ("._study", "load_study"),
    "run_study": ("._study", "run_study"),
    "study_from_spec": ("._study", "study_from_spec"),
}

__all__ = ["Study", "run_study", "load_study", "study_from_spec", "load_spec",
           "parse_spec", "evaluate_run", "RunParams", "Loop", "ParameterError",
           "StudyResult", "Design", "OneAtATime", "Grid", "LocalSensitivity", "Morris",
           "Sobol", "FAST", "SerialEngine", "JoblibEngine", "DaskEngine", "SpecError",
           "ForeignResultsError", "StudyFolderError", "StudySaveError", "FolderInUseError",
           "ClusterError", "StudyNotice", "StudySize",
           "plot_sweep", "plot_sobol", "plot_morris", "plot_heatmap", "plot_local",
           "plot_result", "plot_study", "parameter_label", "read_results"]


def __getattr__(name):
    """The package's names, imported when first used."""
    if name not in _NAMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module, attr = _NAMES[name]
    value = getattr(_importlib.import_module(module, __name__), attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
