"""The Examples of every public docstring run, and print what they show.

Every object a public module lists in ``__all__`` (and the methods of its
classes) is searched for ``>>>`` examples, run with :mod:`doctest` as a
reader would paste them, one namespace per docstring; the output must
match what the docstring shows (whitespace normalised, ``...`` matching
anything). A new public name's Examples are checked by being there.
"""

from __future__ import annotations

import doctest
import importlib

import matplotlib
import pytest
from _api import public_modules

matplotlib.use("Agg")


def _public_modules():
    return public_modules()


def _examples():
    finder = doctest.DocTestFinder(exclude_empty=True)
    seen, tests = set(), []
    for modname in _public_modules():
        module = importlib.import_module(modname)
        found = finder.find(module, name=modname, module=module, globs={})
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            if callable(obj):
                found += finder.find(obj, name=f"{modname}.{name}", module=False, globs={})
        for test in found:
            where = test.docstring  # one docstring, wherever it is re-exported
            if test.examples and where not in seen:
                seen.add(where)
                tests.append(test)
    return tests


EXAMPLES = _examples()


def test_the_public_api_has_examples():
    # the entry points a first script uses carry runnable Examples
    names = {t.name.rsplit(".", 1)[-1] for t in EXAMPLES}
    assert {"simulate", "closed_loop", "closed_loop_case", "run_case",
            "design_backstepping", "StrictFeedbackModel", "Stuck", "PartialLoss",
            "bouc_wen_actuator", "compile_loop", "initial_state"} <= names, sorted(names)


@pytest.mark.parametrize("test", EXAMPLES, ids=[t.name for t in EXAMPLES])
def test_the_docstrings_examples_run(test):
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    messages = []
    runner.run(test, out=messages.append, clear_globs=True)
    assert runner.failures == 0, "".join(messages)[-4000:]
