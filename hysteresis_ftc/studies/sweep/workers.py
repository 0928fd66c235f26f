"""Local worker processes of a study, light enough to start first.

Two kinds. On Linux, a process that runs a single thread forks its workers
(:class:`ForkedPool`) once it has imported the study machinery and loaded
the loop's compiled code: they start with all of it, in milliseconds, as
the floor's pool of the Performance page does. Elsewhere (macOS, Windows, a
process with threads such as a notebook's kernel, where a fork could copy a
lock held by another thread) they are joblib's loky workers, which import
the package afresh (seconds each). This module imports nothing heavy (nor
does the package's ``__init__``, which loads its names when first used), so
that the command line can start loky workers before it imports the study
machinery itself: the workers and the command line then start at the same
time. The loky workers are reusable: every :func:`parallel` has the same
arguments, so the study's own calls reuse the workers started here.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

__all__ = ["cpu_count", "alive", "watch_owner", "can_fork", "ForkedPool", "parallel",
           "start", "wait_started",
           "abandon_started"]

#: Background calls of :func:`start` not yet waited for.
_PENDING: list[Any] = []


def cpu_count() -> int:
    """The cores this process may run on.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import workers
    >>> workers.cpu_count() >= 1
    True
    """
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, killed but not yet reaped, does not).

    Examples
    --------
    >>> import os
    >>> from hysteresis_ftc.studies.sweep import workers
    >>> workers.alive(os.getpid())
    True
    """
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            return fh.read().rpartition(b")")[2].split()[0] != b"Z"
    except FileNotFoundError:
        return False
    except OSError:  # pragma: no cover - no /proc: ask the kernel
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True


def watch_owner(pid: int, interval: float = 0.5) -> None:
    """In a local worker process: exit as soon as the sweep's process ``pid`` ends.

    The initializer of the joblib workers. A sweep killed with ``kill -9``
    cannot stop its workers, and loky keeps idle workers for minutes; this
    thread ends the worker within ``interval`` seconds of its owner (or its
    parent) going. Never used for the workers of a cluster the user gives;
    the workers of the Dask cluster a
    :class:`~hysteresis_ftc.studies.sweep.DaskEngine` starts get it too.
    """
    parent = os.getppid()

    def watch():
        while True:
            time.sleep(interval)
            if os.getppid() != parent or not alive(pid):
                os._exit(1)

    threading.Thread(target=watch, name="hysteresis-ftc-watch-owner", daemon=True).start()


def can_fork() -> bool:
    """Whether this process may fork its study's workers: on Linux, with no
    thread but the one running.

    A fork copies the memory of every thread but runs only the caller's: a
    lock another thread held (a logger's, a queue's) stays locked in the
    child for ever. Native threads of the libraries (OpenBLAS's pool) are
    not Python threads and prepare themselves for a fork.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import workers
    >>> isinstance(workers.can_fork(), bool)
    True
    """
    import multiprocessing

    return (sys.platform.startswith("linux")
            and "fork" in multiprocessing.get_all_start_methods()
            and threading.active_count() == 1)


