"""Packaging hygiene: the license as an SPDX expression, results/ ignored by git."""

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_the_license_is_an_spdx_string_with_a_setuptools_that_reads_it():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert data["project"]["license"] == "BSD-3-Clause"  # not the deprecated table
    requires = data["build-system"]["requires"]
    setuptools = [r for r in requires if r.startswith("setuptools")]
    assert len(setuptools) == 1
    m = re.fullmatch(r"setuptools>=(\d+)(?:\.\d+)*", setuptools[0])
    # PEP 639 license expressions need setuptools 77 or newer
    assert m and int(m.group(1)) >= 77, setuptools


def test_the_default_output_folder_is_ignored_by_git():
    # the README's and reproduce's default --out, results/, at the root only
    lines = [ln.strip() for ln in (ROOT / ".gitignore").read_text().splitlines()]
    assert "/results/" in lines


def test_setup_and_test_keeps_an_existing_venv():
    # `python3 -m venv .venv` over a venv whose pip was upgraded reinstalls the
    # bundled pip on top of it and breaks it: the second run must not do that
    script = (ROOT / "scripts" / "setup-and-test").read_text()
    lines = [ln.strip() for ln in script.splitlines() if "-m venv" in ln]
    assert lines == ["[ -x .venv/bin/python ] || python3 -m venv .venv"]
