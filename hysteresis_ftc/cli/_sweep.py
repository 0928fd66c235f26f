"""``hysteresis-ftc sweep STUDY.toml``: run a parameter study from a study file."""

from __future__ import annotations

import argparse
import sys

from ._args import error, positive_float, positive_int

_EPILOG = """\
A study file is TOML; the docs' "Study files" page documents every table and
key (docs/user_guide/study_files.rst in the repository; user_guide/study_files.html
in the built docs). A minimal one:

  [study]
  name = "gamma"                  # also the default output folder, results/gamma
  design = "oat"                  # oat | grid | local | morris | sobol | fast
  outputs = ["ise", "max_abs_e_final"]

  [loop]
  case = 1                        # the paper's Case 1, 2 or 3

  [simulation]
  t_final = 5.0

  [parameters]
  "adaptation.Gamma" = { low = 5e-4, high = 0.5, num = 4, scale = "log" }

'hysteresis-ftc sweep --list' lists the built-in studies, which run by name
(their files are in hysteresis_ftc/studies/builtin/specs/).
"""


def add_parser(sub):
    """Add the ``sweep`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser(
        "sweep", help="run a parameter study described by a TOML study file",
        description="Run the parameter study of STUDY.toml and write study.json, "
                    "chunks/, results.parquet, results.csv and plot.png (every output "
                    "of the study, one panel each) into --out. An interrupted study started again "
                    "with the same --out resumes where it stopped.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", metavar="STUDY.toml", nargs="?",
                   help="the study file, or the name of a built-in study (see --list)")
    p.add_argument("--list", action="store_true",
                   help="list the built-in studies, one line each, and exit")
    p.add_argument("--engine", choices=("serial", "joblib", "dask"), default=None,
                   help="where the runs go (default: the file's [engine] name, else joblib)")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="worker processes, >= 1 (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address, e.g. tcp://host:8786 (implies --engine dask)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default: results/<study name>)")
    p.add_argument("--batch-size", type=positive_int, default=None,
                   help="runs per task, >= 1")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--fresh", action="store_true",
                   help="start afresh instead of resuming: the results already in --out "
                        "are moved aside into --out/previous-<UTC time>/, never deleted")
    p.add_argument("--no-retry-timeouts", action="store_true",
                   help="on resume, keep the runs stopped by the wall-clock timeout "
                        "(status 'timeout') instead of making them again")
    p.add_argument("--no-plot", action="store_true", help="do not draw plot.png")
    p.add_argument("--check", action="store_true",
                   help="check the study file whole (every key and value, the loop at the "
                        "ends of every range, the size against this machine's memory), say "
                        "how large the study is, and exit without running it")
    p.add_argument("--cluster-timeout", type=positive_float, default=30.0, metavar="SECONDS",
                   help="Dask: how long to wait for the scheduler to answer, and for a "
                        "worker when the cluster has none, before stopping with the saved "
                        "runs kept (default 30)")
    p.add_argument("--wait-for-workers", action="store_true",
                   help="Dask: wait for workers without bound when the cluster has none")
    p.set_defaults(run=run)
    return p


def _builtin_lines():
    from ..studies import builtin

    described = builtin.describe()
    width = max(map(len, described), default=0)
    return [f"  {name:<{width}}  {line}" for name, line in described.items()]


def _failed_summary(result):
    """``"2 not ok, as expected (...)"``, or ``"3 not ok (2 expected: ...)"``."""
    expected = ((result.spec or {}).get("study") or {}).get("expected_failures")
    n = result.n_failed
    if not expected:
        return f"{n} not ok"
    if n == expected["count"]:
        return f"{n} not ok, as expected ({expected['reason']})"
    return (f"{n} not ok ({expected['count']} expected: {expected['reason']}; "
            "see the status and message columns of results.csv)")


def _start_workers_early(args):
    """Start the study's loky workers before this process imports the study
    machinery (seconds, which the workers spend importing it too), when the
    command line and the study file choose joblib on more than one worker and
    this process cannot fork them once it has loaded the study (see
    :func:`~hysteresis_ftc.studies.sweep.workers.can_fork`).

    Only the file's ``[engine]`` table is read here (a file that cannot be
    read is left to :func:`~hysteresis_ftc.studies.sweep.load_study` to report);
    the study's own engine then reuses these workers.
    """
    import tomllib
    from pathlib import Path

    from ..studies import builtin
    from ..studies.sweep import workers as _workers

    if args.scheduler or args.engine not in (None, "joblib") or _workers.can_fork():
        return  # (forked workers start once this process has loaded the study)
    path = Path(args.study)
    try:
        if not path.exists():  # a built-in study's name
            path = builtin.spec_path(args.study)
        data = tomllib.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return
    table = data.get("engine") if isinstance(data.get("engine"), dict) else {}
    name = args.engine or table.get("name", "joblib")
    workers = args.workers or table.get("workers") or _workers.cpu_count()
    if name != "joblib" or isinstance(workers, bool) or not isinstance(workers, int) \
            or not 2 <= workers <= 4 * _workers.cpu_count():
        return  # (more than that is the study's checks to judge, before any start)
    try:
        _workers.start(workers, warm_imports)
    except ImportError:  # no joblib: the study says so itself
        return


def warm_imports():
    """A worker's first task when started before the study is known: import what
    every run needs."""
    from ..simulation import cvode_available
    from ..studies.sweep import evaluate_run  # noqa: F401 - the import is the point

    cvode_available()


def _commonest_failure(table):
    """``(count, message)`` of the commonest failure of ``table``'s runs (messages
    alike but for their numbers count as one)."""
    import re

    groups = {}
    for status, message in zip(table["status"], table["message"]):
        if status == "ok":
            continue
        text = " ".join(str(message).split()) or status
        shape = re.sub(r"[-+]?\d[\d.e+-]*", "#", text)
        count, first = groups.get(shape, (0, text))
        groups[shape] = (count + 1, first)
    count, message = max(groups.values(), key=lambda g: g[0])
    return count, message if len(message) <= 240 else message[:237] + "..."


def _one_line_notes():
    """Show the warnings of the study (a lock taken over, a study.json rebuilt, a
    library's own) as one line each, ``hysteresis-ftc sweep: note: ...``."""
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        kind = "note" if category.__name__ == "StudyNotice" else f"warning ({category.__name__})"
        print(f"hysteresis-ftc sweep: {kind}: {' '.join(str(message).split())}",
              file=sys.stderr)

    warnings.showwarning = show


def _quiet_dask():
    """Dask's own loggers say in many lines what the study says in one.

    ``distributed`` sets its loggers' levels when it is imported, so it is
    imported first; its loggers then show nothing below CRITICAL.
    """
    import logging

    try:
        import distributed  # noqa: F401 - its import configures the loggers set here
    except ImportError:  # the engine says so itself
        return
    for name in [n for n in logging.root.manager.loggerDict
                 if n.split(".")[0] in ("distributed", "tornado")] + ["distributed",
                                                                       "asyncio"]:
        logging.getLogger(name).setLevel(logging.CRITICAL)


def run(args):
    """Run the study file of ``args``; 0 on success, 2 for a bad file or option, 1 when
    every run failed."""
    if args.list:
        print("built-in studies (hysteresis-ftc sweep NAME):")
        print("\n".join(_builtin_lines()))
        return 0
    if args.study is None:
        return error("sweep", "the following arguments are required: STUDY.toml "
                              "(or --list)")
    import warnings

    from ..studies.sweep import workers as _workers

    if not args.check:
        _start_workers_early(args)
    try:
        with warnings.catch_warnings():
            _one_line_notes()
            return _sweep(args)
    finally:
        _workers.abandon_started()  # a head start the study did not use (refused)


def _sweep(args):
    import matplotlib

    matplotlib.use("Agg")
    from pathlib import Path

    from ..studies import builtin
    from ..studies.sweep import (
        ClusterError,
        DaskEngine,
        FolderInUseError,
        ParameterError,
        SpecError,
        StudyFolderError,
        StudySaveError,
        load_study,
        run_study,
    )

    path = Path(args.study)
    if not path.exists():
        if args.study not in builtin.names():
            return error("sweep", f"{args.study!r} is neither a study file nor a built-in "
                                  "study; the built-in studies are:\n"
                                  + "\n".join(_builtin_lines()))
        path = builtin.spec_path(args.study)
    if path.is_dir():
        return error("sweep", f"{args.study!r} is a directory, not a study file")
    try:
        study = load_study(path)
    except (SpecError, FileNotFoundError) as exc:
        return error("sweep", str(exc))
    size = study.size()
    if args.check:
        print(f"{study.name}: {size.describe()}; the study file is usable")
        return 0
    print(f"{study.name}: {size.describe()}; starting", flush=True)
    engine = args.engine or ("dask" if args.scheduler else None)
    out = args.out or f"results/{study.name}"
    if (engine or (study.spec().get("engine") or {}).get("name")) == "dask":
        _quiet_dask()
        table = study.spec().get("engine") or {}
        scheduler = args.scheduler or table.get("scheduler")
        try:
            engine = DaskEngine(scheduler=scheduler, workers=args.workers or table.get("workers"),
                                timeout=args.cluster_timeout,
                                wait_for_workers=args.wait_for_workers)
        except (TypeError, ValueError) as exc:
            return error("sweep", str(exc))
    try:
        result = run_study(study, out, engine=engine, workers=None if isinstance(
                               engine, DaskEngine) else args.workers,
                           batch_size=args.batch_size, progress=not args.no_progress,
                           resume=not args.fresh, retry_timeouts=not args.no_retry_timeouts,
                           plot=not args.no_plot,
                           scheduler=None if isinstance(engine, DaskEngine) else args.scheduler)
    except (ParameterError, ValueError) as exc:
        return error("sweep", str(exc))
    except ImportError as exc:
        return error("sweep", f"the engine needs a package that is not installed ({exc}); "
                              "pip install 'hysteresis-ftc[studies]'")
    except ClusterError as exc:
        return error("sweep", str(exc))
    except (StudySaveError, StudyFolderError, FolderInUseError) as exc:  # each names the folder
        return error("sweep", str(exc))
    except OSError as exc:
        return error("sweep", f"argument --out: cannot write into {out!r}: "
                              f"{exc.strerror or exc}")
    return _summary(study, result, out)


def _summary(study, result, out):
    """Print what the study made; 1 (with the commonest failure in one line) when no
    run is ok and that was not expected."""
    plotted = (f", {out}/plot.png" if result.plot else
               f" (no plot: {result.plot_note})" if result.plot_note else "")
    n = len(result.table)
    print(f"{study.name}: {n} runs, {_failed_summary(result)}; wrote {out}/results.parquet, "
          f"{out}/results.csv, {out}/study.json{plotted}")
    for metric, entry in result.analysis.items():
        if "error" in entry:
            print(f"  {metric}: {entry['error']}")
        elif result.design in ("sobol", "fast"):
            cells = ", ".join(f"{nm}: S1={s1:.3f}, ST={st:.3f}" for nm, s1, st in
                              zip(entry["names"], entry["S1"], entry["ST"]))
            print(f"  {metric}: {cells}")
        elif result.design == "morris":
            cells = ", ".join(f"{nm}: mu*={a:.3g}, sigma={b:.3g}" for nm, a, b in
                              zip(entry["names"], entry["mu_star"], entry["sigma"]))
            print(f"  {metric}: {cells}")
        elif result.design == "local":
            cells = ", ".join(f"{nm}: S={v['normalised']:.4g}"
                              + ("" if v["resolved"] else " (unresolved)")
                              for nm, v in entry.items())
            print(f"  {metric}: {cells}")
    expected = ((result.spec or {}).get("study") or {}).get("expected_failures") or {}
    if n and result.n_failed == n and expected.get("count") != n:
        count, message = _commonest_failure(result.table)
        error("sweep", f"every one of the {n} runs failed; the commonest failure ({count} "
                       f"of {n}): {message} (see the status and message columns of "
                       f"{out}/results.csv)")
        return 1
    return 0