class ForkedPool:
    """``workers`` processes forked from this one now, for a study's batches.

    They inherit what this process has imported and loaded (the study
    machinery, the loop's generated code), so they start in milliseconds,
    and they end with it (:func:`watch_owner`), even when it is killed.
    Forked at once, before this process starts a thread of its own (a
    progress bar's); see :func:`can_fork`.

    Parameters
    ----------
    workers : int, >= 1

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import workers
    >>> pool = workers.ForkedPool(2)
    >>> sorted(pool.map_unordered(abs, [-1, 2, -3]))  # in any order
    [1, 2, 3]
    >>> pool.close()
    """

    def __init__(self, workers: int) -> None:
        import concurrent.futures
        import multiprocessing
        import warnings

        self.workers = workers
        with warnings.catch_warnings():
            # Python 3.12 counts the libraries' native threads too
            warnings.filterwarnings("ignore", message=r".*multi-threaded, use of fork\(\)",
                                    category=DeprecationWarning)
            self._pool = concurrent.futures.ProcessPoolExecutor(
                workers, mp_context=multiprocessing.get_context("fork"),
                initializer=watch_owner, initargs=(os.getpid(),))
            # with "fork", the first submission forks every worker at once
            pids = {f.result() for f in [self._pool.submit(os.getpid)
                                         for _ in range(workers)]}
        self.pids = pids

    def map_unordered(self, func: Callable[[Any], Any], tasks: Iterable[Any], *,
                      ahead: int | None = None) -> Iterator[Any]:
        """Yield ``func(task)`` for each task as the workers finish them.

        At most ``ahead`` tasks (four per worker by default) are sent ahead,
        so a study's tasks are made as they are sent. A task that raises
        raises here; a worker that dies raises
        ``concurrent.futures.process.BrokenProcessPool``.
        """
        import concurrent.futures

        ahead = ahead or 4 * self.workers
        pending: set[Any] = set()
        tasks = iter(tasks)
        while True:
            for task in tasks:
                pending.add(self._pool.submit(func, task))
                if len(pending) >= ahead:
                    break
            if not pending:
                return
            done, pending = concurrent.futures.wait(
                pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for future in done:
                yield future.result()

    def close(self) -> None:
        """Cancel what was not started, and let the workers end."""
        self._pool.shutdown(wait=True, cancel_futures=True)


def parallel(workers: int, pre_dispatch: str = "all") -> Any:
    """A ``joblib.Parallel`` on ``workers`` loky processes, results as they come.

    The workers end with this process, even when it is killed
    (:func:`watch_owner`); the arguments of the pool are the same at every
    call, so that loky reuses its workers. ``pre_dispatch`` bounds the tasks
    sent ahead (``"4*n_jobs"``: a study's tasks are made as they are sent,
    so that the first results come in seconds even for millions of runs).

    Examples
    --------
    >>> from joblib import delayed
    >>> from hysteresis_ftc.studies.sweep import workers
    >>> sorted(workers.parallel(1)(delayed(abs)(v) for v in [-1, 2, -3]))  # in any order
    [1, 2, 3]
    """
    from joblib import Parallel

    return Parallel(n_jobs=workers, backend="loky", return_as="generator_unordered",
                    batch_size=1, pre_dispatch=pre_dispatch, initializer=watch_owner,
                    initargs=(os.getpid(),))


def start(workers: int, func: Callable[..., Any], *args: Any) -> None:
    """Start ``workers`` processes now, each running ``func(*args)`` once, in the
    background; :func:`wait_started` waits for them.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import workers
    >>> workers.start(1, abs, -1)  # one worker, warmed by abs(-1)
    >>> workers.wait_started()
    """
    import warnings

    from joblib import delayed

    # a head start the process then drops (a study file with an error) is no
    # result lost: joblib's warning about unused results would only confuse
    warnings.filterwarnings("ignore", message=r"\d+ tasks have been successfully executed",
                            category=UserWarning, module=r"joblib\.parallel")
    _PENDING.append(parallel(workers)(delayed(func)(*args) for _ in range(workers)))


def wait_started() -> None:
    """Wait for the calls of :func:`start` (their results are dropped; a first
    task that fails leaves the study's own tasks to report the problem).

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import workers
    >>> workers.start(1, abs, -1)
    >>> workers.wait_started()  # returns once the head start is done; its result is dropped
    """
    while _PENDING:
        try:
            for _ in _PENDING.pop(0):
                pass
        except Exception:  # noqa: BLE001 - only a head start was lost
            pass



def abandon_started() -> None:
    """Let the calls of :func:`start` not waited for (a study refused before it
    ran) finish in the background, their results dropped.

    Closing them would abort loky's pool in the middle of its start (a race in
    its manager thread), and leaving them to the garbage collector at exit
    makes loky's shutdown fail noisily; a daemon thread that reads them to the
    end does neither, and ends with the process.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import workers
    >>> workers.start(1, abs, -1)
    >>> workers.abandon_started()  # a study refused before it ran: drain in the background
    """
    def drain(pending):
        try:
            for _ in pending:
                pass
        except Exception:  # noqa: BLE001 - only a head start is dropped
            pass

    while _PENDING:
        threading.Thread(target=drain, args=(_PENDING.pop(),), daemon=True,
                         name="hysteresis-ftc-head-start").start()
