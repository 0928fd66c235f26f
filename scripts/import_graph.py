#!/usr/bin/env python3
"""The package's import graph: its cycles, upward arrows and private crossings.

Reads every module of ``hysteresis_ftc`` with :mod:`ast` (nothing is
imported or run) and counts, for the imports a module makes (at the top or
inside a function, and the names a lazy ``__init__`` loads; not those under
``if TYPE_CHECKING:``, which are never run):

* **cycles**: strongly connected groups of modules that import each other,
  directly or through others;
* **upward arrows**: imports of a module in a higher layer (the layers are
  :data:`LAYERS`, bottom first: declaration, design, blocks, compilation,
  simulation, systems, sensing, studies, command line);
* **private crossings**: imports of a private module (a name that starts
  with ``_``) from outside the package that holds it, for example
  ``hysteresis_ftc.declare._law`` imported by ``hysteresis_ftc.blocks``, or
  of a private module at the package's root from one of its subpackages;
* **private modules at the root**: the root is to hold only public ones.

The package's root ``__init__`` is its facade (every public name, loaded
lazily) and is left out of the arrows.

Usage::

    python scripts/import_graph.py            # counts, then each finding
    python scripts/import_graph.py --quiet    # counts only
    python scripts/import_graph.py --check    # exit 1 unless all are zero

``--root`` reads another checkout (``--root ../old``).
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

PACKAGE = "hysteresis_ftc"

#: The layers, bottom first, each a list of module prefixes (the longest
#: prefix that matches a module decides its layer). Old module names are
#: listed beside the new ones, so that the script counts any checkout.
LAYERS = [
    ("foundation", ["errors", "cache"]),
    ("declaration", ["declare", "_validation", "_params", "_law", "_meta", "_kernel"]),
    ("design", ["design", "_model", "_design", "gains", "failures", "iss"]),
    ("blocks", ["blocks"]),
    ("compilation", ["codegen", "_codegen", "_compile", "_clock"]),
    ("simulation", ["simulation", "_simulate", "_initial_state", "_memory", "_cvode",
                    "_fixed_step", "_solver_names"]),
    ("systems", ["systems"]),
    ("sensing", ["sensing"]),
    ("studies", ["studies", "_files", "_workers"]),
    ("command line", ["cli", "_cli"]),
    ("external", ["fmi"]),
]


def modules(root):
    """``{module name: path}`` of every module of the package under ``root``."""
    base = Path(root) / PACKAGE
    out = {}
    for path in sorted(base.rglob("*.py")):
        rel = path.relative_to(root).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(module, is_package, level, target):
    """The absolute name of a relative import ``from <level dots><target>``."""
    parts = module.split(".")
    if not is_package:
        parts = parts[:-1]
    if level > 1:
        parts = parts[:len(parts) - (level - 1)]
    return ".".join(parts + ([target] if target else []))


def imports(name, path, known):
    """The package modules that module ``name`` imports."""
    tree = ast.parse(path.read_text(), str(path))
    is_package = path.name == "__init__.py"
    found = set()
    typing_only = {id(n) for block in ast.walk(tree) if _is_type_checking(block)
                   for stmt in block.body for n in ast.walk(stmt)}
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith(PACKAGE):
                    found.add(_longest_known(alias.name, known))
        elif isinstance(node, ast.ImportFrom):
            base = (_resolve(name, is_package, node.level, node.module or "")
                    if node.level else (node.module or ""))
            if not base.startswith(PACKAGE):
                continue
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                found.add(sub if sub in known else _longest_known(base, known))
    found |= _lazy_names(name, is_package, tree, known)
    found.discard(None)
    found.discard(name)
    return found


def _is_type_checking(node):
    """``if TYPE_CHECKING:`` (imports for annotations only, never run)."""
    return (isinstance(node, ast.If) and (
        (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING")
        or (isinstance(node.test, ast.Attribute) and node.test.attr == "TYPE_CHECKING")))


def _lazy_names(name, is_package, tree, known):
    """Modules a lazy ``__init__`` loads by name: the string values (``".x"`` or
    ``(".x", "attr")``) of a module-level dict ``_NAMES``, and the names of a
    tuple ``_LAZY`` (submodules)."""
    found = set()
    for node in tree.body:
        if not (isinstance(node, ast.Assign) and len(node.targets) == 1
                and isinstance(node.targets[0], ast.Name)):
            continue
        target, value = node.targets[0].id, node.value
        refs = []
        if target == "_NAMES" and isinstance(value, ast.Dict):
            for v in value.values:
                if isinstance(v, ast.Tuple) and v.elts:
                    v = v.elts[0]
                if isinstance(v, ast.Constant) and isinstance(v.value, str):
                    refs.append(v.value)
        elif target == "_LAZY" and isinstance(value, ast.Tuple):
            refs = ["." + e.value for e in value.elts
                    if isinstance(e, ast.Constant) and isinstance(e.value, str)]
        for ref in refs:
            level = len(ref) - len(ref.lstrip("."))
            absolute = (_resolve(name, is_package, level, ref.lstrip("."))
                        if level else ref)
            found.add(_longest_known(absolute, known))
    return found


def _longest_known(name, known):
    parts = name.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in known:
            return candidate
        parts.pop()
    return None


def layer(name):
    """``(index, layer name)`` of a module, by its longest matching prefix."""
    rest = name.split(".")[1:]
    best = None
    for k, (label, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            pp = prefix.split(".")
            if rest[:len(pp)] == pp and (best is None or len(pp) > best[0]):
                best = (len(pp), k, label)
    return (None, None) if best is None else (best[1], best[2])


def cycles(graph):
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10_000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _is_private(name):
    return any(p.startswith("_") and not p.startswith("__") for p in name.split(".")[1:])


def _owner(name):
    """The package that holds module ``name`` (a private module is private to it)."""
    parts = name.split(".")
    for k, p in enumerate(parts):
        if k and p.startswith("_") and not p.startswith("__"):
            return ".".join(parts[:k])
    return ".".join(parts[:-1])


def analyse(root):
    known = modules(root)
    graph = {}
    for name, path in known.items():
        if name == PACKAGE:  # the facade
            continue
        graph[name] = {m for m in imports(name, path, known) if m != PACKAGE}
    upward, private = [], []
    for a, targets in sorted(graph.items()):
        la, _ = layer(a)
        for b in sorted(targets):
            lb, _ = layer(b)
            if la is not None and lb is not None and lb > la:
                upward.append((a, b))
            if _is_private(b):
                owner = _owner(b)
                inside = a == owner or a.startswith(owner + ".")
                # a private module at the root is shared by every package: an
                # import of it from a subpackage crosses packages too
                from_sub = owner == PACKAGE and a.count(".") > 1
                if not inside or from_sub:
                    private.append((a, b))
    return dict(modules=len(graph), arrows=sum(len(t) for t in graph.values()),
                cycles=cycles(graph), upward=upward, private=private,
                root_private=sorted(n for n in known if n.count(".") == 1
                                    and n.split(".")[1].startswith("_")))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", default=str(Path(__file__).resolve().parents[1]))
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args(argv)
    r = analyse(args.root)
    print(f"{r['modules']} modules, {r['arrows']} import arrows; "
          f"{len(r['cycles'])} cycles, {len(r['upward'])} upward arrows, "
          f"{len(r['private'])} private crossings, "
          f"{len(r['root_private'])} private modules at the root")
    if not args.quiet:
        for comp in r["cycles"]:
            print("cycle among: " + ", ".join(comp))
        for a, b in r["upward"]:
            print(f"upward: {a} -> {b} ({layer(a)[1]} imports {layer(b)[1]})")
        for a, b in r["private"]:
            print(f"private: {a} -> {b}")
        for n in r["root_private"]:
            print(f"root: {n}")
    bad = r["cycles"] or r["upward"] or r["private"] or r["root_private"]
    return 1 if args.check and bad else 0


if __name__ == "__main__":
    sys.exit(main())
