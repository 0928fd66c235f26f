"""What the machine can hold: the memory an output grid or a study would take.

A run's output grid is allocated whole (``n_points`` times each signal), and
a study holds a row per run: both are estimated before anything is
allocated, against the memory the machine has available now, so that a
mistyped ``n_points = 1e18`` is refused in one line naming it instead of
ending in numpy's ``MemoryError`` (or in the machine swapping).
"""

from __future__ import annotations

import os

__all__ = ["available_memory", "grid_bytes", "format_bytes", "GRID_COPIES"]

#: Arrays of the output grid's size a run holds at once: the solver's states
#: on the grid, their concatenation, the outputs and the response built from
#: them.
GRID_COPIES = 4


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation now, or ``None`` if unknown.

    ``MemAvailable`` of ``/proc/meminfo`` (what the kernel can give without
    swapping), else the free physical pages.

    Examples
    --------
    >>> from hysteresis_ftc.simulation import available_memory
    >>> memory = available_memory()
    >>> memory is None or memory > 0
    True
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):  # pragma: no cover - not POSIX
        return None


def grid_bytes(n_points: int, n_signals: int) -> int:
    """Bytes a run of ``n_points`` output times of ``n_signals`` signals
    (outputs and states, and the time) holds at once.

    Examples
    --------
    >>> from hysteresis_ftc.simulation import format_bytes, grid_bytes
    >>> grid_bytes(1001, 31), format_bytes(grid_bytes(1001, 31))
    (1025024, '1.03 MB')
    """
    return GRID_COPIES * 8 * int(n_points) * (int(n_signals) + 1)


def format_bytes(n: float) -> str:
    """``"1.5 GB"``: a size for a message (powers of 1000).

    Examples
    --------
    >>> from hysteresis_ftc.simulation import format_bytes
    >>> format_bytes(512), format_bytes(1.5e9)
    ('512 B', '1.5 GB')
    """
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if abs(n) < 1000 or unit == "PB":
            return f"{n:.3g} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1000
    return f"{n:.3g} EB"  # pragma: no cover - unreachable
