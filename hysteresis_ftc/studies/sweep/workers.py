"""Local worker processes of a study (joblib's loky), light enough to start first.

This module imports nothing heavy (nor does the package's ``__init__``,
which loads its names when first used), so that the command line can start a
study's workers before it imports the study machinery itself: the workers
(each importing python-control, sympy, numba and the loop's generated code,
seconds) and the command line then start at the same time. The workers are
loky's reusable ones: every :func:`parallel` has the same arguments, so the
study's own calls reuse the workers started here.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = ["cpu_count", "alive", "watch_owner", "parallel", "start", "wait_started",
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
