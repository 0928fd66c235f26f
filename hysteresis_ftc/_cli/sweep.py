"""``hysteresis-ftc sweep STUDY.toml``: run a parameter study from a study file."""

from __future__ import annotations

import sys


def add_parser(sub):
    """Add the ``sweep`` subcommand to the subparsers ``sub``."""
    p = sub.add_parser(
        "sweep", help="run a parameter study described by a TOML study file",
        description="Run the parameter study of STUDY.toml (format: "
                    "the docs' Study files page) and write study.json, chunks/, "
                    "results.csv and plot.png into --out. An interrupted study "
                    "started again with the same --out resumes where it stopped.")
    p.add_argument("study", metavar="STUDY.toml",
                   help="the study file, or the name of a built-in study "
                        "(adaptation_gain, gain_readings, case3_robustness, "
                        "case3_robustness_sobol, actuator_lag)")
    p.add_argument("--engine", choices=("serial", "joblib", "dask"), default=None,
                   help="where the runs go (default: the file's [engine] name, else joblib)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address, e.g. tcp://host:8786 (implies --engine dask)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default: results/<study name>)")
    p.add_argument("--batch-size", type=int, default=None, help="runs per task")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--fresh", action="store_true",
                   help="start afresh instead of resuming: the results already in --out "
                        "are moved aside into --out/previous-<UTC time>/, never deleted")
    p.add_argument("--no-retry-timeouts", action="store_true",
                   help="on resume, keep the runs stopped by the wall-clock timeout "
                        "(status 'timeout') instead of making them again")
    p.set_defaults(run=run)
    return p


def run(args):
    """Run the study file of ``args``; 0 on success, 2 for a bad file or option."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..studies import builtin
    from ..studies.sweep import ParameterError, SpecError, load_study, plot_result, run_study

    if args.workers is not None and args.workers < 1:
        print(f"error: --workers must be >= 1; got {args.workers}", file=sys.stderr)
        return 2
    from pathlib import Path

    path = Path(args.study)
    if not path.exists() and args.study in builtin.names():
        path = builtin.spec_path(args.study)
    try:
        study = load_study(path)
    except (SpecError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    engine = args.engine or ("dask" if args.scheduler else None)
    out = args.out or f"results/{study.name}"
    try:
        result = run_study(study, out, engine=engine, workers=args.workers,
                           scheduler=args.scheduler, batch_size=args.batch_size,
                           progress=not args.no_progress, resume=not args.fresh,
                           retry_timeouts=not args.no_retry_timeouts)
    except (ParameterError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the output folder: a file, in use, full
        print(f"error: {exc}", file=sys.stderr)
        return 1
    try:
        ax = plot_result(result)
        ax.figure.savefig(f"{out}/plot.png", dpi=120, bbox_inches="tight")
        plt.close(ax.figure)
        plotted = f", {out}/plot.png"
    except ValueError as exc:
        plotted = f" (no plot: {exc})"
    n = len(result.table)
    print(f"{study.name}: {n} runs, {result.n_failed} not ok; wrote {out}/results.csv, "
          f"{out}/study.json{plotted}")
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
    return 0
