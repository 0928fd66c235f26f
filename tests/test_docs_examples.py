"""Every gallery script of the documentation runs headless, one test each.

The scripts in ``docs/examples/plot_*.py`` are executed by sphinx-gallery at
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

EXAMPLES = Path(__file__).resolve().parent.parent / "docs" / "examples"
SCRIPTS = sorted(EXAMPLES.glob("plot_*.py"))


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
