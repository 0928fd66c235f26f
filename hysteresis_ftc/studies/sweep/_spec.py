"""Study files: the TOML format of ``hysteresis-ftc sweep STUDY.toml``.

The format is documented, with every table and key, on the docs' Study
files page (``docs/user_guide/study_files.rst``). :func:`load` reads a file
and :func:`parse` validates it: a file with an unknown table or key, a
value of the wrong type or outside its domain is rejected with a
:class:`~hysteresis_ftc.studies.sweep.SpecError` that names the offending key.
"""

from __future__ import annotations

import math
import numbers
import tomllib
from pathlib import Path

import numpy as np

from ...simulation import DRIVERS as _DRIVERS, METHODS as _METHODS, method_conflict

__all__ = ["SpecError", "Checker", "load", "parse", "qualified_key", "name_problem"]

_GAINS = ("bounded", "literal", "polynomial", "constant")
_TABLES = ("study", "loop", "simulation", "metrics", "design", "parameters", "engine")
_DESIGN_KEYS = {
    "oat": (), "grid": (),
    "local": ("rel_step", "rtol", "atol"),
    "morris": ("trajectories", "levels", "seed", "conf_level", "num_resamples"),
    "sobol": ("n", "second_order", "seed", "conf_level", "num_resamples"),
    "fast": ("n", "M", "seed", "conf_level", "num_resamples"),
}


class SpecError(ValueError):
    """A study file that cannot be used; ``key`` is the offending key."""

    def __init__(self, source, key, message):
        self.source, self.key = source, key
        super().__init__(f"{source}: key {key!r} {message}")


def name_problem(name):
    """Why ``name`` cannot name a study's folder (``results/<name>``), or ``""``.

    A name is one path component: not empty, no ``/`` or ``\\`` (which would
    write outside the results folder), not ``.`` or ``..``, no NUL.
    """
    if not isinstance(name, str):
        return "it is not a string"
    if not name:
        return "it is empty"
    for sep in ("/", "\\"):
        if sep in name:
            return f"it contains {sep!r}"
    if name in (".", ".."):
        return "it is a relative folder"
    if "\0" in name:
        return "it contains a NUL character"
    return ""


def qualified_key(*parts):
    out = []
    for p in parts:
        out.append(f'"{p}"' if any(ch in p for ch in ".[] ") else p)
    return ".".join(out)


class Checker:
    def __init__(self, source):
        self.source = source

    def error(self, key, message):
        raise SpecError(self.source, key, message)

    def table(self, data, key, allowed, required=()):
        if not isinstance(data, dict):
            self.error(key, f"must be a table; got {data!r}")
        for k in data:
            if k not in allowed:
                self.error(f"{key}.{qualified_key(k)}" if key else qualified_key(k),
                           f"is not a known key{' of [' + key + ']' if key else ''}; "
                           f"known keys: {', '.join(allowed)}")
        for k in required:
            if k not in data:
                self.error(f"{key}.{k}" if key else k, "is required but missing")
        return data

    def number(self, key, value, *, low=None, closed=False, integer=False):
        ok_type = (isinstance(value, numbers.Integral) if integer
                   else isinstance(value, numbers.Real)) and not isinstance(value, bool)
        what = "an integer" if integer else "a number"
        if low is not None:
            what += f" {'>=' if closed else '>'} {low:g}"
        if not ok_type or not math.isfinite(value):
            self.error(key, f"must be {what}; got {value!r}")
        if low is not None and (value < low if closed else value <= low):
            self.error(key, f"must be {what}; got {value!r}")
        return int(value) if integer else float(value)

    def string(self, key, value, choices=None):
        if not isinstance(value, str):
            self.error(key, f"must be a string; got {value!r}")
        if choices is not None and value not in choices:
            self.error(key, f"must be one of {', '.join(map(repr, choices))}; got {value!r}")
        return value

    def strings(self, key, value):
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self.error(key, f"must be a list of strings; got {value!r}")
        return list(value)


