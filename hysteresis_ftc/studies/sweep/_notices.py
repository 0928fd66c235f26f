"""What a sweep tells its user without stopping: one line each.

A lock taken over from a killed sweep, a ``study.json`` rebuilt from the
chunks, the leftovers of an interrupted write removed: none needs an
action, and each is said once, as a :class:`StudyNotice` (a
``RuntimeWarning``, so that filters written for those keep working). The
command line prints each as one line, ``hysteresis-ftc sweep: note: ...``.
"""

from __future__ import annotations

import warnings

__all__ = ["StudyNotice", "notify"]


class StudyNotice(RuntimeWarning):
    """Something a sweep did on its own that its user should know (one line)."""


def notify(message: str) -> None:
    """Issue ``message`` as a :class:`StudyNotice` (one line: newlines become spaces)."""
    warnings.warn(" ".join(str(message).split()), StudyNotice, stacklevel=3)
