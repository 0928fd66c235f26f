"""The code of every page runs when a reader pastes it.

For each page of the documentation (every ``.rst`` file under ``docs/``
that the build reads, the generated ones aside), its ``.. code-block::
python`` blocks, its ``.. plot::`` blocks and the ``>>>`` lines of its
``pycon`` blocks are pasted in order into a fresh interpreter, one per page,
as a reader copying them would: nothing is imported or defined for them.
After each ``.. plot::`` block no axes of an open figure is empty. A new
page is checked by being there.

Code that is not meant to run as it stands (a fragment, a signature) is
shown as ``.. code-block:: text``; a literal block (``::``), which Sphinx
highlights as Python, must say what it is (``.. code-block:: bash``, ...).
A page that shows whole files of the package (python blocks with a
``:caption:`` that is their path, such as ``hysteresis_ftc/failures/bias.py``)
runs in a copy of the package with those files in place, in
``tests/test_extending.py``.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"
# generated at build time, or not pages (the inventories' notes)
SKIP = ("_build", "auto_examples", "gen_modules", "_inventories", "_templates")


def pages():
    return sorted(str(p.relative_to(DOCS)) for p in DOCS.rglob("*.rst")
                  if not any(part in SKIP for part in p.relative_to(DOCS).parts)
                  and p.relative_to(DOCS).parts[:2] != ("api", "generated"))


_DIRECTIVE = re.compile(r"^(\s*)\.\. (code-block|code|sourcecode|plot)::\s*(\S*)\s*$")


def _body(lines, start, indent):
    """The indented body of the directive at ``lines[start]``, its options dropped."""
    body, i = [], start + 1
    while i < len(lines) and (not lines[i].strip() or
                              len(lines[i]) - len(lines[i].lstrip()) > indent):
        body.append(lines[i])
        i += 1
    text = textwrap.dedent("\n".join(body)).strip("\n").splitlines()
    while text and re.match(r"^:[\w-]+:", text[0]):
        text.pop(0)
    return "\n".join(text).strip("\n")


def code_blocks(text):
    """``[(kind, line, code)]`` of a page: ``python``, ``plot`` and ``pycon`` blocks."""
    lines, out = text.splitlines(), []
    for i, line in enumerate(lines):
        m = _DIRECTIVE.match(line)
        if not m:
            continue
        directive, language = m[2], m[3].lower()
        kind = "plot" if directive == "plot" else language
        if kind not in ("python", "python3", "py", "plot", "pycon"):
            continue
        code = _body(lines, i, len(m[1]))
        if kind == "pycon":
            code = "\n".join(ln[4:] for ln in code.splitlines()
                             if ln.startswith((">>> ", "... ")) or ln in (">>>", "..."))
        out.append(("plot" if kind == "plot" else "python", i + 1, code))
    return out


_CAPTION = re.compile(r"^(\s*)\.\. code-block:: python\s*\n\1   :caption: (\S+\.py)\s*$", re.M)


def file_blocks(text):
    """``{path: code}`` of a page's python blocks captioned with a file's path."""
    lines = text.splitlines()
    out = {}
    for m in _CAPTION.finditer(text):
        start = text.count("\n", 0, m.start())
        out[m[2]] = _body(lines, start, len(m[1]))
    return out


def literal_blocks(text):
    """Line numbers of ``::`` literal blocks (Sphinx would highlight them as Python)."""
    return [i + 1 for i, line in enumerate(text.splitlines())
            if line.rstrip().endswith("::") and not line.lstrip().startswith(".. ")]


# Runs in the fresh interpreter: each block in turn in one namespace, and
# after a plot block the figures it left open, checked for empty axes.
_RUNNER = r'''
import json, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

def empty_axes():
    return [f"figure {n}: {ax.get_title() or 'axes %d' % i}"
            for n in plt.get_fignums()
            for i, ax in enumerate(plt.figure(n).axes)
            if ax.get_visible() and ax.axison and not ax.has_data()
            and not hasattr(ax, "_colorbar") and not ax.texts and not ax.images]

page, blocks = json.loads(sys.stdin.read())
namespace = {"__name__": "__main__"}
for kind, line, code in blocks:
    exec(compile(code, f"{page}, the {kind} block at line {line}", "exec"), namespace)
    if kind == "plot":
        empty = empty_axes()
        if empty:
            sys.exit(f"{page}, the plot block at line {line}: empty axes {empty}")
        plt.close("all")
'''


def run_page(page, blocks, cwd, **env):
    return subprocess.run([sys.executable, "-c", _RUNNER], input=json.dumps([page, blocks]),
                          cwd=cwd, capture_output=True, text=True, timeout=900,
                          env=dict(os.environ, MPLBACKEND="Agg", **env))


@pytest.mark.parametrize("page", pages())
def test_the_pages_code_runs_when_pasted(page, tmp_path):
    text = (DOCS / page).read_text()
    assert literal_blocks(text) == [], (
        f"{page}: literal blocks ('::') at lines {literal_blocks(text)}: say what they "
        "hold (.. code-block:: bash / text / python)")
    blocks = code_blocks(text)
    if not blocks or file_blocks(text):
        return  # nothing to run, or run in a copy of the package (test_extending.py)
    # in an empty folder: a page that writes files writes them there
    proc = run_page(page, blocks, tmp_path)
    assert proc.returncode == 0, f"{page}:\n{proc.stderr[-4000:]}"


def test_the_check_sees_a_name_from_another_page(tmp_path):
    blocks = code_blocks(".. code-block:: python\n\n   import numpy as np\n\n"
                         ".. plot::\n   :include-source:\n\n   plt.plot(np.arange(3))\n")
    assert [kind for kind, _, _ in blocks] == ["python", "plot"]
    proc = run_page("page.rst", blocks, tmp_path)
    assert proc.returncode != 0 and "NameError: name 'plt'" in proc.stderr


def test_the_check_sees_an_empty_axes(tmp_path):
    blocks = code_blocks(".. plot::\n\n   import matplotlib.pyplot as plt\n"
                         "   fig, axes = plt.subplots(2)\n   axes[0].plot([0, 1])\n")
    proc = run_page("page.rst", blocks, tmp_path)
    assert proc.returncode != 0 and "empty axes" in proc.stderr


def test_the_controllers_page_builds_what_it_says():
    namespace = {}
    for _kind, _, code in code_blocks((DOCS / "user_guide/controllers.rst").read_text()):
        exec(compile(code, "controllers.rst", "exec"), namespace)
    assert namespace["loop"].name == "paper_case1"
    assert {s.name for s in namespace["loop"].syslist} >= {"controller", "lag1"}
    assert namespace["pd"].output_labels == ["uc[0]", "uc[1]", "uc_dot[0]", "uc_dot[1]"]
    assert re.fullmatch(r"controller", namespace["pd"].name)
