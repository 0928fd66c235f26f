"""Every documented default is the signature's, for every public function.

As python-control's docstring tests do: the ``default=...`` of each entry of
a numpydoc ``Parameters`` section is compared with the default of the
parameter in the signature. A default written in words (``default=zeros``,
``default=all 1.0``, ``default=paper's``) is a description of a ``None``
that the function fills, and the signature's default must then be ``None``.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import math
import pkgutil
import re

import numpy as np
import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

import hysteresis_ftc

_DEFAULT = re.compile(r"default\s*[=:]\s*(.+?)\s*$")


def _public_modules():
    names = ["hysteresis_ftc"]
    for info in pkgutil.walk_packages(hysteresis_ftc.__path__, "hysteresis_ftc."):
        if not any(p.startswith("_") for p in info.name.split(".")[1:]):
            names.append(info.name)
    return names


def _public_callables():
    seen, out = set(), []
    for modname in _public_modules():
        mod = importlib.import_module(modname)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name)
            target = obj.__init__ if inspect.isclass(obj) else obj
            if not callable(obj) or id(obj) in seen or inspect.ismodule(obj):
                continue
            seen.add(id(obj))
            if inspect.isclass(obj) or inspect.isfunction(obj):
                out.append((f"{modname}.{name}", obj, target))
    return out


def _has_signature(target):
    try:
        inspect.signature(target)
    except (TypeError, ValueError):
        return False
    return True


# a callable without a signature (a C type) has no defaults to document
CALLABLES = [c for c in _public_callables() if _has_signature(c[2])]


_NAMES = {"inf": math.inf, "nan": math.nan, "True": True, "False": False, "None": None}


def _literal(text, namespace=None):
    """``(True, value)`` of a default written as a Python value, else ``(False, text)``.

    Literals, ``inf``, a class by its name and a constant of the function's
    module (``FAILURES``) are values; anything else (``zeros``, ``[1, 0, ...,
    0]``, ``paper's``) is words.
    """
    text = text.strip().rstrip(".")
    if text.startswith("``") and text.endswith("``"):
        text = text[2:-2]
    if "..." in text:
        return False, text
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError:
        return False, text
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    scope = dict(_NAMES, **{k: v for k, v in (namespace or {}).items() if k in names})
    scope.update({k: getattr(__builtins__, k, None) if not isinstance(__builtins__, dict)
                  else __builtins__.get(k) for k in names - set(scope)})
    if any(scope.get(n) is None and n != "None" for n in names):
        return False, text
    if not all(isinstance(n, (ast.Expression, ast.Constant, ast.Name, ast.Load, ast.Tuple,
                              ast.List, ast.UnaryOp, ast.USub, ast.Attribute))
               for n in ast.walk(tree)):
        return False, text
    try:
        return True, eval(compile(tree, "<default>", "eval"), {"__builtins__": {}}, scope)
    except Exception:  # noqa: BLE001 - not a value after all
        return False, text


def _same(doc, sig):
    if isinstance(sig, float) and isinstance(doc, (int, float)) and not isinstance(doc, bool):
        return math.isclose(sig, doc, rel_tol=1e-12) or (math.isinf(sig) and sig == doc)
    if isinstance(sig, (tuple, list)) and isinstance(doc, (tuple, list)):
        return len(sig) == len(doc) and all(_same(a, b) for a, b in zip(doc, sig))
    if isinstance(sig, np.ndarray):
        return np.array_equal(np.asarray(doc), sig)
    if isinstance(sig, bool) or isinstance(doc, bool):
        return doc is sig
    return doc == sig


def _entries(path, obj):
    """``(name, default text)`` of each documented default; an entry for several
    parameters (``alpha, beta : float, default=1.0, 2.0``) gives one each."""
    doc = ClassDoc(obj) if inspect.isclass(obj) else FunctionDoc(obj)
    for p in doc["Parameters"]:
        m = _DEFAULT.search(p.type)
        if m is None:
            continue
        names = [n.strip().lstrip("*") for n in p.name.split(",")]
        texts = [m.group(1)]
        if len(names) > 1:
            parts = [t.strip() for t in m.group(1).split(",")]
            texts = parts if len(parts) == len(names) else texts * len(names)
        yield from zip(names, texts * (len(names) // len(texts)))


@pytest.mark.parametrize("path, obj, target", CALLABLES, ids=[c[0] for c in CALLABLES])
def test_documented_defaults_are_the_signatures(path, obj, target):
    sig = inspect.signature(target)
    wrong = []
    for name, text in _entries(path, obj):
        if name not in sig.parameters:
            continue
        default = sig.parameters[name].default
        if default is inspect.Parameter.empty:
            wrong.append(f"{name}: documented default={text}, but it has no default")
            continue
        is_literal, value = _literal(text, vars(inspect.getmodule(obj)))
        if is_literal:
            if not _same(value, default):
                wrong.append(f"{name}: documented default={text!s}, signature {default!r}")
        elif default is not None and not (isinstance(default, str) and text.strip("'\"`") ==
                                          default):
            wrong.append(f"{name}: documented default={text!s} (words), signature "
                         f"{default!r} (words describe a None the function fills)")
    assert not wrong, f"{path}: " + "; ".join(wrong)


def test_the_check_finds_a_wrong_default():
    def f(a=1e-5, b=None):
        """One function.

        Parameters
        ----------
        a : float, default=1e-3
            Wrong.
        b : float, default=zeros
            Right: words for a None.
        """

    entries = dict(_entries("f", f))
    assert _literal("(inf, 1.0)") == (True, (math.inf, 1.0))
    assert _literal("ValueError") == (True, ValueError)
    assert _literal("[1, 0, ..., 0]")[0] is False
    assert entries == {"a": "1e-3", "b": "zeros"}
    assert not _same(_literal(entries["a"])[1], 1e-5)
    assert not _literal(entries["b"])[0]
