"""Designs of a parameter study: which runs to make, and what to make of them.

Each design lists its runs (a dict of parameter values by name, and a group
label) and analyses the table of results:

* :class:`OneAtATime` -- each parameter swept alone over given values, the
  others at the loop's values;
* :class:`Grid` -- the full factorial of given values;
* :class:`LocalSensitivity` -- normalised local sensitivities
  ``S = (dM/dp) p / M`` by central differences, with the solver tolerance
  set well below the step and a check that says when it is not, or when the
  difference is below the solver's noise;
* :class:`Morris`, :class:`Sobol`, :class:`FAST` -- global sensitivity with
  SALib: its sampler gives the runs, the study's engine evaluates them, and
  its analyser turns the table into indices (Morris ``mu*`` and ``sigma``;
  Sobol ``S1`` and ``ST``; eFAST ``S1`` and ``ST``; each with confidence
  intervals).
"""

from __future__ import annotations

import inspect
import itertools
import math
import numbers
from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ...declare import check_int, check_real, fail

if TYPE_CHECKING:
    import pandas as pd

    from ._loop import Loop

__all__ = ["Design", "OneAtATime", "Grid", "LocalSensitivity", "Morris", "Sobol",
           "FAST", "DESIGNS", "extreme_runs"]


def _is_number(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _extremes(values):
    """The smallest and largest of numeric ``values``, else each distinct one."""
    values = list(values)
    if values and all(_is_number(v) for v in values):
        return list(dict.fromkeys([min(values), max(values)]))
    return list(dict.fromkeys(values))


def extreme_runs(runs, names):
    """The runs that hold each parameter's smallest and largest value (or each
    distinct value of a non-numeric one): real runs, so no combination is
    probed that the study would not make."""
    picks = {}
    for n in names:
        having = [(i, r[n]) for i, r in enumerate(runs) if n in r]
        if all(_is_number(v) for _, v in having):
            picks[min(having, key=lambda p: p[1])[0]] = None
            picks[max(having, key=lambda p: p[1])[0]] = None
        else:
            first = {}
            for i, v in having:
                first.setdefault(repr(v), i)
            picks.update(dict.fromkeys(first.values()))
    return [runs[i] for i in picks]


def _check_values(design, values):
    if not isinstance(values, dict) or not values:
        raise ValueError(f"The 'values' parameter of {design} must be a non-empty dict "
                         f"of parameter name -> sequence of values. Got {values!r} instead.")
    out = {}
    for name, vals in values.items():
        if isinstance(vals, (str, bytes)) or not np.iterable(vals):
            raise ValueError(f"The values of {name!r} in {design} must be a non-empty "
                             f"sequence. Got {vals!r} instead.")
        vals = [v.item() if isinstance(v, np.generic) else v for v in vals]
        if not vals:
            raise ValueError(f"The values of {name!r} in {design} must be a non-empty "
                             "sequence. Got [] instead.")
        out[name] = vals
    return out


def _check_bounds(design, bounds):
    if not isinstance(bounds, dict) or not bounds:
        raise ValueError(f"The 'bounds' parameter of {design} must be a non-empty dict "
                         f"of parameter name -> (low, high). Got {bounds!r} instead.")
    out = {}
    for name, b in bounds.items():
        ok = (isinstance(b, (list, tuple)) and len(b) == 2
              and all(isinstance(v, numbers.Real) and not isinstance(v, bool)
                      and math.isfinite(v) for v in b) and b[0] < b[1])
        if not ok:
            raise ValueError(f"The bounds of {name!r} in {design} must be (low, high) "
                             f"with finite low < high. Got {b!r} instead.")
        out[name] = (float(b[0]), float(b[1]))
    return out


def _default(cls, name):
    """The default of keyword ``name`` of ``cls``'s constructor (one statement of it)."""
    return inspect.signature(cls.__init__).parameters[name].default


class Design:
    """Base class: a list of runs and the analysis of their table.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Design, Grid, Sobol
    >>> issubclass(Grid, Design), Grid.kind
    (True, 'grid')
    >>> Grid.size([2, 3]), Sobol.size([1, 1], n=8)
    (6, 32)
    """

    kind = "design"

    @classmethod
    def size(cls, counts: Sequence[Any], **options: Any) -> int:
        """The number of runs of a design of ``len(counts)`` parameters, the
        ``i``-th with ``counts[i]`` values (where the design takes values),
        with its ``options``; arithmetic only, so that a study too large
        for the machine is refused before its runs are listed."""
        raise NotImplementedError

    def count(self) -> int:
        """The number of runs, without listing them."""
        raise NotImplementedError

    def parameters(self) -> list[str]:
        """Names of the parameters the design varies."""
        raise NotImplementedError

    def columns(self) -> list[str]:
        """Names of the parameter columns of the table (those of every run's values)."""
        return self.parameters()

    def runs(self, loop: Loop) -> list[tuple[dict[str, Any], str]]:
        """``[(values, group), ...]`` in run order."""
        raise NotImplementedError

    def iter_runs(self, loop: Loop) -> Iterator[tuple[dict[str, Any], str]]:
        """The runs of :meth:`runs` one by one, without listing them all first."""
        return iter(self.runs(loop))

    def values_by_name(self, loop: Loop) -> dict[str, list[Any]]:
        """``{name: [distinct values]}``: what every parameter takes in the runs."""
        out: dict[str, dict[Any, None]] = {}
        for values, _ in self.iter_runs(loop):
            for n, v in values.items():
                out.setdefault(n, {})[v] = None
        return {n: list(vals) for n, vals in out.items()}

    def probe_runs(self, loop: Loop, max_builds: int = 64) -> list[dict[str, Any]]:
        """The runs whose loops are built before any run starts: every distinct
        one when there are at most ``max_builds``, else those at the ends of
        each parameter's values (the runs that hold them)."""
        runs = [dict(values) for values, _ in self.iter_runs(loop)]
        distinct = {tuple(sorted((k, repr(v)) for k, v in r.items())): r for r in runs}
        if len(distinct) <= max_builds:
            return list(distinct.values())
        return extreme_runs(runs, sorted({n for r in runs for n in r}))

    def solver_overrides(self, solver: dict[str, Any]) -> dict[str, Any]:
        """Changes to the solver options the design needs (none by default)."""
        return {}

    def analyse(self, table: pd.DataFrame, loop: Loop, outputs: Sequence[str],
                solver: dict[str, Any]) -> dict[str, Any]:
        """What the design concludes from ``table`` for each metric in ``outputs``."""
        return {}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (the ``[design]`` and ``[parameters]`` tables)."""
        raise NotImplementedError


class OneAtATime(Design):
    """Each parameter swept alone, the others at the loop's values.

    Parameters
    ----------
    values : dict of str to sequence
        Parameter name -> values to run.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop, OneAtATime
    >>> design = OneAtATime({"adaptation.Gamma": [5e-4, 5e-2], "lag.tau": [1e-3, 2e-3]})
    >>> design.count(), design.parameters()
    (4, ['adaptation.Gamma', 'lag.tau'])
    >>> design.runs(Loop.paper(1))[1]
    ({'adaptation.Gamma': 0.05}, 'adaptation.Gamma')
    """

    kind = "oat"

    def __init__(self, values: dict[str, Sequence[Any]]) -> None:
        self.values = _check_values("OneAtATime", values)

    @classmethod
    def size(cls, counts: Sequence[Any], **options: Any) -> int:
        return sum(int(c) for c in counts)

    def count(self) -> int:
        return self.size([len(v) for v in self.values.values()])

    def parameters(self) -> list[str]:
        return list(self.values)

    def runs(self, loop: Loop) -> list[tuple[dict[str, Any], str]]:
        return [({n: v}, n) for n, vals in self.values.items() for v in vals]

    def values_by_name(self, loop: Loop) -> dict[str, list[Any]]:
        return {n: list(dict.fromkeys(vals)) for n, vals in self.values.items()}

    def probe_runs(self, loop: Loop, max_builds: int = 64) -> list[dict[str, Any]]:
        if self.count() <= max_builds:
            return [values for values, _ in self.runs(loop)]
        return [{n: v} for n, vals in self.values.items() for v in _extremes(vals)]

    def to_dict(self) -> dict[str, Any]:
        return {"design": {"kind": self.kind}, "parameters": dict(self.values)}


class Grid(Design):
    """The full factorial of the given values (the last name varies fastest).

    Parameters
    ----------
    values : dict of str to sequence

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Grid, Loop
    >>> design = Grid({"adaptation.Gamma": [5e-4, 5e-2], "actuator1.chi1": [0.5, 1.0, 1.5]})
    >>> design.count()
    6
    >>> design.runs(Loop.paper(1))[1]
    ({'adaptation.Gamma': 0.0005, 'actuator1.chi1': 1.0}, 'grid')
    """

    kind = "grid"

    def __init__(self, values: dict[str, Sequence[Any]]) -> None:
        self.values = _check_values("Grid", values)

    @classmethod
    def size(cls, counts: Sequence[Any], **options: Any) -> int:
        return math.prod(int(c) for c in counts)

    def count(self) -> int:
        return self.size([len(v) for v in self.values.values()])

    def parameters(self) -> list[str]:
        return list(self.values)

    def runs(self, loop: Loop) -> list[tuple[dict[str, Any], str]]:
        return list(self.iter_runs(loop))

    def iter_runs(self, loop: Loop) -> Iterator[tuple[dict[str, Any], str]]:
        names = list(self.values)
        return ((dict(zip(names, combo)), "grid")
                for combo in itertools.product(*self.values.values()))

    def values_by_name(self, loop: Loop) -> dict[str, list[Any]]:
        return {n: list(dict.fromkeys(vals)) for n, vals in self.values.items()}

    def probe_runs(self, loop: Loop, max_builds: int = 64) -> list[dict[str, Any]]:
        if self.count() <= max_builds:
            return [values for values, _ in self.iter_runs(loop)]
        first = {n: vals[0] for n, vals in self.values.items()}
        probes = {}
        for n, vals in self.values.items():
            for v in _extremes(vals):  # a run of the grid: the others at their first value
                run = dict(first, **{n: v})
                probes[tuple((k, repr(x)) for k, x in run.items())] = run
        return list(probes.values())

    def to_dict(self) -> dict[str, Any]:
        return {"design": {"kind": self.kind}, "parameters": dict(self.values)}


class LocalSensitivity(Design):
    """Normalised local sensitivities by central differences.

    For each parameter ``p`` with value ``p0`` at the point, the runs
    ``p0 - dp`` and ``p0 + dp`` with ``dp = rel_step * |p0|`` (``rel_step``
    when ``p0 = 0``) give ``dM/dp = (M+ - M-) / (2 dp)`` and the normalised
    sensitivity ``S = dM/dp * p0 / M0``.

    The difference quotient is only as good as the solver is accurate:
    its error is about ``rtol / rel_step`` relative. The design therefore
    runs the solver with ``rtol = rel_step * 1e-4`` (and ``atol = rtol *
    1e-2``) unless told otherwise, and its analysis says
    ``tolerance_ok = False`` when ``rtol > rel_step * 1e-2``, and
    ``resolved = False`` when ``|M+ - M-|`` is below ``100 rtol (|M0| +
    atol)``, the noise the solver may leave in ``M``.

    Parameters
    ----------
    parameters : sequence of str
        Names to differentiate with respect to.
    rel_step : float, 0 < rel_step < 1, default=1e-2
    at : dict, optional
        The point (name -> value); the loop's own values by default.
    rtol, atol : float, optional
        Solver tolerances; ``rel_step * 1e-4`` and ``rtol * 1e-2`` by default.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import LocalSensitivity, Loop
    >>> design = LocalSensitivity(["adaptation.Gamma"])
    >>> [group for _, group in design.runs(Loop.paper(1))]
    ['base', 'adaptation.Gamma-', 'adaptation.Gamma+']
    """

    kind = "local"

    def __init__(self, parameters: Sequence[str], *, rel_step: float = 1e-2,
                 at: dict[str, Any] | None = None, rtol: float | None = None,
                 atol: float | None = None) -> None:
        if isinstance(parameters, str) or not np.iterable(parameters) or not list(parameters):
            raise ValueError("The 'parameters' parameter of LocalSensitivity must be a "
                             f"non-empty sequence of names. Got {parameters!r} instead.")
        self.names = list(parameters)
        if not all(isinstance(n, str) for n in self.names):
            fail("LocalSensitivity", "parameters", "a non-empty sequence of names (strings)",
                 parameters, TypeError)
        self.rel_step = check_real("LocalSensitivity", "rel_step", rel_step, low=0.0,
                                   high=1.0, closed="neither")
        if at is not None and not isinstance(at, dict):
            fail("LocalSensitivity", "at", "a dict of parameter name -> value, or None", at,
                 TypeError)
        self.at = dict(at or {})
        self.rtol, self.atol = (
            None if val is None else check_real("LocalSensitivity", key, val, low=0.0,
                                                closed="neither")
            for key, val in (("rtol", rtol), ("atol", atol)))

    @classmethod
    def size(cls, counts: Sequence[Any], **options: Any) -> int:
        return 1 + 2 * len(counts)

    def count(self) -> int:
        return self.size(self.names)

    def parameters(self) -> list[str]:
        return list(self.names)

    def columns(self) -> list[str]:
        return list({**self.at, **dict.fromkeys(self.names)})

    def _point(self, loop):
        point = {}
        for n in self.names:
            v = self.at.get(n, loop.nominal(n))
            if v is None or not isinstance(v, numbers.Real):
                raise ValueError(f"LocalSensitivity needs a numeric value of {n!r} at the "
                                 "point; the loop has none: give it in 'at'.")
            point[n] = float(v)
        return {**self.at, **point}

    def _step(self, p0):
        return self.rel_step * abs(p0) if p0 != 0 else self.rel_step

    def runs(self, loop: Loop) -> list[tuple[dict[str, Any], str]]:
        point = self._point(loop)
        out = [(dict(point), "base")]
        for n in self.names:
            dp = self._step(point[n])
            out.append(({**point, n: point[n] - dp}, f"{n}-"))
            out.append(({**point, n: point[n] + dp}, f"{n}+"))
        return out

    def solver_overrides(self, solver: dict[str, Any]) -> dict[str, Any]:
        rtol = self.rtol if self.rtol is not None else self.rel_step * 1e-4
        atol = self.atol if self.atol is not None else rtol * 1e-2
        return {"rtol": rtol, "atol": atol}

    def analyse(self, table: pd.DataFrame, loop: Loop, outputs: Sequence[str],
                solver: dict[str, Any]) -> dict[str, Any]:
        rtol, atol = solver["rtol"], solver["atol"]
        tolerance_ok = rtol <= self.rel_step * 1e-2
        point = self._point(loop)
        by_group = {g: rows for g, rows in table.groupby("group")}
        result = {}
        for metric in outputs:
            entry = {}
            base = by_group.get("base")
            m0 = float(base[metric].iloc[0]) if base is not None and metric in base else math.nan
            for n in self.names:
                dp = self._step(point[n])
                lo, hi = by_group.get(f"{n}-"), by_group.get(f"{n}+")
                if lo is None or hi is None or metric not in table:
                    entry[n] = {"derivative": math.nan, "normalised": math.nan,
                                "resolved": False, "tolerance_ok": tolerance_ok,
                                "note": "a run is missing"}
                    continue
                mm, mp = float(lo[metric].iloc[0]), float(hi[metric].iloc[0])
                deriv = (mp - mm) / (2 * dp)
                norm = deriv * point[n] / m0 if m0 != 0 and math.isfinite(m0) else math.nan
                noise = 100 * rtol * (abs(m0) + atol)
                resolved = bool(math.isfinite(deriv) and abs(mp - mm) >= noise)
                notes = []
                if not tolerance_ok:
                    notes.append(f"solver rtol = {rtol:g} is not well below the step "
                                 f"rel_step = {self.rel_step:g} (needs rtol <= "
                                 f"{self.rel_step * 1e-2:g}): the quotient may be noise")
                if not resolved:
                    notes.append(f"|M+ - M-| = {abs(mp - mm):.3g} is below the solver "
                                 f"noise floor {noise:.3g}: sensitivity not resolved "
                                 "(it may be zero)")
                entry[n] = {"derivative": deriv, "normalised": norm, "value": point[n],
                            "step": dp, "metric": m0, "resolved": resolved,
                            "tolerance_ok": tolerance_ok, "note": "; ".join(notes)}
            result[metric] = entry
        return result

    def to_dict(self) -> dict[str, Any]:
        d = {"kind": self.kind, "rel_step": self.rel_step}
        if self.rtol is not None:
            d["rtol"] = self.rtol
        if self.atol is not None:
            d["atol"] = self.atol
        return {"design": d,
                "parameters": {n: self.at.get(n, "loop") for n in self.names},
                **({"set": {k: v for k, v in self.at.items() if k not in self.names}}
                   if set(self.at) - set(self.names) else {})}


class _SALibDesign(Design):
    def __init__(self, bounds: dict[str, tuple[float, float]], *, seed: int = 0,
                 conf_level: float = 0.95, num_resamples: int = 100) -> None:
        caller = type(self).__name__
        self.bounds = _check_bounds(caller, bounds)
        self.seed = check_int(caller, "seed", seed, low=0)
        self.conf_level = check_real(caller, "conf_level", conf_level, low=0.0, high=1.0,
                                     closed="neither")
        self.num_resamples = check_int(caller, "num_resamples", num_resamples, low=1)

    _keys: tuple[str, ...] = ()  # the entries of SALib's analysis kept

    def parameters(self) -> list[str]:
        return list(self.bounds)

    def count(self) -> int:
        return self.size(list(self.bounds), **self._options())

    def _options(self) -> dict[str, Any]:
        """The design's own keywords (those :meth:`size` takes)."""
        raise NotImplementedError

    def _analyse(self, y: np.ndarray, table: pd.DataFrame) -> dict[str, Any]:
        """SALib's analysis of the metric values ``y`` (in run order)."""
        raise NotImplementedError

    @property
    def problem(self) -> dict[str, Any]:
        """The SALib problem dict."""
        return {"num_vars": len(self.bounds), "names": list(self.bounds),
                "bounds": [list(b) for b in self.bounds.values()]}

    def samples(self) -> np.ndarray:
        """The SALib sample matrix ``X`` (one row per run)."""
        raise NotImplementedError

    def _matrix(self):
        """:meth:`samples`, drawn once (they are a function of the seed)."""
        if getattr(self, "_drawn", None) is None:
            self._drawn = np.asarray(self.samples(), dtype=float)
        return self._drawn

    def runs(self, loop: Loop) -> list[tuple[dict[str, Any], str]]:
        return list(self.iter_runs(loop))

    def iter_runs(self, loop: Loop) -> Iterator[tuple[dict[str, Any], str]]:
        names = list(self.bounds)
        return ((dict(zip(names, map(float, row))), self.kind) for row in self._matrix())

    def values_by_name(self, loop: Loop) -> dict[str, list[Any]]:
        x = self._matrix()
        return {n: [float(v) for v in np.unique(x[:, j])] for j, n in enumerate(self.bounds)}

    def probe_runs(self, loop: Loop, max_builds: int = 64) -> list[dict[str, Any]]:
        x, names = self._matrix(), list(self.bounds)
        rows: Iterable[int]
        if len(x) <= max_builds:
            rows = range(len(x))
        else:
            rows = dict.fromkeys(int(k) for j in range(x.shape[1])
                                 for k in (np.argmin(x[:, j]), np.argmax(x[:, j])))
        return [dict(zip(names, map(float, x[k]))) for k in rows]

    def _y(self, table, metric):
        t = table.sort_values("run")
        if metric not in t:
            return None, f"metric {metric!r} is in no row"
        y = t[metric].to_numpy(dtype=float)
        bad = int(np.sum(~np.isfinite(y)))
        if bad:
            return None, (f"{bad} of {y.size} runs failed or gave a non-finite "
                          f"{metric!r}; {type(self).__name__} indices need every run")
        if self.kind != "morris" and np.ptp(y) == 0:
            return None, (f"{metric!r} is the same in every run (variance 0): "
                          f"{type(self).__name__} indices are undefined")
        return y, None

    def analyse(self, table: pd.DataFrame, loop: Loop, outputs: Sequence[str],
                solver: dict[str, Any]) -> dict[str, Any]:
        out = {}
        for metric in outputs:
            y, err = self._y(table, metric)
            if err:
                out[metric] = {"error": err}
                continue
            res = self._analyse(y, table)
            out[metric] = {k: np.asarray(v).tolist() for k, v in res.items()
                           if k in self._keys}
            out[metric]["names"] = list(self.bounds)
        return out

    def _base_dict(self):
        return {"seed": self.seed, "conf_level": self.conf_level,
                "num_resamples": self.num_resamples}

    def to_dict(self) -> dict[str, Any]:
        return {"design": {"kind": self.kind, **self._options(), **self._base_dict()},
                "parameters": {n: {"low": b[0], "high": b[1]} for n, b in self.bounds.items()}}


class Morris(_SALibDesign):
    """Morris elementary effects screening (SALib).

    Parameters
    ----------
    bounds : dict of str to (low, high)
    trajectories : int, >= 2, default=10
        Number of trajectories ``r``; the design makes ``r (k + 1)`` runs.
    levels : int, default=4
        Number of grid levels ``p``.
    seed : int, default=0
    conf_level, num_resamples
        Bootstrap confidence interval of ``mu*``.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Morris
    >>> design = Morris({"actuator1.chi1": (0.5, 1.5), "adaptation.Gamma": (1e-3, 1e-1)},
    ...                 trajectories=2)
    >>> design.count(), design.samples().shape
    (6, (6, 2))
    """

    kind = "morris"
    _keys = ("mu", "mu_star", "sigma", "mu_star_conf")

    @classmethod
    def size(cls, counts: Sequence[Any], *, trajectories: int | None = None,
             **options: Any) -> int:
        r = _default(cls, "trajectories") if trajectories is None else int(trajectories)
        return r * (len(counts) + 1)

    def __init__(self, bounds: dict[str, tuple[float, float]], *, trajectories: int = 10,
                 levels: int = 4, **kw: Any) -> None:
        super().__init__(bounds, **kw)
        self.trajectories = check_int("Morris", "trajectories", trajectories, low=2)
        self.levels = check_int("Morris", "levels", levels, low=2)
        if self.levels % 2:
            fail("Morris", "levels", "an even integer >= 2 (the grid of p levels is "
                 "unbiased only for p even)", levels)

    def samples(self) -> np.ndarray:
        from SALib.sample import morris
        return morris.sample(self.problem, self.trajectories, num_levels=self.levels,
                             seed=self.seed)

    def _analyse(self, y, table):
        from SALib.analyze import morris
        x = self._matrix()
        return morris.analyze(self.problem, x, y, num_resamples=self.num_resamples,
                              conf_level=self.conf_level, num_levels=self.levels,
                              seed=self.seed)

    def _options(self):
        return {"trajectories": self.trajectories, "levels": self.levels}


class Sobol(_SALibDesign):
    """Sobol first-order and total indices with Saltelli's sampling (SALib).

    Parameters
    ----------
    bounds : dict of str to (low, high)
    n : int, a power of 2, default=64
        Base sample size; the design makes ``n (k + 2)`` runs
        (``n (2k + 2)`` with ``second_order``).
    second_order : bool, default=False
    seed : int, default=0
    conf_level, num_resamples
        Bootstrap confidence intervals of ``S1`` and ``ST``.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Sobol
    >>> design = Sobol({"actuator1.chi1": (0.5, 1.5), "adaptation.Gamma": (1e-3, 1e-1)}, n=8)
    >>> design.count(), design.samples().shape
    (32, (32, 2))
    """

    kind = "sobol"
    _keys = ("S1", "S1_conf", "ST", "ST_conf", "S2", "S2_conf")

    @classmethod
    def size(cls, counts: Sequence[Any], *, n: int | None = None,
             second_order: bool | None = None, **options: Any) -> int:
        n = _default(cls, "n") if n is None else int(n)
        second = _default(cls, "second_order") if second_order is None else second_order
        k = len(counts)
        return n * (2 * k + 2 if second else k + 2)

    def __init__(self, bounds: dict[str, tuple[float, float]], *, n: int = 64,
                 second_order: bool = False, **kw: Any) -> None:
        super().__init__(bounds, **kw)
        n = check_int("Sobol", "n", n, low=2)
        if n & (n - 1):
            fail("Sobol", "n", "a power of 2 >= 2", n)
        self.n = n
        if not isinstance(second_order, (bool, np.bool_)):
            fail("Sobol", "second_order", "True or False", second_order, TypeError)
        self.second_order = bool(second_order)

    def samples(self) -> np.ndarray:
        from SALib.sample import sobol
        return sobol.sample(self.problem, self.n, calc_second_order=self.second_order,
                            seed=self.seed)

    def _analyse(self, y, table):
        from SALib.analyze import sobol
        return sobol.analyze(self.problem, y, calc_second_order=self.second_order,
                             num_resamples=self.num_resamples,
                             conf_level=self.conf_level, seed=self.seed)

    def _options(self):
        return {"n": self.n, "second_order": self.second_order}


class FAST(_SALibDesign):
    """Extended FAST first-order and total indices (SALib).

    Parameters
    ----------
    bounds : dict of str to (low, high)
    n : int, > 4 M^2, default=65
        Samples per parameter; the design makes ``n k`` runs.
    M : int, default=4
        Interference parameter (number of harmonics).
    seed : int, default=0

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import FAST
    >>> FAST({"actuator1.chi1": (0.5, 1.5), "adaptation.Gamma": (1e-3, 1e-1)}).count()
    130
    """

    kind = "fast"
    _keys = ("S1", "S1_conf", "ST", "ST_conf")

    @classmethod
    def size(cls, counts: Sequence[Any], *, n: int | None = None, **options: Any) -> int:
        return (_default(cls, "n") if n is None else int(n)) * len(counts)

    def __init__(self, bounds: dict[str, tuple[float, float]], *, n: int = 65, M: int = 4,
                 **kw: Any) -> None:
        super().__init__(bounds, **kw)
        self.M = check_int("FAST", "M", M, low=1)
        self.n = check_int("FAST", "n", n, low=1)
        if self.n <= 4 * self.M**2:
            fail("FAST", "n", f"an integer with n > 4 M^2 = {4 * self.M**2} (M = {self.M})",
                 n)

    def samples(self) -> np.ndarray:
        from SALib.sample import fast_sampler
        return fast_sampler.sample(self.problem, self.n, M=self.M, seed=self.seed)

    def _analyse(self, y, table):
        from SALib.analyze import fast
        return fast.analyze(self.problem, y, M=self.M, num_resamples=self.num_resamples,
                            conf_level=self.conf_level, seed=self.seed)

    def _options(self):
        return {"n": self.n, "M": self.M}


#: Design classes by the name used in a study file.
DESIGNS: dict[str, type[Design]] = {"oat": OneAtATime, "grid": Grid,
                                    "local": LocalSensitivity, "morris": Morris,
                                    "sobol": Sobol, "fast": FAST}
