"""The code is clean under ruff, with the rules pyproject.toml configures."""

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _ruff(*args, stdin=None):
    return subprocess.run([sys.executable, "-m", "ruff", *args], cwd=ROOT, input=stdin,
                          capture_output=True, text=True, timeout=300)


def test_ruff_is_configured_with_the_project_rules():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["ruff"]
    assert config["line-length"] == 100
    # pyflakes, pycodestyle (errors and warnings), bugbear, isort, pyupgrade
    assert {"F", "E", "W", "B", "I", "UP"} <= set(config["lint"]["select"])


def test_ruff_finds_what_its_rules_forbid():
    """The check can fail: an unused import, a mutable default, unsorted
    imports and an old-style format are each reported under this config."""
    bad = ("import sys\nimport os\n\n\ndef f(x=[]):\n    return '%s' % x\n")
    proc = _ruff("check", "--no-cache", "--stdin-filename", "hysteresis_ftc/_bad.py", "-",
                 stdin=bad)
    assert proc.returncode == 1
    for code in ("F401", "B006", "I001", "UP031"):
        assert code in proc.stdout, proc.stdout


def test_the_code_is_clean_under_ruff():
    proc = _ruff("check", "--no-cache", ".")
    assert proc.returncode == 0, proc.stdout + proc.stderr
