"""The API reference's page of the blocks found in their folders.

The actuator models and controllers are one module each in
``hysteresis_ftc/blocks/actuators`` and ``hysteresis_ftc/blocks/controllers``
(see :mod:`hysteresis_ftc.blocks.actuators`); ``conf.py`` writes their
entries into the page ``api/models.rst`` at every build from the package's
registries, so a new model's module is in the reference without an edit here.
Each factory is documented under the name users call it by,
``hysteresis_ftc.blocks.<factory>``; a module's other public names under the
module.
"""

from __future__ import annotations

import importlib
from pathlib import Path

#: The generated file, in the toctree of ``api/blocks.rst``.
TARGET = Path(__file__).with_name("api") / "models.rst"


def _table(module: str, names: list[str]) -> list[str]:
    if not names:
        return []
    return [f".. currentmodule:: {module}", "", ".. autosummary::", "   :toctree: generated",
            "   :nosignatures:", "", *(f"   {name}" for name in names), ""]


def found_blocks_rst() -> str:
    """The reStructuredText of the page of the found models, controllers and failures."""
    from hysteresis_ftc import blocks, failures

    out = [".. This page is written by docs/api_found.py at every build: do not edit.", "",
           "Actuator models, controllers and failure patterns",
           "=================================================", "",
           "One module each, found in their folders: a new module there is a new",
           "entry of this page. Each factory is a name of :mod:`hysteresis_ftc.blocks`",
           "and each failure class one of :mod:`hysteresis_ftc.failures`.", ""]
    failure_modules = sorted({cls.__module__.rsplit(".", 1)[1]
                              for cls in failures.KINDS.values()})
    # what users write (blocks.bouc_wen_actuator, failures.Stuck) is the name
    # documented; a module's other names are documented under the module
    sections = (
        ("Actuator models", "hysteresis_ftc.blocks.actuators", list(blocks.ACTUATOR_MODELS),
         ["MODELS", "EXAMPLES"], "hysteresis_ftc.blocks"),
        ("Controllers", "hysteresis_ftc.blocks.controllers", list(blocks.CONTROLLERS),
         ["CONTROLLERS", "EXAMPLES"], "hysteresis_ftc.blocks"),
        # the package hysteresis_ftc.failures itself is on the reference's main page
        ("Failure patterns", "hysteresis_ftc.failures", failure_modules, None,
         "hysteresis_ftc.failures"))
    for title, package, names, own, namespace in sections:
        out += [f".. _api-{package.replace('.', '-')}-found:", "", title, "-" * len(title),
                ""]
        if own is not None:
            out += [f".. automodule:: {package}", "   :no-members:", ""]
            out += _table(package, own)
        space = importlib.import_module(namespace)
        for name in names:
            module = importlib.import_module(f"{package}.{name}")
            out += [f".. _api-{module.__name__.replace('.', '-')}:", "",
                    f":mod:`{module.__name__}` -- "
                    + (module.__doc__ or "").strip().splitlines()[0], "",
                    f".. automodule:: {module.__name__}", "   :no-members:", ""]
            main = [n for n in module.__all__ if getattr(space, n, None) is
                    getattr(module, n)]
            rest = [n for n in module.__all__ if n not in main]
            if main:
                out += _table(namespace, main)
            if rest:
                out += _table(module.__name__, rest)
    return "\n".join(out)


def write() -> None:
    """Write :data:`TARGET` when its text changes."""
    text = found_blocks_rst()
    if not TARGET.exists() or TARGET.read_text() != text:
        TARGET.write_text(text)
