"""Shared plumbing of the built-in studies: their study files and overrides."""

from __future__ import annotations

import copy
from pathlib import Path

from . import _spec

__all__ = ["spec_path", "load_builtin", "run_builtin"]

SPECS = Path(__file__).with_name("specs")


def spec_path(name):
    """Path of the built-in study file ``specs/<name>.toml``."""
    path = SPECS / f"{name}.toml"
    if not path.exists():
        raise FileNotFoundError(f"No built-in study file {path.name!r} in {str(SPECS)!r}.")
    return path


def load_builtin(name, *, t_final=None, n_points=None, parameters=None, design=None,
                 loop_set=None):
    """The parsed spec of a built-in study, with some entries replaced.

    ``t_final`` and ``n_points`` replace the horizon and grid (short ones
    for tests and quick looks); ``parameters`` replaces the ``[parameters]``
    table, ``design`` updates ``[design]`` and ``loop_set`` updates
    ``[loop.set]``.
    """
    spec, source = _spec.load(spec_path(name))
    spec = copy.deepcopy(spec)
    if t_final is not None:
        spec["simulation"]["t_final"] = float(t_final)
    if n_points is not None:
        spec["simulation"]["n_points"] = int(n_points)
    if parameters is not None:
        spec["parameters"] = dict(parameters)
    if design is not None:
        spec["design"].update(design)
    if loop_set is not None:
        spec["loop"]["set"].update(loop_set)
    return _spec.parse(spec, source), source


def run_builtin(name, out=None, *, engine="joblib", workers=None, scheduler=None,
                progress=True, **overrides):
    """Run a built-in study file (see :func:`load_builtin` for ``overrides``)."""
    from .sweep import run_study

    spec, source = load_builtin(name, **overrides)
    study = _spec.build_study(spec, source)
    return run_study(study, out, engine=engine, workers=workers, scheduler=scheduler,
                     progress=progress)
