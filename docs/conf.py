"""Sphinx configuration of the hysteresis-ftc documentation.

Build with ``bash scripts/build-docs`` (warnings are errors). That script
also fetches the MathJax release the pages use into
``docs/_build/mathjax-static/``; the equations are typeset in the browser
from the built site itself, with no network.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import hysteresis_ftc  # noqa: E402

HERE = Path(__file__).resolve().parent

import sys  # noqa: E402

sys.path.insert(0, str(HERE))
import api_found  # noqa: E402
import gallery  # noqa: E402

api_found.write()  # the found models' and controllers' entries (api/models.rst)

project = "hysteresis-ftc"
author = "hysteresis-ftc developers"
copyright = "2026, hysteresis-ftc developers"
release = hysteresis_ftc.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "sphinxarg.ext",
    "matplotlib.sphinxext.plot_directive",
]

templates_path = ["_templates"]
exclude_patterns = ["_build", "_inventories", "Thumbs.db", ".DS_Store"]
root_doc = "index"

# Every cross-reference must resolve (with -W, one that does not fails the
# build): to a page of these docs or, through the inventories below, to the
# documentation of the libraries the toolbox builds on.
nitpicky = True

# -- Links to other projects' documentation, offline ---------------------------
# The inventories live in docs/_inventories (see its README.rst): two as the
# projects ship them, the others written by hand in Sphinx's plain format
# with the names these pages cite, compressed here at every build.
INVENTORIES = HERE / "_inventories"
_BUILT_INVENTORIES = HERE / "_build" / "inventories"


def _inventory(name: str) -> str:
    """The path of the ``objects.inv`` of ``name``, compressed from its text when hand-made."""
    import zlib

    shipped = INVENTORIES / f"{name}.inv"
    if shipped.is_file():
        return str(shipped)
    lines = (INVENTORIES / f"{name}.txt").read_text().splitlines(keepends=True)
    head, body = "".join(lines[:4]), "".join(lines[4:])
    _BUILT_INVENTORIES.mkdir(parents=True, exist_ok=True)
    target = _BUILT_INVENTORIES / f"{name}.inv"
    target.write_bytes(head.encode() + zlib.compress(body.encode(), 9))
    return str(target)


intersphinx_mapping = {
    name: (url, _inventory(name)) for name, url in {
        "python": "https://docs.python.org/3/",
        "scipy": "https://docs.scipy.org/doc/scipy/",
        "control": "https://python-control.readthedocs.io/en/stable/",
        "numpy": "https://numpy.org/doc/stable/",
        "matplotlib": "https://matplotlib.org/stable/",
        "filterpy": "https://filterpy.readthedocs.io/en/latest/",
        "sympy": "https://docs.sympy.org/latest/",
        "pandas": "https://pandas.pydata.org/docs/",
    }.items()
}
intersphinx_timeout = 1

# -- API reference ------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = False
autodoc_typehints = "none"
autodoc_member_order = "bysource"
autoclass_content = "class"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False



def _extract_summary(doc, settings):
    """``sphinx.ext.autosummary.extract_summary`` with its sentence check fixed.

    Sphinx 9.0 re-parses the whole first stanza, instead of the candidate
    sentence, when it checks that cutting at a period breaks no inline
    markup, so "write ``fig1.png .. fig6.png``" is cut inside the literal.
    This is the same function parsing the candidate.
    """
    from docutils import nodes
    from sphinx.ext import autosummary as asum

    stanza = []
    for line in doc:
        if not line or line.isspace():
            if stanza:
                break
            continue
        stanza.append(line)
    if not stanza:
        return ""
    node = asum._parse_summary(stanza, settings)
    if isinstance(node[0], nodes.section):
        summary = node[0].astext().strip()
    elif not isinstance(node[0], nodes.paragraph):
        summary = stanza[0].strip()
    else:
        sentences = asum.periods_re.split(" ".join(stanza))
        summary = sentences[0].strip()
        if len(sentences) > 1:
            for i in range(len(sentences)):
                summary = ". ".join(sentences[: i + 1]).rstrip(".") + "."
                trial = asum._parse_summary([summary], settings)
                if summary.endswith(asum.WELL_KNOWN_ABBREVIATIONS):
                    continue
                if not any(trial.findall(nodes.system_message)):
                    break
    return asum.literal_re.sub(".", summary)


def _patch_autosummary():
    from sphinx.ext import autosummary as asum

    asum.extract_summary = _extract_summary


_patch_autosummary()

# -- Math: MathJax 3 served from the built site (no network) -----------------
MATHJAX_STATIC = HERE / "_build" / "mathjax-static"
MATHJAX_FILE = "mathjax/tex-svg-full.js"
if not (MATHJAX_STATIC / MATHJAX_FILE).is_file():
    raise RuntimeError(
        f"MathJax is missing from {MATHJAX_STATIC}: build the docs with "
        "'bash scripts/build-docs', which installs it from the npm registry.")
mathjax_path = MATHJAX_FILE
mathjax3_config = {
    "tex": {"tags": "none"},
    "svg": {"fontCache": "global"},
    # the site is offline: no menu item may try to fetch a component
    "options": {"enableMenu": False},
}

# -- HTML ---------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"hysteresis-ftc {release}"
html_static_path = ["_static", str(MATHJAX_STATIC)]
html_css_files = ["custom.css"]
html_favicon = "_static/favicon.svg"
html_last_updated_fmt = None
html_show_sourcelink = False
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "navbar_align": "left",
    # one row of navbar at 1400 px however many pages there are: the first
    # eight toctree entries of index.rst (short titles), the rest under "More"
    "header_links_before_dropdown": 8,
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
    "secondary_sidebar_items": ["page-toc"],
}
# an empty default mode makes the theme log a console error on a first visit
html_context = {"default_mode": "light"}
# Top-level pages have no subpages: no "Section Navigation" sidebar, which
# would be empty (the page's own contents are in the right-hand "On this page").
html_sidebars = {"*": []}

# -- Figures from code: the plot directive (Theory page) ----------------------
plot_include_source = True
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 96)]
plot_rcparams = {"figure.figsize": (6.4, 3.6), "figure.autolayout": True}
# each block imports what it uses, as the reader who copies it must
plot_pre_code = ""

# -- Gallery ------------------------------------------------------------------
# The examples live in examples/ at the root of the repository (as in
# scikit-learn), plain scripts that run from a checkout; the gallery renders them.
sphinx_gallery_conf = {
    "examples_dirs": ["../examples"],
    "gallery_dirs": ["auto_examples"],
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"__init__\.py",
    # sections in the order of gallery.SECTIONS, examples in gallery.FIRST's
    "subsection_order": [f"../examples/{name}" for name in gallery.SECTIONS],
    "within_subsection_order": "gallery.ExampleOrder",
    "doc_module": ("hysteresis_ftc",),
    "backreferences_dir": "gen_modules/backreferences",
    "reference_url": {"hysteresis_ftc": None},
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "remove_config_comments": True,
    "download_all_examples": False,
    # every example page states its run time (the gallery lists them all)
    "min_reported_time": 0,
    # the timing page loads DataTables from a CDN: the site must work offline
    "write_computation_times": False,
    "show_memory": False,
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "first_notebook_cell": None,
    # a cell's last value is shown only when it renders as a table (pandas);
    # a matplotlib object's repr ("<matplotlib.legend.Legend object at ...>")
    # is never printed
    "capture_repr": ("_repr_html_",),
}

# Examples run with the same headless backend as the test suite.
os.environ.setdefault("MPLBACKEND", "Agg")



# -- Long API titles ------------------------------------------------------------
_H1 = re.compile(r"(<h1>)([^<]+)(<a class=\"headerlink\")")


def _breakable_titles(app, pagename, templatename, context, doctree):
    """Let a dotted title (``hysteresis_ftc.blocks.bouc_wen_actuator``) wrap at its dots.

    A word break opportunity (``<wbr>``) after each ``.`` of the
    page's ``<h1>``: a long name then wraps between its parts instead of
    running out of the page (or being cut in the middle of a word).
    """
    body = context.get("body")
    if body:
        context["body"] = _H1.sub(
            lambda m: m[1] + m[2].replace(".", ".<wbr>") + m[3],
            body, count=1)


# -- Names re-exported by a package ------------------------------------------------


def _public_bases(app, name, obj, options, bases):
    """Show a class's first public ancestors in "Bases:", never a private class.

    ``Morris`` derives from ``_SALibDesign``, which the reference does not
    document (a link to it would resolve nowhere): each private base is
    replaced by its own bases, until the names are public.
    """
    out = []
    for base in bases:
        while base.__name__.startswith("_") and base.__bases__:
            base = base.__bases__[0]
        if base not in out and base is not object:
            out.append(base)
    bases[:] = out or [object]


def _reexported_module(package: str, attr: str) -> str | None:
    """The module a package's ``__init__`` imports ``attr`` from, read from its source."""
    import ast
    import importlib.util

    spec = importlib.util.find_spec(package)
    if spec is None or not spec.origin or not spec.origin.endswith("__init__.py"):
        return None
    tree = ast.parse(Path(spec.origin).read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and any(a.name == attr for a in node.names):
            base = package.split(".")
            if node.level:
                base = base[:len(base) - node.level + 1]
                return ".".join(base + ([node.module] if node.module else []))
            return node.module
    return None


def _data_docs(app, what, name, obj, options, lines):
    """A module constant's ``#:`` comment, also where a package re-exports it.

    Sphinx reads the ``#:`` comment of a constant from the module that
    documents it; for ``hysteresis_ftc.iss.LAYERS``, defined in a private
    module and imported by the package, it finds none and shows the
    docstring of the value's type ("Built-in immutable sequence...").
    This reads the comment where the constant is defined, and shows nothing
    rather than the type's docstring.
    """
    import inspect

    from sphinx.pycode import ModuleAnalyzer

    if what not in ("data", "attribute"):
        return
    type_doc = (inspect.getdoc(type(obj)) or "").strip()
    # numpydoc may have reformatted the docstring already: compare its first line
    first = type_doc.splitlines()[0] if type_doc else None
    if lines and not (first and any(first in line for line in lines)):
        return
    module, _, attr = name.rpartition(".")
    source = _reexported_module(module, attr)
    doc = None
    if source:
        try:
            doc = ModuleAnalyzer.for_module(source).find_attr_docs().get(("", attr))
        except Exception:  # the source cannot be analysed: show nothing
            doc = None
    lines[:] = list(doc or [])


def setup(app):
    app.connect("autodoc-process-bases", _public_bases)
    app.connect("autodoc-process-docstring", _data_docs)
    app.connect("html-page-context", _breakable_titles)
    # after sphinx-gallery has run the examples (its handler has priority 500)
    app.connect("builder-inited", gallery.add_run_times, priority=900)