def load(source, name=None):
    """``(spec, source_name)`` from a path or a dict; validated.

    ``name`` is a dict's name in messages (default ``"<spec>"``).
    """
    if isinstance(source, dict):
        name = name or "<spec>"
        return parse(source, name), name
    path = Path(source)
    if not path.exists():
        raise FileNotFoundError(f"The study file {str(path)!r} does not exist.")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(str(path), "<file>", f"is not valid TOML: {exc}") from exc
    return parse(data, str(path)), str(path)


_SOLVER_KEYS = ("method", "rtol", "atol", "max_step", "timeout", "state_bound", "max_steps",
                "driver")


def _solver_keys(c, table, where):
    """The solver keywords of ``table`` (the ``[simulation]`` table or one inside it)."""
    out = {}
    if "method" in table:
        out["method"] = c.string(f"{where}.method", table["method"], _METHODS)
    if "driver" in table:
        out["driver"] = c.string(f"{where}.driver", table["driver"], _DRIVERS)
    for k in ("rtol", "atol", "max_step", "timeout", "state_bound"):
        if k in table:
            out[k] = c.number(f"{where}.{k}", table[k], low=0)
    if "max_steps" in table:
        out["max_steps"] = c.number(f"{where}.max_steps", table["max_steps"], low=1,
                                    closed=True, integer=True)
    why = method_conflict(out.get("driver"), out.get("method"))
    if why:
        c.error(f"{where}.method", f"cannot be given with driver = \"cvode\" ({why})")
    return out


