"""The package's type annotations, checked by mypy (configured in pyproject.toml).

The annotations of every public function and class are part of its
contract; mypy checks that they agree with the code and with each other.
The check is shown to fail on a module that contradicts its annotations, so
that a clean result is not a checker that reads nothing.
"""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def mypy(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "mypy", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


@pytest.mark.slow
def test_the_package_type_checks():
    proc = mypy("--no-error-summary", "--config-file", str(ROOT / "pyproject.toml"))
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_type_check_can_fail(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text(textwrap.dedent("""
        def half(x: float) -> float:
            return x / 2

        half("one")
    """))
    proc = mypy("--no-error-summary", "--ignore-missing-imports", str(bad), cwd=tmp_path)
    assert proc.returncode == 1
    assert 'Argument 1 to "half" has incompatible type "str"' in proc.stdout
