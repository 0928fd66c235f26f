"""Engines that evaluate the batches of a study: serial, joblib, Dask.

An engine maps a function over batches of runs and yields each batch's
rows as soon as it is done (in any order), so that the study can save them
and show progress. The batches are made by :func:`batches`, large enough
that scheduling overhead stays small and small enough that every worker
stays busy and an interruption loses little.

* :class:`SerialEngine` -- in this process, in order;
* :class:`JoblibEngine` -- the default: local worker processes, all cores
  by default (forked from this process where that is safe, loky's
  otherwise);
* :class:`DaskEngine` -- Dask distributed: a ``LocalCluster`` it starts
  itself, one it is given, or a scheduler at an address
  (``tcp://host:8786``), so the same study scales past one machine with no
  code change. A cluster that goes away is one :class:`ClusterError`: a
  scheduler that cannot be reached within ``timeout``, one lost during the
  study (its connection closes), or one left without a worker for
  ``timeout`` seconds (unless told to wait for workers without bound).
"""

from __future__ import annotations

import itertools
import math
import os
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from . import workers as _workers
from .workers import (  # noqa: F401 - watch_owner is the workers' initializer
    alive as _alive,
    cpu_count as _cpu_count,
    watch_owner as watch_owner,
)

__all__ = ["SerialEngine", "JoblibEngine", "DaskEngine", "ClusterError", "get_engine",
           "batches", "batch_length", "iter_batches", "workers_problem", "ENGINES"]


class ClusterError(RuntimeError):
    """The Dask cluster of a study cannot be reached, was lost, or has no worker.

    Attributes
    ----------
    scheduler : str
        The scheduler's address (or a description of the cluster).
    reason : {"unreachable", "lost", "no_workers", "workers_died"}
    """

    def __init__(self, message: str, *, scheduler: str, reason: str) -> None:
        super().__init__(message)
        self.scheduler, self.reason = scheduler, reason



def workers_problem(workers):
    """Why ``workers`` local worker processes cannot run on this machine, or ``""``.

    Each imports the package and its loop's compiled code (about
    :data:`~._size.WORKER_BYTES`); more than the memory available holds would
    swap, or be killed, before the first run.
    """
    from ...simulation import available_memory, format_bytes
    from ._size import WORKER_BYTES

    available = available_memory()
    if available is None or workers * WORKER_BYTES <= available:
        return ""
    return (f"{workers:,} workers would take about {format_bytes(workers * WORKER_BYTES)} "
            f"and {format_bytes(available)} are available (at most "
            f"{max(1, available // WORKER_BYTES):,} here)")


def _check_workers(engine, workers):
    if workers is None:
        return None
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"The 'workers' parameter of {engine} must be an integer >= 1. "
                         f"Got {workers!r} instead.")
    why = workers_problem(workers)
    if why:
        raise ValueError(f"The 'workers' parameter of {engine} must be an integer >= 1 "
                         f"that this machine can hold ({why}). Got {workers!r} instead.")
    return workers


def batch_length(n, workers, batch_size=None, *, per_worker=10, largest=32):
    """Runs per batch for ``n`` runs on ``workers``: ``batch_size`` when given,
    else about ``per_worker`` batches per worker of at most ``largest`` runs."""
    if batch_size is None:
        batch_size = max(1, min(largest, math.ceil(n / (per_worker * max(1, workers)))))
    batch_size = int(batch_size)
    if batch_size < 1:
        raise ValueError(f"The 'batch_size' parameter must be an integer >= 1. "
                         f"Got {batch_size!r} instead.")
    return batch_size


def iter_batches(items, size):
    """``items`` (any iterable) in lists of ``size``, made as they are consumed."""
    items = iter(items)
    while batch := list(itertools.islice(items, size)):
        yield batch


def batches(items, workers, batch_size=None, *, per_worker=10, largest=32):
    """Split ``items`` into batches.

    With ``batch_size`` omitted, aim at ``per_worker`` batches per worker,
    each of at most ``largest`` runs: runs of a few hundred milliseconds
    then make tasks of seconds (scheduling costs milliseconds per task),
    and the last task leaves a worker idle for at most a tenth of its share.
    """
    items = list(items)
    if not items:
        return []
    size = batch_length(len(items), workers, batch_size, per_worker=per_worker,
                        largest=largest)
    return list(iter_batches(items, size))


