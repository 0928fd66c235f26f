"""The built-in study files: their names, their lines, and overrides.

The names and paths need nothing but the files (the command line reads them
before it imports the study machinery); loading and running import it.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Mapping
    from os import PathLike

    from ..sweep import StudyResult

__all__ = ["names", "describe", "spec_path", "load_builtin", "run_builtin"]

SPECS = Path(__file__).with_name("specs")


def names() -> list[str]:
    """The names of the built-in studies, sorted.

    Examples
    --------
    >>> from hysteresis_ftc.studies import builtin
    >>> builtin.names()[:3]
    ['actuator_lag', 'adaptation_gain', 'case3_robustness']
    """
    return sorted(p.stem for p in SPECS.glob("*.toml"))


def describe() -> dict[str, str]:
    """``{name: description}`` of every built-in study, from its file.

    Examples
    --------
    >>> from hysteresis_ftc.studies import builtin
    >>> builtin.describe()["adaptation_gain"][:45]
    'Case 1: tracking-error floor against the adap'
    """
    import tomllib

    return {name: tomllib.loads(spec_path(name).read_text())["study"]["description"]
            for name in names()}


def spec_path(name: str) -> Path:
    """Path of the built-in study file ``specs/<name>.toml``.

    Examples
    --------
    >>> from hysteresis_ftc.studies import builtin
    >>> builtin.spec_path("adaptation_gain").name
    'adaptation_gain.toml'
    """
    path = SPECS / f"{name}.toml" if isinstance(name, str) else None
    if path is None or "/" in name or not path.exists():
        raise FileNotFoundError(
            f"{name!r} is not a built-in study; the built-in studies are "
            f"{', '.join(names())}.")
    return path


def load_builtin(name: str, *, t_final: float | None = None, n_points: int | None = None,
                 parameters: Mapping[str, Any] | None = None,
                 design: Mapping[str, Any] | None = None,
                 loop_set: Mapping[str, Any] | None = None) -> tuple[dict[str, Any], str]:
    """The parsed spec of a built-in study, with some entries replaced.

    ``t_final`` and ``n_points`` replace the horizon and grid (short ones
    for tests and quick looks); ``parameters`` replaces the ``[parameters]``
    table, ``design`` updates ``[design]`` and ``loop_set`` updates
    ``[loop.set]``.

    Examples
    --------
    >>> from hysteresis_ftc.studies import builtin
    >>> spec, source = builtin.load_builtin("adaptation_gain", t_final=0.05, n_points=11)
    >>> spec["study"]["design"], spec["simulation"]["t_final"], spec["simulation"]["n_points"]
    ('oat', 0.05, 11)
    >>> len(spec["parameters"]["adaptation.Gamma"]), source.endswith("adaptation_gain.toml")
    (11, True)
    """
    from ..sweep import load_spec, parse_spec

    spec, source = load_spec(spec_path(name))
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
    return parse_spec(spec, source), source


def run_builtin(name: str, out: str | PathLike[str] | None = None, *,
                engine: str | Any = "joblib", workers: int | None = None,
                scheduler: str | Any | None = None, progress: bool = True,
                **overrides: Any) -> StudyResult:
    """Run a built-in study file (see :func:`load_builtin` for ``overrides``).

    Examples
    --------
    >>> from hysteresis_ftc.studies import builtin
    >>> result = builtin.run_builtin("adaptation_gain", engine="serial", progress=False,
    ...                              t_final=0.05, n_points=11,
    ...                              parameters={"adaptation.Gamma": [5e-4, 5e-2]})
    >>> result.name, list(result.table["status"])
    ('adaptation_gain', ['ok', 'ok'])
    """
    from ..sweep import load_study, run_study

    spec, source = load_builtin(name, **overrides)
    study = load_study(spec, source=source)
    return run_study(study, out, engine=engine, workers=workers, scheduler=scheduler,
                     progress=progress)
