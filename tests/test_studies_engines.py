"""The same study on every engine gives the same table."""

import pandas as pd
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc.failures import Stuck
from hysteresis_ftc.studies.sweep import DaskEngine, Grid, Loop, Study
from hysteresis_ftc.studies.sweep._engines import batches

x1, t = sp.symbols("x1 t")
MODEL = hf.StrictFeedbackModel(x=[x1], phi=[x1], beta=[1, 1], b_sign=[1, 1], t=t)


def study():
    loop = Loop(MODEL, a=[0.5], c=[2.0], gain={"name": "constant", "g": 1.0}, Gamma=1.0,
                Gamma_k=1.0, reference=sp.sin(t), x0=[0.3],
                failures=[Stuck(at=0.1, value=0.5), None])
    design = Grid({"controller.c[0]": [1.0, 2.0, 3.0], "failure1.value": [0.0, 0.5],
                   "plant.a[0]": [0.25, 4000.0]})  # a = 4000 diverges: failed rows too
    return Study(loop, design, t_final=0.2, n_points=21,
                 solver={"state_bound": 5.0, "timeout": 60.0})


def _same(a, b):
    cols = [c for c in a.table.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(a.table[cols], b.table[cols])


@pytest.fixture(scope="module")
def serial():
    return study().run(engine="serial", progress=False)


def test_batches_cover_every_run_once():
    items = list(range(23))
    parts = batches(items, workers=2)
    assert [i for p in parts for i in p] == items
    assert len(parts) == 12  # about ten per worker
    assert batches(items, 2, batch_size=10)[-1] == [20, 21, 22]


@pytest.mark.slow
def test_joblib_gives_the_serial_table(serial):
    assert serial.n_failed == 6
    _same(study().run(engine="joblib", workers=2, progress=False), serial)


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                      dashboard_address=None) as c:
        yield c


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_table(serial, cluster):
    engine = DaskEngine(scheduler=cluster)
    result = study().run(engine=engine, batch_size=3, progress=False)
    assert engine.workers == 2
    _same(result, serial)


@pytest.mark.slow
def test_dask_at_a_scheduler_address_gives_the_serial_table(serial, cluster):
    result = study().run(engine="dask", scheduler=cluster.scheduler_address,
                         progress=False)
    _same(result, serial)


def _slow_pid(t):
    import os
    import time

    time.sleep(0.3)
    return os.getpid()


def test_workers_started_ahead_are_reused_by_the_engine():
    # what the command line starts before its imports must be the pool the
    # study then runs on (the same processes), not a second one
    from hysteresis_ftc.studies.sweep import JoblibEngine, workers as _workers

    _workers.start(2, _slow_pid, None)
    ahead = set(_workers._PENDING[0])
    _workers._PENDING.clear()
    engine = JoblibEngine(workers=2)
    engine.start(_slow_pid, None)
    during = set(engine.map(_slow_pid, list(range(6))))
    # on a loaded machine one worker may take every task: the same processes,
    # and never more than the pool's two, is what shows there is one pool
    assert ahead & during and len(ahead | during) <= 2, (ahead, during)


@pytest.mark.parametrize("keyword, value, kind, expected", [
    ("engine", ["serial"], TypeError, r"one of \['dask', 'joblib', 'serial'\] or an engine"),
    ("engine", "threads", ValueError, r"one of \['dask', 'joblib', 'serial'\] or an engine"),
    ("workers", 1.5, TypeError, "an integer >= 1"),
    ("workers", 0, ValueError, "an integer >= 1"),
    ("batch_size", float("inf"), TypeError, "an integer >= 1"),
    ("batch_size", True, TypeError, "an integer >= 1"),
    ("batch_size", 0, ValueError, "an integer >= 1"),
    ("progress", "yes", TypeError, "True or False"),
    ("resume", 0, TypeError, "True or False"),
    ("retry_timeouts", None, TypeError, "True or False"),
    ("plot", "no", TypeError, "True or False"),
    ("out", 5, TypeError, r"a folder's path \(a str or os.PathLike\) or None"),
])
def test_run_refuses_an_argument_of_the_wrong_kind_or_domain_naming_it(tmp_path, keyword,
                                                                       value, kind,
                                                                       expected):
    from hysteresis_ftc.errors import ParameterError, ParameterTypeError

    kw = dict(out=tmp_path / "out", engine="serial", progress=False)
    kw[keyword] = value
    with pytest.raises(kind, match=rf"^The '{keyword}' parameter of Study\.run must be "
                                   rf"{expected}") as info:
        study().run(**kw)
    assert isinstance(info.value, ParameterTypeError if kind is TypeError else ParameterError)
    assert info.value.parameter == keyword and info.value.caller == "Study.run"
    assert not (tmp_path / "out").exists()  # refused before anything is written