def parse(data, source="<spec>"):
    """Validate a parsed study file and return it normalised (defaults filled)."""
    c = Checker(source)
    c.table(data, "", _TABLES, required=("study", "loop", "parameters"))
    out = {}

    st = c.table(data["study"], "study", ("name", "description", "design", "outputs",
                                          "expected_failures"),
                 required=("name", "design"))
    kind = c.string("study.design", st["design"], tuple(_DESIGN_KEYS))
    out["study"] = {"name": c.string("study.name", st["name"]),
                    "description": c.string("study.description", st.get("description", "")),
                    "design": kind,
                    "outputs": c.strings("study.outputs",
                                         st.get("outputs", ["ise", "max_abs_e_final"]))}
    problem = name_problem(out["study"]["name"])
    if problem:
        c.error("study.name", f"must be a name without path separators, not a path "
                f"({problem}); got {out['study']['name']!r}")
    if "expected_failures" in st:
        out["study"]["expected_failures"] = _expected_failures(c, st["expected_failures"])

    lp = c.table(data["loop"], "loop", ("case", "factory", "gain", "set", "lag",
                                        "actuators", "failures", "controller", "choices"))
    loop = {}
    if ("case" in lp) == ("factory" in lp):
        c.error("loop.case", "or 'loop.factory' is required (exactly one of them)")
    if "case" in lp:
        loop["case"] = c.number("loop.case", lp["case"], integer=True)
        if loop["case"] not in (1, 2, 3):
            c.error("loop.case", f"must be 1, 2 or 3; got {lp['case']!r}")
    else:
        loop["factory"] = c.string("loop.factory", lp["factory"])
        if ":" not in loop["factory"]:
            c.error("loop.factory", f"must be 'module:function'; got {lp['factory']!r}")
    gain = lp.get("gain", "bounded")
    if isinstance(gain, dict):
        c.table(gain, "loop.gain", ("name", "k", "p", "g"), required=("name",))
        c.string("loop.gain.name", gain["name"], _GAINS)
        for k in ("k", "p", "g"):
            if k in gain:
                c.number(f"loop.gain.{k}", gain[k])
    else:
        c.string("loop.gain", gain, _GAINS)
    loop["gain"] = gain
    loop_set = c.table(lp.get("set", {}), "loop.set", tuple(lp.get("set", {})))
    for k, v in loop_set.items():
        if not (isinstance(v, (str, numbers.Real)) and not isinstance(v, bool)):
            c.error(qualified_key("loop", "set", k), f"must be a number or a string; got {v!r}")
    loop["set"] = dict(loop_set)
    if "actuators" in lp:
        acts = lp["actuators"]
        if not (isinstance(acts, dict) or (isinstance(acts, list) and acts
                                           and all(isinstance(a, dict) for a in acts))):
            c.error("loop.actuators", f"must be a table {{ model = ..., <keywords> }} or "
                    f"an array of them, one per actuator; got {acts!r}")
        loop["actuators"] = acts
    if "failures" in lp:
        if not isinstance(lp["failures"], list):
            c.error("loop.failures", f"must be an array with one entry per actuator; got "
                    f"{lp['failures']!r}")
        loop["failures"] = lp["failures"]
    if "lag" in lp:
        loop["lag"] = c.number("loop.lag", lp["lag"], low=0)
    if "controller" in lp:
        if not isinstance(lp["controller"], dict):
            c.error("loop.controller", f"must be a table {{ model = ..., <keywords> }}; "
                    f"got {lp['controller']!r}")
        loop["controller"] = lp["controller"]
    choices = c.table(lp.get("choices", {}), "loop.choices",
                      ("actuators", "failures", "controller"))
    for keyword, alternatives in choices.items():
        key = f"loop.choices.{keyword}"
        if not isinstance(alternatives, dict) or not alternatives:
            c.error(key, f"must be a table of named alternatives; got {alternatives!r}")
    if choices:
        loop["choices"] = {k: dict(v) for k, v in choices.items()}
    out["loop"] = loop

    sim = c.table(data.get("simulation", {}), "simulation",
                  ("t_final", "n_points", *_SOLVER_KEYS, "discontinuous"))
    simulation = {"t_final": c.number("simulation.t_final", sim.get("t_final", 10.0), low=0),
                  "n_points": c.number("simulation.n_points", sim.get("n_points", 1001),
                                       low=2, closed=True, integer=True)}
    simulation.update(_solver_keys(c, sim, "simulation"))
    if "discontinuous" in sim:
        jumps = c.table(sim["discontinuous"], "simulation.discontinuous", _SOLVER_KEYS)
        simulation["discontinuous"] = _solver_keys(c, jumps, "simulation.discontinuous")
    out["simulation"] = simulation

    met = c.table(data.get("metrics", {}), "metrics", ("window", "recovery_tol", "functions"))
    out["metrics"] = {
        "window": c.number("metrics.window", met.get("window", 1.0), low=0),
        "recovery_tol": c.number("metrics.recovery_tol", met.get("recovery_tol", 0.05), low=0),
        "functions": c.strings("metrics.functions", met.get("functions", []))}
    for i, f in enumerate(out["metrics"]["functions"]):
        if ":" not in f:
            c.error(f"metrics.functions[{i}]", f"must be 'module:function'; got {f!r}")

    des = c.table(data.get("design", {}), "design", _DESIGN_KEYS[kind])
    design = {}
    for k, v in des.items():
        key = f"design.{k}"
        if k in ("trajectories", "levels", "n", "M", "num_resamples"):
            design[k] = c.number(key, v, low=1, closed=True, integer=True)
        elif k == "seed":
            design[k] = c.number(key, v, low=0, closed=True, integer=True)
        elif k == "second_order":
            if not isinstance(v, bool):
                c.error(key, f"must be true or false; got {v!r}")
            design[k] = v
        elif k == "conf_level":
            design[k] = c.number(key, v, low=0)
            if design[k] >= 1:
                c.error(key, f"must be a number in (0, 1); got {v!r}")
        else:
            design[k] = c.number(key, v, low=0)
    if kind == "sobol" and "n" in design and design["n"] & (design["n"] - 1):
        c.error("design.n", f"must be a power of 2 for a Sobol design; got {design['n']!r}")
    if kind == "fast" and design.get("n", 65) <= 4 * design.get("M", 4) ** 2:
        c.error("design.n", f"must exceed 4 M^2 = {4 * design.get('M', 4) ** 2} for a "
                f"FAST design; got {design.get('n', 65)!r}")
    if kind == "local" and "rel_step" in design and design["rel_step"] >= 1:
        c.error("design.rel_step", f"must be a number in (0, 1); got {design['rel_step']!r}")
    out["design"] = design

    params = data["parameters"]
    if not isinstance(params, dict) or not params:
        c.error("parameters", f"must be a non-empty table of parameter names; got {params!r}")
    out["parameters"] = {name: _parameter(c, kind, name, value)
                         for name, value in params.items()}

    eng = c.table(data.get("engine", {}), "engine",
                  ("name", "workers", "scheduler", "batch_size"))
    engine = {}
    if "name" in eng:
        engine["name"] = c.string("engine.name", eng["name"], ("serial", "joblib", "dask"))
    for k in ("workers", "batch_size"):
        if k in eng:
            engine[k] = c.number(f"engine.{k}", eng[k], low=1, closed=True, integer=True)
    if "scheduler" in eng:
        engine["scheduler"] = c.string("engine.scheduler", eng["scheduler"])
    if engine:
        out["engine"] = engine
    return out


