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

from ._designs import (
    FAST as FAST,
    Design as Design,
    Grid as Grid,
    LocalSensitivity as LocalSensitivity,
    Morris as Morris,
    OneAtATime as OneAtATime,
    Sobol as Sobol,
)
from ._engines import (
    DaskEngine as DaskEngine,
    JoblibEngine as JoblibEngine,
    SerialEngine as SerialEngine,
)
from ._lock import FolderInUseError as FolderInUseError
from ._loop import Loop as Loop, ParameterError as ParameterError
from ._plots import (
    parameter_label as parameter_label,
    plot_heatmap as plot_heatmap,
    plot_local as plot_local,
    plot_morris as plot_morris,
    plot_result as plot_result,
    plot_sobol as plot_sobol,
    plot_study as plot_study,
    plot_sweep as plot_sweep,
)
from ._results import (
    ForeignResultsError as ForeignResultsError,
    StudyFolderError as StudyFolderError,
    StudyResult as StudyResult,
    read_results as read_results,
)
from ._spec import SpecError as SpecError, load as load_spec, parse as parse_spec
from ._study import (
    RunParams as RunParams,
    Study as Study,
    evaluate_run as evaluate_run,
    load_study as load_study,
    run_study as run_study,
    study_from_spec as study_from_spec,
)

__all__ = ["Study", "run_study", "load_study", "study_from_spec", "load_spec",
           "parse_spec", "evaluate_run", "RunParams", "Loop", "ParameterError",
           "StudyResult", "Design", "OneAtATime", "Grid", "LocalSensitivity", "Morris",
           "Sobol", "FAST", "SerialEngine", "JoblibEngine", "DaskEngine", "SpecError",
           "ForeignResultsError", "StudyFolderError", "FolderInUseError",
           "plot_sweep", "plot_sobol", "plot_morris", "plot_heatmap", "plot_local",
           "plot_result", "plot_study", "parameter_label", "read_results"]
