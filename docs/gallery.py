"""The gallery's order and the table of its run times.

The examples live in sections, one folder each under ``examples/`` at the
root of the repository (:data:`SECTIONS`, in the order of the gallery page);
within a section they come in the order of :data:`FIRST` and then by file
name. After sphinx-gallery has run them, :func:`add_run_times` appends to the
gallery's page a table of the time each script took in that build (read
from the line sphinx-gallery writes at the foot of each example's page), so
the page states measured run times, not promised ones.
"""

from __future__ import annotations

import re
from pathlib import Path

#: The gallery's sections, folders of ``examples/``, in page order.
SECTIONS = ["paper", "hysteresis", "failures", "studies", "sensing", "deployment"]

#: Examples placed first in their section, the rest following by file name.
FIRST = ["plot_paper_cases.py", "plot_bouc_wen_loop.py", "plot_failure_types.py"]

_TIME = re.compile(r"\*\*Total running time of the script:\*\*\s*\(\s*(\d+)\s*minutes\s*"
                   r"([\d.]+)\s*seconds\)")
_TITLE = re.compile(r"^(.+)\n=+\s*$", re.M)


class ExampleOrder:
    """Sort key of the examples of one section (sphinx-gallery's protocol)."""

    def __init__(self, src_dir):
        self.src_dir = src_dir

    def __repr__(self) -> str:
        return f"<{type(self).__name__}>"

    def __call__(self, filename: str) -> tuple[int, str]:
        name = Path(filename).name
        return (FIRST.index(name) if name in FIRST else len(FIRST), name)


def run_times(gallery: Path) -> list[tuple[str, str, str, float]]:
    """``(section, page, title, seconds)`` of every example page under ``gallery``."""
    rows = []
    for section in SECTIONS:
        order = ExampleOrder(gallery / section)
        for page in sorted((gallery / section).glob("plot_*.rst"),
                           key=lambda page: order(page.stem + ".py")):
            text = page.read_text()
            found, title = _TIME.search(text), _TITLE.search(text)
            if found and title:
                seconds = 60 * int(found[1]) + float(found[2])
                rows.append((section, page.stem, title[1].strip(), seconds))
    return rows


def add_run_times(app) -> None:
    """Append the table of run times to the gallery's index page (``builder-inited``)."""
    gallery = Path(app.srcdir) / "auto_examples"
    index = gallery / "index.rst"
    rows = run_times(gallery)
    if not index.is_file() or not rows:
        return
    marker = ".. _gallery-run-times:"
    text = index.read_text()
    if marker in text:
        text = text[:text.index(marker)]
    table = [marker, "", "Run times", "---------", "",
             "The time each script took when these pages were built, on the machine",
             "that built them (the examples run one after another, each in a fresh",
             "state of matplotlib).", "",
             ".. list-table::", "   :header-rows: 1", "   :widths: 70 15 15", "",
             "   * - example", "     - section", "     - seconds"]
    for section, page, title, seconds in rows:
        table += [f"   * - :ref:`{title} <sphx_glr_auto_examples_{section}_{page}.py>`",
                  f"     - {section}", f"     - {seconds:.1f}"]
    table += ["   * - all the examples", "     -", f"     - {sum(r[3] for r in rows):.0f}"]
    index.write_text(text.rstrip() + "\n\n" + "\n".join(table) + "\n")
