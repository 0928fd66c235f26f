"""Every example script runs headless, one test each.

The scripts in ``examples/plot_*.py`` (at the root of the repository, plain
scripts a user runs from a checkout) are executed by sphinx-gallery at
build time; running them here too means an example that breaks fails the
test suite, not only the docs build. Each figure they draw has a y label on
every axis that holds data, and no text reaching outside the figure (the
gallery saves figures as they are, so a clipped label is clipped in the
page).
"""

from __future__ import annotations

import ast
import os
import runpy
import sys
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from _figures import clipped_texts, data_axes  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
SCRIPTS = sorted(EXAMPLES.glob("*/plot_*.py"))


def test_the_gallery_has_its_examples():
    names = {p.stem for p in SCRIPTS}
    assert {"plot_bouc_wen_loop", "plot_failure_types", "plot_paper_cases",
            "plot_gain_readings", "plot_adaptation_gain",
            "plot_relative_degree_3"} <= names


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_example_has_a_title_and_imports_only_public_names(script):
    tree = ast.parse(script.read_text())
    doc = ast.get_docstring(tree)
    assert doc is not None, "sphinx-gallery needs a leading docstring"
    lines = doc.strip().splitlines()
    # an RST title: a line underlined by '=' of at least its length
    assert len(lines) >= 2 and set(lines[1]) == {"="} and len(lines[1]) >= len(lines[0])
    assert "# %%" in script.read_text(), "cells are separated by '# %%'"
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            parts = node.module.split(".")
            assert not any(p.startswith("_") for p in parts), node.module
            assert parts[0] != "tests", node.module
            if parts[0] == "hysteresis_ftc":
                assert not any(a.name.startswith("_") for a in node.names)


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_example_runs_headless(script, monkeypatch):
    monkeypatch.chdir(script.parent)
    monkeypatch.setattr(sys, "argv", [str(script)])
    monkeypatch.setenv("MPLBACKEND", "Agg")
    before = set(plt.get_fignums())
    try:
        runpy.run_path(str(script), run_name="__main__")
        made = set(plt.get_fignums()) - before
        assert made, f"{script.name} drew no figure"
        for num in made:
            fig = plt.figure(num)
            assert any(ax.has_data() for ax in fig.axes), f"empty figure in {script.name}"
            # sphinx-gallery saves the figure as it is: every label inside it
            assert clipped_texts(fig) == [], f"figure {num} of {script.name} clips"
            for ax in data_axes(fig):
                assert ax.get_ylabel(), (f"an axis without a y label in figure {num} "
                                         f"of {script.name}: {ax.get_title()!r}")
    finally:
        plt.close("all")
    assert os.environ["MPLBACKEND"] == "Agg"


def test_the_examples_live_in_one_folder():
    # the gallery reads examples/; a script left in docs/examples would be lost
    stray = sorted(p.name for p in (ROOT / "docs").rglob("plot_*.py")
                   if "_build" not in p.parts and "auto_examples" not in p.parts)
    assert stray == [], f"gallery scripts belong in examples/, not docs/: {stray}"
    assert (EXAMPLES / "README.rst").is_file()  # the gallery's header


@pytest.mark.slow
def test_an_example_runs_as_a_plain_script_from_a_checkout(tmp_path):
    import subprocess

    proc = subprocess.run([sys.executable, str(EXAMPLES / "hysteresis" / "plot_bouc_wen_loop.py")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, MPLBACKEND="Agg"))
    assert proc.returncode == 0, proc.stderr
    assert "peak of zeta:" in proc.stdout


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_example_shows_its_figures_when_run_as_a_script(script):
    assert script.read_text().rstrip().endswith("plt.show()")
