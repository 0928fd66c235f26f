"""The README's first closed loop runs and prints what the README says it prints."""

import contextlib
import io
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


def _section(title):
    text = README.read_text()
    start = text.index(f"## {title}")
    end = text.find("\n## ", start + 1)
    return text[start:end if end >= 0 else None]


def test_the_first_closed_loop_prints_what_the_readme_says():
    section = _section("A first closed loop")
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    claimed = re.search(r"It prints `max \|e\| over the last second: ([0-9.]+)`", section)
    assert claimed, "the README must say what the snippet prints"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    printed = re.fullmatch(r"max \|e\| over the last second: ([0-9.]+)\n", out.getvalue())
    assert printed, out.getvalue()
    assert float(printed.group(1)) == pytest.approx(float(claimed.group(1)), abs=2e-3)


def test_the_readme_uses_the_horizon_of_the_docs():
    section = _section("A first closed loop")
    docs = (README.parent / "docs" / "getting_started.rst").read_text()
    horizon = re.search(r"hf\.simulate\(loop, ([0-9.]+)\)", section).group(1)
    assert f"hf.simulate(loop, {horizon})" in docs


def test_the_readme_says_what_metrics_json_records():
    text = README.read_text()
    for word in ("max_abs_e_last_1s", "package version", "horizon", "solver", "date"):
        assert word in text
