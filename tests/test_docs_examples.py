"""Every example script runs headless, one test each.

The scripts in ``examples/<section>/plot_*.py`` (at the root of the
repository, plain scripts a user runs from a checkout, one folder per
section of the gallery) are executed by sphinx-gallery at build time;
running them here too means an example that breaks fails the test suite,
not only the docs build. They run cell by cell, as the gallery runs them,
and the figures open at the end of each cell (what the gallery shows under
it, before closing them) have no empty axes, a y label on every axis that
holds data, and no text reaching outside the figure (the gallery saves
figures as they are, so a clipped label is clipped in the page).
"""

from __future__ import annotations

import ast
import os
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
sys.path.insert(0, str(ROOT / "docs"))
from gallery import SECTIONS as GALLERY_SECTIONS  # noqa: E402

sys.path.remove(str(ROOT / "docs"))


def test_the_gallery_has_its_examples():
    names = {p.stem for p in SCRIPTS}
    assert {"plot_bouc_wen_loop", "plot_failure_types", "plot_paper_cases",
            "plot_gain_readings", "plot_adaptation_gain",
            "plot_relative_degree_3"} <= names


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_example_has_a_title_and_imports_only_public_names(script):
    assert script.parent.name in GALLERY_SECTIONS, (
        f"{script} is in no section of the gallery: {GALLERY_SECTIONS}")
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


def _cells(script):
    """The code cells of ``script``, split as sphinx-gallery splits them."""
    from sphinx_gallery.py_source_parser import split_code_and_text_blocks

    _, blocks = split_code_and_text_blocks(str(script))
    return [(block.lineno, block.content) for block in blocks if block.type == "code"]


def empty_axes(fig):
    """The axes of ``fig`` a reader sees drawn but empty (no data, no text, no image)."""
    return [ax for ax in fig.axes
            if ax.get_visible() and ax.axison and not ax.has_data()
            and not hasattr(ax, "_colorbar") and not ax.texts and not ax.images]


def _check_figures(where):
    """Check the open figures as the gallery shows them, then close them."""
    try:
        for num in plt.get_fignums():
            fig = plt.figure(num)
            assert any(ax.has_data() for ax in fig.axes), f"empty figure {where}"
            empty = [ax.get_title() or f"axes {i}" for i, ax in enumerate(fig.axes)
                     if ax in empty_axes(fig)]
            assert empty == [], f"figure {num} {where} shows empty axes: {empty}"
            # sphinx-gallery saves the figure as it is: every label inside it
            assert clipped_texts(fig) == [], f"figure {num} {where} clips"
            for ax in data_axes(fig):
                assert ax.get_ylabel(), (f"an axis without a y label in figure {num} "
                                         f"{where}: {ax.get_title()!r}")
    finally:
        plt.close("all")


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.stem for p in SCRIPTS])
def test_example_runs_headless(script, monkeypatch):
    """Each cell runs, and the figures open at its end (what the gallery shows
    under that cell, before it closes them) have no empty axes."""
    monkeypatch.chdir(script.parent)
    monkeypatch.setattr(sys, "argv", [str(script)])
    monkeypatch.setenv("MPLBACKEND", "Agg")
    plt.close("all")
    namespace = {"__name__": "__main__", "__file__": str(script)}
    drew = False
    for lineno, code in _cells(script):
        exec(compile(code, str(script), "exec"), namespace)
        drew = drew or bool(plt.get_fignums())
        _check_figures(f"at the end of the cell at line {lineno} of {script.name}")
    assert drew, f"{script.name} drew no figure"
    assert os.environ["MPLBACKEND"] == "Agg"


def test_the_figure_check_sees_an_axes_drawn_in_a_later_cell(tmp_path, monkeypatch):
    # the sampled-data example once drew its lower panel one cell late: the
    # gallery showed it empty
    script = tmp_path / "plot_late.py"
    script.write_text('"""\nLate\n====\n"""\n\n# %%\nimport matplotlib.pyplot as plt\n'
                      'fig, axes = plt.subplots(2, 1)\naxes[0].plot([0, 1])\n'
                      'axes[0].set_ylabel("y")\n\n# %%\naxes[1].plot([1, 0])\n'
                      'axes[1].set_ylabel("y")\nplt.show()\n')
    with pytest.raises(AssertionError, match="shows empty axes"):
        test_example_runs_headless(script, monkeypatch)


def test_the_examples_live_in_one_folder():
    # the gallery reads examples/<section>/; a script elsewhere would be lost
    stray = sorted(p.name for p in (ROOT / "docs").rglob("plot_*.py")
                   if "_build" not in p.parts and "auto_examples" not in p.parts)
    assert stray == [], f"gallery scripts belong in examples/, not docs/: {stray}"
    loose = sorted(p.name for p in EXAMPLES.glob("*.py"))
    assert loose == [], f"gallery scripts belong in a section of examples/: {loose}"
    assert (EXAMPLES / "README.rst").is_file()  # the gallery's header
    for section in GALLERY_SECTIONS:
        assert (EXAMPLES / section / "README.rst").is_file(), section
        assert list((EXAMPLES / section).glob("plot_*.py")), f"section {section} is empty"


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
