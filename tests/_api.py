"""The package's public modules, for the checks of its reference and docstrings."""

from __future__ import annotations

import pkgutil

import hysteresis_ftc


def public_modules() -> list[str]:
    """``hysteresis_ftc`` and every module under it with no private part in its name."""
    names = ["hysteresis_ftc"]
    for info in pkgutil.walk_packages(hysteresis_ftc.__path__, "hysteresis_ftc."):
        if not any(part.startswith("_") for part in info.name.split(".")[1:]):
            names.append(info.name)
    return names
