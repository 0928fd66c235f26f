"""The Python code blocks of the user-guide pages that promise runnable code run.

Each page listed here has self-contained ``.. code-block:: python`` blocks;
they are executed one after another in one namespace, as a reader pasting
them would.
"""

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"
PAGES = ["user_guide/controllers.rst", "user_guide/results.rst", "user_guide/deployment.rst",
         "user_guide/fmi.rst"]


def python_blocks(text):
    blocks, lines = [], text.splitlines()
    for i, line in enumerate(lines):
        if line.strip() == ".. code-block:: python":
            body = []
            for nxt in lines[i + 1:]:
                if nxt.strip() and not nxt.startswith("    "):
                    break
                body.append(nxt[4:])
            blocks.append("\n".join(body).strip("\n"))
    return blocks


@pytest.mark.parametrize("page", PAGES)
def test_the_pages_python_blocks_run(page):
    blocks = python_blocks((DOCS / page).read_text())
    assert blocks, f"{page} has no Python code block"
    namespace = {}
    for code in blocks:
        exec(compile(code, f"{page}", "exec"), namespace)


def test_the_controllers_page_builds_what_it_says():
    namespace = {}
    for code in python_blocks((DOCS / "user_guide/controllers.rst").read_text()):
        exec(compile(code, "controllers.rst", "exec"), namespace)
    assert namespace["loop"].name == "paper_case1"
    assert {s.name for s in namespace["loop"].syslist} >= {"controller", "lag1"}
    assert namespace["pd"].output_labels == ["uc[0]", "uc[1]", "uc_dot[0]", "uc_dot[1]"]
    assert re.fullmatch(r"controller", namespace["pd"].name)