def _expected_failures(c, value):
    """``{count, reason}``: how many runs are expected not to be ok, and why."""
    key = "study.expected_failures"
    c.table(value, key, ("count", "reason"), required=("count", "reason"))
    reason = c.string(f"{key}.reason", value["reason"])
    if not reason.strip():
        c.error(f"{key}.reason", "must say why the runs are expected to fail")
    return {"count": c.number(f"{key}.count", value["count"], low=0, closed=True,
                              integer=True),
            "reason": reason}


def _parameter(c, kind, name, value):
    key = qualified_key("parameters", name)
    if kind in ("oat", "grid"):
        if isinstance(value, list):
            if not value:
                c.error(key, "must be a non-empty list of values or a range table")
            for i, v in enumerate(value):
                if not (isinstance(v, (str, numbers.Real)) and not isinstance(v, bool)):
                    c.error(f"{key}[{i}]", f"must be a number or a string; got {v!r}")
            return list(value)
        if isinstance(value, dict):
            c.table(value, key, ("low", "high", "num", "scale"),
                    required=("low", "high", "num"))
            low = c.number(f"{key}.low", value["low"])
            high = c.number(f"{key}.high", value["high"])
            num = c.number(f"{key}.num", value["num"], low=1, closed=True, integer=True)
            if low > high or (low == high and num > 1):
                c.error(f"{key}.low", f"must be below 'high' (a range runs from low up to "
                        f"high; list the values for another order); got low = {low!r}, "
                        f"high = {high!r}")
            scale = c.string(f"{key}.scale", value.get("scale", "linear"), ("linear", "log"))
            if scale == "log":
                if low <= 0 or high <= 0:
                    c.error(f"{key}.low", f"and 'high' must be > 0 for a log range; "
                            f"got {low!r}, {high!r}")
                return [float(v) for v in np.geomspace(low, high, num)]
            return [float(v) for v in np.linspace(low, high, num)]
        c.error(key, f"must be a list of values or a table {{low, high, num, scale}} for "
                f"a {kind!r} design; got {value!r}")
    if kind == "local":
        if value == "loop":
            return "loop"
        if isinstance(value, numbers.Real) and not isinstance(value, bool) \
                and math.isfinite(value):
            return float(value)
        c.error(key, f"must be a number (the point) or \"loop\" for a 'local' design; "
                f"got {value!r}")
    if isinstance(value, dict):
        c.table(value, key, ("low", "high"), required=("low", "high"))
        low, high = value["low"], value["high"]
    elif isinstance(value, list) and len(value) == 2:
        low, high = value
    else:
        c.error(key, f"must be a range {{ low = ..., high = ... }} or [low, high] for a "
                f"{kind!r} design; got {value!r}")
    low = c.number(f"{key}.low", low)
    high = c.number(f"{key}.high", high)
    if not low < high:
        c.error(key, f"must have low < high; got low = {low!r}, high = {high!r}")
    return {"low": low, "high": high}
