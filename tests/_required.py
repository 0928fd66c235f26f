"""What a test needs from the machine: under CI a missing one fails, elsewhere it skips.

``scripts/setup-and-test`` installs everything the tests need (compilers,
emulators, the extras, git, root for a tmpfs); under CI (``CI=true``) a
test whose need is missing fails, so that CI never passes by checking
nothing. Elsewhere the test skips and says what is missing.
"""

from __future__ import annotations

import os

import pytest


def missing(why: str) -> None:
    """Stop the test for want of ``why``: ``pytest.fail`` under CI, else ``pytest.skip``."""
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(why)
    pytest.skip(why)