class SerialEngine:
    """Evaluate the batches one after the other in this process.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import SerialEngine
    >>> engine = SerialEngine()
    >>> list(engine.map(abs, [-1, 2, -3])), engine.describe()
    ([1, 2, 3], {'engine': 'serial', 'workers': 1})
    """

    name = "serial"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = 1

    def map(self, func: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``func(task)`` for each task, in order."""
        for task in tasks:
            yield func(task)

    def close(self) -> None:
        """Nothing to release."""

    def describe(self) -> dict[str, Any]:
        """``{"engine": "serial", "workers": 1}``, for the saved metadata."""
        return {"engine": self.name, "workers": 1}


class JoblibEngine:
    """Evaluate the batches in local worker processes.

    On Linux, in a process that runs a single thread (a script, the command
    line), the workers are forked from this process once it has warmed
    itself (imported the study machinery, designed the controller and loaded
    the loop's compiled code: :meth:`start`), so they start with all of it
    in milliseconds (:class:`~hysteresis_ftc.studies.sweep.workers.ForkedPool`).
    Elsewhere -- macOS, Windows, a process with threads such as a notebook's
    kernel, where a fork is not safe -- they are joblib's loky workers, each
    importing the package (seconds), kept for the next study.

    Parameters
    ----------
    workers : int, optional
        Number of processes; all cores (``os.sched_getaffinity``) by default.
    processes : {"auto", "fork", "loky"}, default="auto"
        ``"auto"``: forked where that is safe (see above), loky otherwise;
        ``"fork"``: forked (Linux and macOS; the caller answers for its
        threads); ``"loky"``: loky's.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import JoblibEngine
    >>> engine = JoblibEngine(workers=1)
    >>> engine.describe()
    {'engine': 'joblib', 'workers': 1}
    >>> engine.close()
    """

    name = "joblib"

    def __init__(self, workers: int | None = None, *, processes: str = "auto") -> None:
        self.workers = _check_workers("JoblibEngine", workers) or _cpu_count()
        if processes not in ("auto", "fork", "loky"):
            raise ValueError(f"The 'processes' parameter of JoblibEngine must be one of "
                             f"'auto', 'fork', 'loky'. Got {processes!r} instead.")
        if processes == "fork":
            import multiprocessing

            if "fork" not in multiprocessing.get_all_start_methods():
                raise ValueError("The 'processes' parameter of JoblibEngine must be "
                                 "'auto' or 'loky' on a system without fork. Got 'fork' "
                                 "instead.")
        self.processes = processes
        self._pool: _workers.ForkedPool | None = None

    def _forks(self) -> bool:
        return self.workers > 1 and (self.processes == "fork" or (
            self.processes == "auto" and _workers.can_fork()))

    def start(self, func: Callable[..., Any], *args: Any) -> None:
        """Start the workers, each having run ``func(*args)`` once.

        Forked workers: ``func(*args)`` runs here, then they are forked and
        inherit what it loaded. Loky's: it runs in each of them, in the
        background (a new worker imports the package and loads the loop's
        generated code, seconds), while this process checks the study and
        opens its folder; :meth:`map` waits for these first.
        """
        if self.workers == 1 or self._pool is not None:
            return
        if self._forks():
            func(*args)
            self._pool = _workers.ForkedPool(self.workers)
        else:
            _workers.start(self.workers, func, *args)

    def map(self, func: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Yield ``func(task)`` for each task as the workers finish them (any order)."""
        tasks = iter(tasks)
        head = list(itertools.islice(tasks, 2))
        if self._pool is None and len(head) > 1 and self._forks():
            self._pool = _workers.ForkedPool(self.workers)
        if self._pool is not None:
            yield from self._pool.map_unordered(func, itertools.chain(head, tasks))
            return
        from joblib import delayed

        _workers.wait_started()  # let the workers finish starting
        if self.workers == 1 or len(head) <= 1:
            yield from (func(t) for t in itertools.chain(head, tasks))
            return
        yield from _workers.parallel(self.workers, pre_dispatch="4*n_jobs")(
            delayed(func)(t) for t in itertools.chain(head, tasks))

    def close(self) -> None:
        """Let forked workers end (loky keeps its workers for the next study)."""
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def describe(self) -> dict[str, Any]:
        """Engine name and number of workers, for the saved metadata."""
        return {"engine": self.name, "workers": self.workers}


class DaskEngine:
    """Evaluate the batches on a Dask distributed cluster.

    Parameters
    ----------
    scheduler : str, distributed.Client, or cluster, optional
        A scheduler address (``"tcp://10.0.0.5:8786"``), a ``Client``, or a
        cluster object (``LocalCluster``). Without one, a
        ``LocalCluster(n_workers=workers, threads_per_worker=1,
        processes=True)`` is started and closed with the engine.
    workers : int, optional
        Workers of the local cluster it starts (all cores by default).
    timeout : float, > 0, default=30.0
        Seconds to wait for the scheduler to answer when connecting, and for
        a worker when the cluster has none (from the start, or after its
        workers died); then :class:`ClusterError`.
    wait_for_workers : bool, default=False
        Wait for workers without bound instead (said once, in one line).
    poll : float, > 0, default=0.25
        Seconds between two looks at the cluster while no batch finishes.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import DaskEngine
    >>> DaskEngine(workers=1).describe()  # no cluster is started until the first map
    {'engine': 'dask', 'workers': 1, 'scheduler': None}
    """

    name = "dask"

    def __init__(self, scheduler: Any = None, workers: int | None = None, *,
                 timeout: float = 30.0, wait_for_workers: bool = False,
                 poll: float = 0.25) -> None:
        workers = _check_workers("DaskEngine", workers)
        for key, value in (("timeout", timeout), ("poll", poll)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not (0 < value < math.inf):
                raise ValueError(f"The {key!r} parameter of DaskEngine must be a finite "
                                 f"float > 0. Got {value!r} instead.")
        if not isinstance(wait_for_workers, bool):
            raise TypeError(f"The 'wait_for_workers' parameter of DaskEngine must be True "
                            f"or False. Got {wait_for_workers!r} instead.")
        self._scheduler = scheduler
        self._requested = workers
        self._client: Any = None
        self._owned: list[Any] = []
        self.timeout, self.wait_for_workers, self.poll = float(timeout), wait_for_workers, \
            float(poll)
        self.workers = workers or (_cpu_count() if scheduler is None else 1)

    @property
    def address(self) -> str:
        """The scheduler's address, for messages (``"a local cluster"`` before it starts)."""
        if isinstance(self._scheduler, str):
            return self._scheduler
        client = self._client
        try:
            return client.scheduler.address if client is not None else "a local cluster"
        except AttributeError:  # pragma: no cover - a client without a scheduler
            return "the cluster"

    def client(self) -> Any:
        """The ``distributed.Client`` (connecting or starting a cluster on first use).

        Raises
        ------
        ClusterError
            When the scheduler does not answer within ``timeout`` seconds.
        """
        if self._client is not None:
            return self._client
        import logging

        from distributed import Client, LocalCluster

        sched = self._scheduler
        if sched is None:
            cluster = LocalCluster(n_workers=self._requested or _cpu_count(),
                                   threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
            self._owned.append(cluster)
            self._client = Client(cluster)
            self._owned.insert(0, self._client)
            # our workers end with this process, even when it is killed
            self._client.run(watch_owner, os.getpid())
        elif isinstance(sched, Client):
            self._client = sched
        else:  # an address or a cluster object
            try:
                self._client = Client(sched, timeout=self.timeout)
            except (OSError, TimeoutError) as exc:
                where = sched if isinstance(sched, str) else repr(sched)
                raise ClusterError(
                    f"The Dask scheduler {where!r} cannot be reached: {_why(exc)}",
                    scheduler=where, reason="unreachable") from exc
            self._owned.append(self._client)
        threads = sum(self._client.nthreads().values())
        self.workers = max(1, threads)
        return self._client

    def map(self, func: Callable[[Any], Any], tasks: Iterable[Any]) -> Iterator[Any]:
        """Submit the tasks and yield the results as they complete (any order).

        At most ``8 * workers`` tasks (64 at least) wait on the cluster at a
        time; one more is submitted as each finishes, so that ``tasks`` may
        be made as they are needed.

        Raises
        ------
        ClusterError
            When the scheduler is lost (its connection closes), when the
            cluster has had no worker for ``timeout`` seconds (unless
            ``wait_for_workers``), or when a task's workers died three times.
        """
        from distributed import wait

        client = self.client()
        tasks = iter(tasks)

        def submit(n):
            return set(client.map(func, list(itertools.islice(tasks, n)), pure=False))

        pending = submit(max(64, 8 * self.workers))
        idle = None  # since when the cluster has had no worker
        try:
            while pending:
                try:
                    done, pending = wait(pending, timeout=self.poll,
                                         return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                except Exception as exc:  # noqa: BLE001 - cancelled: the scheduler went
                    raise self._lost(exc) from exc
                for fut in done:
                    yield self._result(fut)
                if done:
                    pending |= submit(len(done))
                    idle = None
                    continue
                idle = self._check_workers(client, idle)
        finally:
            for fut in pending:
                if not fut.done():
                    fut.cancel()

    def _result(self, fut):
        if fut.status == "cancelled":
            raise self._lost(None)
        try:
            return fut.result()
        except Exception as exc:
            if type(exc).__name__ == "KilledWorker":
                raise ClusterError(
                    f"The workers of the Dask scheduler {self.address!r} died while "
                    f"running a batch of runs, three times ({_why(exc)})",
                    scheduler=self.address, reason="workers_died") from exc
            if type(exc).__name__ in ("CancelledError", "FuturesCancelledError",
                                      "CommClosedError"):
                raise self._lost(exc) from exc
            raise

    def _lost(self, exc):
        return ClusterError(f"The Dask scheduler {self.address!r} was lost during the "
                            "study (the connection to it closed)", scheduler=self.address,
                            reason="lost")

    def _check_workers(self, client, idle):
        """``idle`` (when the cluster last had no worker, or ``None``), updated;
        raises :class:`ClusterError` past ``timeout`` without a worker."""
        # "connecting": the client lost its connection and reconnects, having
        # cancelled every future (distributed's own rule): the study's tasks are gone
        if client.status in ("connecting", "closing", "closed"):
            raise self._lost(None)
        try:  # (generous: the client's own thread may be busy sending tasks)
            n = len(client.nthreads(callback_timeout=max(self.timeout, 60.0)))
        except Exception as exc:  # noqa: BLE001 - the scheduler does not answer
            raise self._lost(exc) from exc
        if n:
            return None
        now = time.monotonic()
        if idle is None:
            if self.wait_for_workers:
                from ._notices import notify

                notify(f"The Dask scheduler {self.address!r} has no worker; the study "
                       "waits for one (start workers with: dask worker "
                       f"{self.address}).")
            return now
        if not self.wait_for_workers and now - idle >= self.timeout:
            raise ClusterError(
                f"The Dask scheduler {self.address!r} has had no worker for "
                f"{self.timeout:g} s", scheduler=self.address, reason="no_workers")
        return idle

    def close(self) -> None:
        """Close the client and the cluster this engine started (not given ones)."""
        for obj in self._owned:
            try:
                obj.close(timeout=min(self.timeout, 10.0))
            except TypeError:  # a cluster whose close takes no timeout
                obj.close()
            except Exception:  # noqa: BLE001 - a lost scheduler: nothing left to close
                pass
        self._owned = []
        self._client = None

    def describe(self) -> dict[str, Any]:
        """Engine name, workers and scheduler address, for the saved metadata."""
        addr = self._scheduler if isinstance(self._scheduler, str) else None
        return {"engine": self.name, "workers": self.workers, "scheduler": addr}


def _why(exc):
    """One line of an exception of the cluster: its message's first line."""
    text = str(exc).strip().splitlines()
    line = text[0] if text else type(exc).__name__
    return line if len(line) <= 200 else line[:197] + "..."


ENGINES = {"serial": SerialEngine, "joblib": JoblibEngine, "dask": DaskEngine}


def get_engine(engine="joblib", *, workers=None, scheduler=None, **dask):
    """An engine by name (``"serial"``, ``"joblib"``, ``"dask"``), or ``engine`` itself.

    ``dask`` holds the keywords of :class:`DaskEngine` (``timeout``,
    ``wait_for_workers``) for ``engine="dask"``.
    """
    if hasattr(engine, "map") and hasattr(engine, "close"):
        return engine
    if not isinstance(engine, str) or engine not in ENGINES:
        raise ValueError(f"The 'engine' parameter must be one of {sorted(ENGINES)} or an "
                         f"engine object. Got {engine!r} instead.")
    if scheduler is not None and engine != "dask":
        raise ValueError(f"A scheduler address is only used by the 'dask' engine; the "
                         f"engine is {engine!r}.")
    if engine == "dask":
        return DaskEngine(scheduler=scheduler, workers=workers, **dask)
    return ENGINES[engine](workers=workers)
