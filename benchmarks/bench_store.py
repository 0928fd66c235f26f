"""The results store of a study at scale: a synthetic study of 10^5 runs.

Rows shaped as a Case 3 study's (the run, its group, one parameter, the 17
built-in metrics, status, message, time reached and wall time: 25 columns)
are saved in chunks of ``--batch`` rows (32, the largest batch a study
makes by default) through :class:`~hysteresis_ftc.studies.sweep._results.ResultStore`
exactly as a study saves them, then the folder is opened again as a resume
does (every chunk read and checked), and the table is consolidated as a
finished study does (``rows_to_table``, then the table written; with this
version's store, the chunks compacted too). It reports each phase's time,
the bytes on disk, and the same for the JSON store of the previous version
(``--previous``, the module as it was at that commit), for ``--rows``
10^4, 3x10^4 and 10^5, so that one sees whether each phase grows linearly.
Run::

    .venv/bin/python benchmarks/bench_store.py [--rows 10000 30000 100000] [--previous 214d936]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import hysteresis_ftc.studies.sweep._results as current

ROOT = Path(__file__).resolve().parents[1]
METRICS = ("ise", "rms_e", "max_abs_e_final", "uc_peak[0]", "uc_tv[0]", "uc_peak[1]",
           "uc_tv[1]", "u_peak[0]", "u_tv[0]", "u_peak[1]", "u_tv[1]",
           "recovery_failure1", "recovery_failure2", "a_hat_final[0]", "k_hat_final[0]",
           "k_hat_final[1]", "k_hat_final[2]")


def synthetic_rows(n, seed=0):
    rng = np.random.default_rng(seed)
    values = rng.lognormal(size=(n, len(METRICS)))
    chi = np.linspace(0.5, 2.0, n)
    rows = []
    for i in range(n):
        row = {"run": i, "group": "actuator1.chi1", "actuator1.chi1": float(chi[i])}
        row.update(zip(METRICS, values[i].tolist()))
        ok = i % 97 != 0  # one run in 97 failed, with a message and no metrics
        if not ok:
            for m in METRICS:
                del row[m]
        row.update(status="ok" if ok else "failed",
                   message="" if ok else f"Simulation of paper_case3 stopped at t = "
                                         f"{rng.uniform(0, 10):.6g} s of 10 s (CVODE): more "
                                         "than max_steps = 50000 solver steps",
                   t_reached=10.0 if ok else float(rng.uniform(0, 10)), success=ok,
                   wall_s=float(rng.uniform(0.02, 0.04)))
        rows.append(row)
    return rows


def previous_module(commit):
    """The store module as it was at ``commit``, loaded inside the package."""
    source = subprocess.run(["git", "-C", str(ROOT), "show",
                             f"{commit}:hysteresis_ftc/studies/sweep/_results.py"],
                            capture_output=True, text=True, check=True).stdout
    path = Path(tempfile.mkdtemp()) / "_results_previous.py"
    path.write_text(source)
    name = "hysteresis_ftc.studies.sweep._results_previous"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    module.__package__ = "hysteresis_ftc.studies.sweep"
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def du(path):
    return sum(p.stat().st_size for p in Path(path).rglob("*") if p.is_file())


def measure(module, rows, batch, folder):
    spec, meta = {"study": {"name": "bench"}}, {"engine": {"engine": "joblib", "workers": 2}}
    store = module.ResultStore(folder)
    store.open(spec, meta, fingerprint="f" * 16)
    start = time.perf_counter()
    for i in range(0, len(rows), batch):
        store.write_chunk(rows[i:i + batch])
    write = time.perf_counter() - start
    store.close()
    n_files = len(list((Path(folder) / "chunks").iterdir()))
    chunk_bytes = du(Path(folder) / "chunks")

    start = time.perf_counter()
    store = module.ResultStore(folder)
    store.open(spec, meta, fingerprint="f" * 16)
    done = store.done()
    resume = time.perf_counter() - start
    assert len(done) == len(rows)

    start = time.perf_counter()
    table = module.rows_to_table(list(done.values()), ["actuator1.chi1"])
    store.write_table(table)
    if hasattr(store, "compact"):
        store.compact()
    consolidate = time.perf_counter() - start
    store.close()
    after = {p.name: p.stat().st_size for p in Path(folder).iterdir() if p.is_file()}
    return dict(write=write, files=n_files, chunk_bytes=chunk_bytes, resume=resume,
                consolidate=consolidate, chunk_bytes_after=du(Path(folder) / "chunks"),
                files_after=len(list((Path(folder) / "chunks").iterdir())), tables=after)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, nargs="+", default=[10_000, 30_000, 100_000])
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--previous", default="214d936",
                        help="the commit whose JSON store to measure beside (none: skip)")
    args = parser.parse_args(argv)
    stores = {"arrow + parquet (now)": current}
    if args.previous != "none":
        stores[f"json ({args.previous})"] = previous_module(args.previous)
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}; chunks of "
          f"{args.batch} rows, 25 columns\n")
    print(f"{'store':<24}{'rows':>8}{'write s':>9}{'files':>7}{'chunks MB':>10}"
          f"{'resume s':>9}{'consol. s':>10}{'after: files':>13}{'chunks MB':>10}"
          f"{'table MB':>22}")
    for n in args.rows:
        rows = synthetic_rows(n)
        for label, module in stores.items():
            folder = Path(tempfile.mkdtemp(prefix="bench-store-"))
            try:
                m = measure(module, [dict(r) for r in rows], args.batch, folder)
            finally:
                load = os.getloadavg()[0]
                shutil.rmtree(folder, ignore_errors=True)
            tables = ", ".join(f"{k.split('.')[-1]} {v / 1e6:.1f}"
                               for k, v in sorted(m["tables"].items()) if k.startswith("results"))
            print(f"{label:<24}{n:>8}{m['write']:9.2f}{m['files']:7d}"
                  f"{m['chunk_bytes'] / 1e6:10.1f}{m['resume']:9.2f}{m['consolidate']:10.2f}"
                  f"{m['files_after']:13d}{m['chunk_bytes_after'] / 1e6:10.1f}  {tables:>20}"
                  f"   (load {load:.2f})", flush=True)


if __name__ == "__main__":
    main()
