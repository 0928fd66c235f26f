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
    """The reStructuredText of the page of the found models and controllers."""
    from hysteresis_ftc import blocks

    out = [".. This page is written by docs/api_found.py at every build: do not edit.", "",
           "Actuator models and controllers", "===============================", "",
           "One module each, found in their folders: a new module there is a new",
           "entry of this page. Each factory is a name of :mod:`hysteresis_ftc.blocks`.",
           ""]
    for title, registry, package in (
            ("Actuator models", blocks.ACTUATOR_MODELS, "hysteresis_ftc.blocks.actuators"),
            ("Controllers", blocks.CONTROLLERS, "hysteresis_ftc.blocks.controllers")):
        out += [f".. _api-{package.replace('.', '-')}:", "", title, "-" * len(title), "",
                f".. automodule:: {package}", "   :no-members:", ""]
        out += _table(package, ["MODELS" if "actuators" in package else "CONTROLLERS"])
        for name in registry:
            module = importlib.import_module(f"{package}.{name}")
            heading = f"``{name}``"
            out += [heading, "^" * len(heading), "",
                    f".. automodule:: {module.__name__}", "   :no-members:", ""]
            factories = [item for item in module.__all__ if item in blocks.__all__]
            out += _table("hysteresis_ftc.blocks", factories)
            out += _table(module.__name__,
                          [item for item in module.__all__ if item not in factories])
    return "\n".join(out)


def write() -> None:
    """Write :data:`TARGET` when its text changes."""
    text = found_blocks_rst()
    if not TARGET.exists() or TARGET.read_text() != text:
        TARGET.write_text(text)
