"""Where the toolbox keeps what it generates: designs, loop modules, machine code.

A design (:func:`hysteresis_ftc.design_backstepping`) is derived once per
model structure and a loop's module generated and compiled once per loop
structure; both are written under :func:`cache_dir`, so later processes
and the workers of a parallel study load them instead of making them again.
Set ``HYSTERESIS_FTC_CACHE_DIR`` to move the cache; deleting the folder is
always safe (everything in it is made again when needed).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["cache_dir"]


def cache_dir() -> Path:
    """Directory of the generated modules (and numba's machine code).

    ``$HYSTERESIS_FTC_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME`` or
    ``~/.cache``, under ``hysteresis-ftc/loops``; the system's temporary
    directory if that cannot be written.

    Returns
    -------
    pathlib.Path
        An existing, writable directory.

    Raises
    ------
    OSError
        When no candidate directory can be created and written.

    Examples
    --------
    >>> from hysteresis_ftc.cache import cache_dir
    >>> cache_dir().is_dir()  # .../hysteresis-ftc/loops unless $HYSTERESIS_FTC_CACHE_DIR is set
    True
    """
    env = os.environ.get("HYSTERESIS_FTC_CACHE_DIR")
    if env:
        candidates = [Path(env)]
    else:
        root = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
        candidates = [Path(root) / "hysteresis-ftc" / "loops"]
    candidates.append(Path(tempfile.gettempdir()) / f"hysteresis-ftc-{os.getuid()}"
                      / "loops")
    for path in candidates:
        try:
            path.mkdir(parents=True, exist_ok=True)
            if os.access(path, os.W_OK):
                return path
        except OSError:
            continue
    raise OSError("no writable cache directory for generated loops; set "
                  "HYSTERESIS_FTC_CACHE_DIR")
