"""What made a study's results: fingerprints of its specification and code, and versions.

Two processes that describe the same study must agree on its fingerprint,
so nothing here may depend on a memory address: a callable is named by its
module and qualified name, with a hash of its source (or, without source,
of its byte code) and of the values it closes over
(:func:`callable_id`). The fingerprint of a study (:func:`run_fingerprint`)
covers what decides the rows of its table -- the loop, the simulation, the
metrics with the code of the user's functions, the design and its
parameters -- and not its name, description or outputs, which only decide
what is analysed and shown. :func:`provenance` records the versions of the
libraries, the package and its git commit, read without taking git's locks
(a user committing in the same checkout meanwhile is never refused).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import inspect
import json
import os
import platform
import re
import subprocess
import sys
import types
from pathlib import Path

import numpy as np

__all__ = ["callable_id", "describe_value", "code_hash", "run_fingerprint",
           "spec_differences", "provenance", "git_commit", "ROW_KEYS"]

#: The tables of a specification that decide the rows of a study's table.
ROW_KEYS = ("loop", "simulation", "metrics", "design", "parameters")

_ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")
_LIBRARIES = (("numpy", "numpy"), ("scipy", "scipy"), ("control", "control"),
              ("SALib", "SALib"), ("numba", "numba"), ("sksundae", "scikit-sundae"),
              ("pyarrow", "pyarrow"), ("hysteresis_ftc", "hysteresis-ftc"))


def _sha(text):
    return hashlib.sha256(text.encode() if isinstance(text, str) else text).hexdigest()


def _code_text(code):
    """A text of a code object without addresses: its bytes, names and constants."""
    parts = [code.co_code.hex(), repr(code.co_names), repr(code.co_varnames)]
    for const in code.co_consts:
        parts.append(_code_text(const) if isinstance(const, types.CodeType) else repr(const))
    return "|".join(parts)


def code_hash(func):
    """The first 16 hex digits of the SHA-256 of ``func``'s source, or ``None``.

    The source where :mod:`inspect` finds it, else the byte code (a function
    typed at a prompt), so the same function gives the same hash in every
    process that defines it the same way.
    """
    func = inspect.unwrap(func) if callable(func) else func
    target = func.__func__ if isinstance(func, types.MethodType) else func
    try:
        text = inspect.getsource(target)
    except (OSError, TypeError):
        code = getattr(target, "__code__", None)
        if code is None:
            return None
        text = _code_text(code)
    return _sha(text)[:16]


def _closure_text(func):
    """The values a function closes over and its defaults, described stably."""
    func = func.__func__ if isinstance(func, types.MethodType) else func
    cells = getattr(func, "__closure__", None) or ()
    values = []
    for cell in cells:
        try:
            values.append(describe_value(cell.cell_contents))
        except ValueError:  # an empty cell
            values.append(None)
    defaults = getattr(func, "__defaults__", None) or ()
    kwdefaults = getattr(func, "__kwdefaults__", None) or {}
    if not (values or defaults or kwdefaults):
        return ""
    return json.dumps([values, [describe_value(v) for v in defaults],
                       {k: describe_value(v) for k, v in sorted(kwdefaults.items())}],
                      sort_keys=True, default=str)


def callable_id(func):
    """A name of ``func`` that is the same in every process that defines it alike.

    ``"module:qualname@hash"``: the module and qualified name, and a hash of
    the source (see :func:`code_hash`) together with the values the function
    closes over and its defaults, so that two closures of one factory with
    different captured values differ. A ``functools.partial`` is described
    by its function and arguments; an object with ``__call__`` by its class
    and its attributes. Never a memory address.
    """
    if isinstance(func, functools.partial):
        args = [describe_value(a) for a in func.args]
        kws = {k: describe_value(v) for k, v in sorted(func.keywords.items())}
        return f"functools.partial({callable_id(func.func)}, {args!r}, {kws!r})"
    if isinstance(func, (types.FunctionType, types.MethodType, types.BuiltinFunctionType,
                         types.BuiltinMethodType)) or inspect.isclass(func):
        mod = getattr(func, "__module__", None) or "?"
        qual = getattr(func, "__qualname__", None) or getattr(func, "__name__", "?")
        digest = code_hash(func)
        extra = _closure_text(func)
        if isinstance(func, types.MethodType) and not inspect.isclass(func.__self__):
            extra += "|self=" + describe_value(func.__self__)
        if extra:
            digest = _sha(f"{digest}|{extra}")[:16]
        return f"{mod}:{qual}" + (f"@{digest}" if digest else "")
    cls = type(func)
    state = getattr(func, "__dict__", None)
    attrs = "" if not state else "|" + json.dumps(
        {k: describe_value(v) for k, v in sorted(state.items())}, sort_keys=True)
    digest = _sha(f"{code_hash(cls)}{attrs}")[:16]
    return f"{cls.__module__}:{cls.__qualname__}()@{digest}"


def describe_value(value, _depth=0):
    """A JSON-ready, address-free description of ``value`` for a specification.

    Numbers, strings, ``None``, lists, tuples, dicts and numpy arrays as
    themselves; callables by :func:`callable_id`; anything else by its
    ``repr``, unless that holds a memory address, then by its class and
    attributes.
    """
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if _depth > 8:  # a structure that refers to itself
        return f"{type(value).__module__}:{type(value).__qualname__}"
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return describe_value(value.tolist(), _depth + 1)
    if isinstance(value, (list, tuple)):
        return [describe_value(v, _depth + 1) for v in value]
    if isinstance(value, dict):
        return {str(k): describe_value(v, _depth + 1) for k, v in value.items()}
    text = repr(value)
    if not _ADDRESS.search(text):
        return text
    if callable(value):
        return callable_id(value)
    state = getattr(value, "__dict__", None) or {}
    body = json.dumps({k: describe_value(v, _depth + 1) for k, v in sorted(state.items())},
                      sort_keys=True)
    return f"{type(value).__module__}:{type(value).__qualname__}({body})"


def _canonical(obj):
    return json.dumps(describe_value(obj), sort_keys=True, separators=(",", ":"))


def run_fingerprint(spec, *, solver=None, functions=(), model=None):
    """The fingerprint of the rows a specification makes: 16 hex digits.

    Parameters
    ----------
    spec : dict
        The specification (a study file's tables); only :data:`ROW_KEYS`
        count.
    solver : dict, optional
        The solver options every run uses (the design's changes applied).
    functions : sequence of callables
        The user's metric functions and loop factory, whose code counts too:
        a function changed between two sessions changes the fingerprint.
    model : StrictFeedbackModel, optional
        The loop's model, counted by its
        :meth:`~hysteresis_ftc.StrictFeedbackModel.structure_key`, the key
        its design and its generated code are cached by.
    """
    body = {k: spec.get(k) for k in ROW_KEYS}
    if model is not None:
        body["model"] = model.structure_key()
    body["solver"] = solver
    body["code"] = sorted(callable_id(f) for f in functions)
    return _sha(_canonical(body))[:16]


def _short(value, width=60):
    text = repr(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def spec_differences(old, new, *, limit=4):
    """The keys where two specifications differ, as ``"key: old -> new"`` strings."""
    out = []

    def walk(a, b, key):
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b), key=str):
                walk(a.get(k), b.get(k), f"{key}.{k}" if key else str(k))
        elif _canonical(a) != _canonical(b):
            out.append(f"{key}: {_short(a)} -> {_short(b)}")

    walk({k: old.get(k) for k in ROW_KEYS}, {k: new.get(k) for k in ROW_KEYS}, "")
    shown = out[:limit] + ([f"and {len(out) - limit} more"] if len(out) > limit else [])
    return shown


def _git(root, *args, timeout=5):
    """Run a read-only ``git`` command in ``root`` without taking git's locks.

    ``git status`` refreshes the index, and to write it back takes
    ``.git/index.lock``: a user's own ``git commit`` in the same checkout at
    that moment would fail. ``--no-optional-locks`` (and
    ``GIT_OPTIONAL_LOCKS=0``, for a git older than the option) keeps it from
    writing anything; no other command here writes.
    """
    env = dict(os.environ, GIT_OPTIONAL_LOCKS="0")
    return subprocess.run(["git", "--no-optional-locks", "-C", str(root), *args],
                          capture_output=True, text=True, timeout=timeout, env=env)


def git_commit(package=None):
    """``(commit, dirty)`` of the checkout ``package`` (a folder; this package's
    by default) runs from, or ``(None, None)`` outside a git checkout.

    Only read-only commands, without git's optional locks (:func:`_git`).
    """
    package = Path(__file__).resolve().parents[2] if package is None else Path(package)
    root = package.parent
    try:
        top = _git(root, "rev-parse", "--show-toplevel")
        if top.returncode or Path(top.stdout.strip()).resolve() != root.resolve():
            return None, None
        head = _git(root, "rev-parse", "HEAD")
        status = _git(root, "status", "--porcelain", "--untracked-files=no", "--",
                      package.name, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None, None
    if head.returncode:
        return None, None
    return head.stdout.strip(), bool(status.stdout.strip()) if not status.returncode else None


@functools.lru_cache(maxsize=1)
def provenance():
    """The versions of Python and the libraries, and the package's git commit.

    Returns
    -------
    dict
        ``python``, ``platform``, the versions of numpy, scipy, control
        (python-control), SALib, numba, sksundae (scikit-sundae, CVODE),
        pyarrow and hysteresis_ftc (``None`` when not installed), ``git_commit``
        and ``git_dirty`` (changes to the package's files not committed) when
        the package runs from a git checkout, ``None`` otherwise.
    """
    out = {"python": platform.python_version(), "platform": sys.platform}
    for key, dist in _LIBRARIES:
        try:
            out[key] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[key] = None
    out["git_commit"], out["git_dirty"] = git_commit()
    return out
