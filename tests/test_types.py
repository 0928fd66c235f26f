"""The package's type annotations, checked by mypy (configured in pyproject.toml).

The annotations of every public function and class are part of its
contract; mypy checks that they agree with the code and with each other.
The check is shown to fail on a module that contradicts its annotations, so
that a clean result is not a checker that reads nothing. Every public
function and class is annotated (parameters and return); that check, too,
is shown to fail.
"""

import importlib
import inspect
import pkgutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def mypy(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "mypy", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


@pytest.mark.slow
def test_the_package_type_checks():
    proc = mypy("--no-error-summary", "--config-file", str(ROOT / "pyproject.toml"))
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_type_check_can_fail(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text(textwrap.dedent("""
        def half(x: float) -> float:
            return x / 2

        half("one")
    """))
    proc = mypy("--no-error-summary", "--ignore-missing-imports", str(bad), cwd=tmp_path)
    assert proc.returncode == 1
    assert 'Argument 1 to "half" has incompatible type "str"' in proc.stdout


# --------------------------------------------------------------------------
# Every public function and class is annotated
# --------------------------------------------------------------------------

def public_modules(package):
    """``package`` and every module under it whose dotted path has no private part."""
    root = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(root.__path__, package + "."):
        if not any(part.startswith("_") for part in info.name.split(".")[1:]):
            names.append(info.name)
    return [importlib.import_module(name) for name in names]


def public_callables(obj, name):
    """``[(label, function)]`` of a public object: a function, or a class's
    ``__init__`` and its public methods, class and static methods and properties."""
    if inspect.isfunction(obj):
        return [(name, obj)]
    if not inspect.isclass(obj):
        return []
    found = []
    for attr, member in vars(obj).items():
        if attr.startswith("_") and attr != "__init__":
            continue
        if isinstance(member, (classmethod, staticmethod)):
            member = member.__func__
        elif isinstance(member, property):
            member = member.fget
        if inspect.isfunction(member):
            found.append((f"{name}.{attr}", member))
    return found


def unannotated(label, function):
    """The parameters of ``function`` without an annotation, and ``"return"``
    if its return is not annotated (not asked of ``__init__``); ``self``,
    ``cls``, ``*args`` and ``**kwargs`` are not asked either. A factory
    wrapped by a decorator is read through :func:`inspect.unwrap`."""
    sig = inspect.signature(inspect.unwrap(function))
    empty = inspect.Parameter.empty
    bare = [p.name for p in sig.parameters.values()
            if p.name not in ("self", "cls") and p.annotation is empty
            and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    if sig.return_annotation is empty and label.split(".")[-1] != "__init__":
        bare.append("return")
    return bare


def missing_annotations(package="hysteresis_ftc"):
    """``{module: ["function (parameters)", ...]}``: what lacks an annotation among
    the names in the ``__all__`` of the public modules of ``package``, by the
    module that defines them (each object once, however many modules export it)."""
    missing = {}
    seen = set()
    for module in public_modules(package):
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            for label, function in public_callables(obj, name):
                bare = unannotated(label, function)
                if bare:
                    missing.setdefault(obj.__module__, []).append(
                        f"{label} ({', '.join(bare)})")
    return missing


def annotation_problems(missing):
    """What fails the check: each module with a missing annotation, naming
    the functions."""
    return [f"{module}: not annotated: {'; '.join(labels)}"
            for module, labels in sorted(missing.items())]


def test_every_public_function_is_annotated():
    problems = annotation_problems(missing_annotations())
    assert not problems, "\n".join(problems)


def test_the_annotation_check_names_what_is_missing():
    missing = {"pkg.other": ["g (return)"], "pkg.late": ["f (x, return)", "h (y)"]}
    assert annotation_problems(missing) == [
        "pkg.late: not annotated: f (x, return); h (y)",
        "pkg.other: not annotated: g (return)"]
    assert annotation_problems({}) == []


def test_the_annotation_check_finds_an_unannotated_function(tmp_path, monkeypatch):
    pkg = tmp_path / "annotated_probe"
    (pkg / "_hidden").mkdir(parents=True)
    (pkg / "__init__.py").write_text(textwrap.dedent("""
        from .tools import Thing, good, bare
        __all__ = ["good", "bare", "Thing", "LIMIT"]
        LIMIT = 3
    """))
    (pkg / "tools.py").write_text(textwrap.dedent("""
        from __future__ import annotations

        from ._hidden.impl import wrapped

        __all__ = ["good", "bare", "Thing", "wrapped"]

        def good(x: float, *args, **kwargs) -> float:
            return x

        def bare(x, y: int = 1):
            return x

        class Thing:
            def __init__(self, n: int):
                self.n = n

            def fine(self) -> int:
                return self.n

            def loose(self, k):
                return k

            @property
            def size(self):
                return self.n

            @classmethod
            def make(cls) -> Thing:
                return cls(1)

            def _private(self, z):
                return z
    """))
    (pkg / "_hidden" / "__init__.py").write_text("")
    (pkg / "_hidden" / "impl.py").write_text(textwrap.dedent("""
        import functools

        def _decorate(fn):
            @functools.wraps(fn)
            def wrapper(*args, **kwargs):
                return fn(*args, **kwargs)
            return wrapper

        @_decorate
        def wrapped(*, name="x") -> str:
            return name

        __all__ = ["wrapped"]
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        missing = missing_annotations("annotated_probe")
    finally:
        for name in [m for m in sys.modules if m.split(".")[0] == "annotated_probe"]:
            del sys.modules[name]
    assert missing == {
        "annotated_probe.tools": ["bare (x, return)", "Thing.loose (k, return)",
                                  "Thing.size (return)"],
        # the decorator's (*args, **kwargs) would hide it without inspect.unwrap
        "annotated_probe._hidden.impl": ["wrapped (name)"],
    }
    problems = annotation_problems(missing)
    assert problems == ["annotated_probe._hidden.impl: not annotated: wrapped (name)",
                        "annotated_probe.tools: not annotated: bare (x, return); "
                        "Thing.loose (k, return); Thing.size (return)"]
