"""Study files: the TOML format of ``hysteresis-ftc sweep STUDY.toml``.

The format is documented, with every table and key, on the docs' Study
files page (``docs/user_guide/study_files.rst``). :func:`load` reads a file
and :func:`parse` validates it whole before anything is built or
allocated: a file that is not UTF-8 text or not TOML (with the line and
column), an unknown table or key, a value of the wrong type or outside its
domain, a design of more runs than the machine can hold (with the
estimate) -- each is rejected with a :class:`~hysteresis_ftc.studies.sweep.SpecError` that names the
offending key, in one line. The ``[simulation]`` table is checked by
:func:`hysteresis_ftc.simulation.check_run_options`, the checks of
:func:`~hysteresis_ftc.simulate` itself, and a gain's parameter by its
factory in :mod:`hysteresis_ftc.gains`.
"""

from __future__ import annotations

import math
import numbers
import os
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ... import gains as _gains
from ...simulation import DRIVER_CLASSES, check_run_options
from ._designs import DESIGNS
from ._loop import gain_parameter
from ._size import too_many_runs

__all__ = ["SpecError", "Checker", "load", "parse", "qualified_key", "name_problem",
           "SOLVER_KEYS", "discontinuous_options", "simulate_key"]

_GAINS = _gains.READINGS
_TABLES = ("study", "loop", "simulation", "metrics", "design", "parameters", "engine")
_DESIGN_KEYS = {
    "oat": (), "grid": (),
    "local": ("rel_step", "rtol", "atol"),
    "morris": ("trajectories", "levels", "seed", "conf_level", "num_resamples"),
    "sobol": ("n", "second_order", "seed", "conf_level", "num_resamples"),
    "fast": ("n", "M", "seed", "conf_level", "num_resamples"),
}
#: The keys of ``[simulation]`` (and ``[simulation.discontinuous]``) that are
#: keywords of :func:`~hysteresis_ftc.simulate` besides ``t_final`` and ``n_points``.
SOLVER_KEYS = ("method", "rtol", "atol", "max_step", "timeout", "state_bound", "max_steps",
               "driver")
#: The house message of a bad parameter: ``The 'x' parameter of f must be E. Got V instead.``
_HOUSE = re.compile(r"^The '([^']+)' parameter of \S+ must be (.*)\. Got (.*) instead\.$",
                    re.S)
#: Byte-order marks of encodings that are not UTF-8.
_OTHER_BOMS = ((b"\x00\x00\xfe\xff", "UTF-32"), (b"\xff\xfe\x00\x00", "UTF-32"),
               (b"\xfe\xff", "UTF-16"), (b"\xff\xfe", "UTF-16"))


class SpecError(ValueError):
    """A study file that cannot be used; ``key`` is the offending key.

    The message is one line, ``<file>: key '<key>' <what is wrong>``.
    """

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source, self.key = source, key
        super().__init__(" ".join(f"{source}: key {key!r} {message}".split()))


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
    """``parts`` joined with dots, each quoted when it holds a dot, a bracket or a space."""
    out = []
    for p in map(str, parts):
        out.append(f'"{p}"' if any(ch in p for ch in ".[] ") else p)
    return ".".join(out)


def _shown(value, width=80):
    text = repr(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def house_parts(exc):
    """``(parameter, expected, value text)`` of a house message, or ``None``."""
    if all(hasattr(exc, k) for k in ("parameter", "expected", "value")):
        return exc.parameter, exc.expected, _shown(exc.value)
    m = _HOUSE.match(str(exc))
    return m.groups() if m else None


class Checker:
    """The checks of one study file, each raising :class:`SpecError` with the key."""

    def __init__(self, source):
        self.source = source

    def error(self, key, message):
        raise SpecError(self.source, key, message)

    def table(self, data, key, allowed, required=(), none="takes no keys"):
        if not isinstance(data, dict):
            self.error(key or "<file>", f"must be a table; got {_shown(data)}")
        for k in data:
            if k not in allowed:
                known = (f"known keys: {', '.join(allowed)}" if allowed else
                         f"[{key}] {none}")
                self.error(f"{key}.{qualified_key(k)}" if key else qualified_key(k),
                           f"is not a known key{' of [' + key + ']' if key else ''}; "
                           f"{known}")
        for k in required:
            if k not in data:
                self.error(f"{key}.{k}" if key else k, "is required but missing")
        return data

    def number(self, key, value, *, low=None, closed=False, integer=False, high=None):
        ok_type = (isinstance(value, numbers.Integral) if integer
                   else isinstance(value, numbers.Real)) and not isinstance(value, bool)
        what = "an integer" if integer else "a number"
        if low is not None:
            what += f" {'>=' if closed else '>'} {low:g}"
        if high is not None:
            what += f"{' and' if low is not None else ''} <= {high:,}"
        if not ok_type or not math.isfinite(value):
            self.error(key, f"must be {what}; got {_shown(value)}")
        if low is not None and (value < low if closed else value <= low):
            self.error(key, f"must be {what}; got {value!r}")
        if high is not None and value > high:
            self.error(key, f"must be {what}; got {value!r}")
        return int(value) if integer else float(value)

    def string(self, key, value, choices=None):
        if not isinstance(value, str):
            self.error(key, f"must be a string; got {_shown(value)}")
        if choices is not None and value not in choices:
            self.error(key, f"must be one of {', '.join(map(repr, choices))}; got "
                            f"{_shown(value)}")
        return value

    def strings(self, key, value):
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self.error(key, f"must be a list of strings; got {_shown(value)}")
        return list(value)

    def flag(self, key, value):
        if not isinstance(value, bool):
            self.error(key, f"must be true or false; got {_shown(value)}")
        return value


def _text(raw, source):
    """The text of a study file's bytes: UTF-8 (a byte-order mark allowed)."""
    c = Checker(source)
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    for bom, encoding in _OTHER_BOMS:
        if raw.startswith(bom):
            c.error("<file>", f"is {encoding} text (it starts with a {encoding} byte-order "
                              "mark); a study file is UTF-8: save it as UTF-8")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        c.error("<file>", f"is not UTF-8 text: the byte 0x{raw[exc.start]:02x} at line "
                          f"{line}, column {column} ({exc.reason}); a study file is UTF-8: "
                          "save it as UTF-8")


def load(source: str | os.PathLike[str] | dict[str, Any],
         name: str | None = None) -> tuple[dict[str, Any], str]:
    """``(spec, source_name)`` from a path or a dict; validated.

    ``name`` is a dict's name in messages (default ``"<spec>"``).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from hysteresis_ftc.studies.sweep import load_spec
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = pathlib.Path(folder, "doc.toml")
    ...     _ = path.write_text('[study]\\nname = "doc"\\ndesign = "oat"\\n[loop]\\ncase = 1\\n'
    ...                         '[parameters]\\n"adaptation.Gamma" = [5e-4, 5e-2]\\n')
    ...     spec, source = load_spec(path)
    >>> spec["parameters"], spec["simulation"], source.endswith("doc.toml")
    ({'adaptation.Gamma': [0.0005, 0.05]}, {'t_final': 10.0, 'n_points': 1001}, True)
    """
    if isinstance(source, dict):
        name = name or "<spec>"
        return parse(source, name), name
    path = Path(source)
    if not path.exists():
        raise FileNotFoundError(f"The study file {str(path)!r} does not exist.")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise SpecError(str(path), "<file>", f"cannot be read: {exc.strerror or exc}") \
            from exc
    text = _text(raw, str(path))
    try:
        data = tomllib.loads(text)
    except ValueError as exc:  # TOMLDecodeError (line and column), or an integer too long
        raise SpecError(str(path), "<file>", f"is not valid TOML: {exc}") from exc
    except RecursionError as exc:
        raise SpecError(str(path), "<file>", "is not valid TOML: its arrays or tables "
                                             "nest too deeply") from exc
    return parse(data, str(path)), str(path)


def discontinuous_options(solver):
    """The solver keywords of a run whose loop has a block that jumps.

    ``solver`` with its ``discontinuous`` options on top (without them, it
    is itself); a ``method`` there without a ``driver`` takes the first
    driver that offers it: ``"RK4"`` its own compiled driver, the others
    the ``solve_ivp`` driver.
    """
    solver = dict(solver)
    jumps = solver.pop("discontinuous", None)
    if jumps:
        solver.update(jumps)
        if "method" in jumps and "driver" not in jumps:
            solver["driver"] = next((name for name, cls in DRIVER_CLASSES.items()
                                     if jumps["method"] in cls.methods),
                                    "input_output_response")
    return solver


def simulate_key(exc, table, jumps=None, where="simulation"):
    """``(key, message)`` in a study file's words for an error of
    :func:`~hysteresis_ftc.simulation.check_run_options` on the keys of ``table`` (``[simulation]``)
    and ``jumps`` (``[simulation.discontinuous]``, whose keys it names when
    the parameter is among them or missing while they are checked)."""
    parts = house_parts(exc)
    if parts is None:
        return where, f"is not usable: {exc}"
    param, expected, got = parts
    jumps = jumps or {}
    inner = param in jumps or (jumps and param not in table)
    key = f"{where}.discontinuous.{param}" if inner else f"{where}.{param}"
    if param not in table and param not in jumps:
        return key, f"is required: it must be {expected} (it is not given)"
    return key, f"must be {expected}; got {got}"


def _simulation(c, data):
    """The ``[simulation]`` table, checked by ``check_run_options``."""
    sim = c.table(data.get("simulation", {}), "simulation",
                  ("t_final", "n_points", *SOLVER_KEYS, "discontinuous"))
    given = {k: v for k, v in sim.items() if k != "discontinuous"}
    grid = {"t_final": given.get("t_final", 10.0), "n_points": given.get("n_points", 1001)}
    solver = {k: v for k, v in given.items() if k in SOLVER_KEYS}
    try:
        base = check_run_options("simulate", **grid, **solver)
    except (TypeError, ValueError) as exc:
        c.error(*simulate_key(exc, given))
    out = {k: base[k] for k in ("t_final", "n_points", *solver)}
    if "discontinuous" in sim:
        jumps = dict(c.table(sim["discontinuous"], "simulation.discontinuous", SOLVER_KEYS))
        try:
            checked = check_run_options("simulate", **grid, **discontinuous_options(
                dict(solver, discontinuous=jumps)))
        except (TypeError, ValueError) as exc:
            c.error(*simulate_key(exc, given, jumps))
        out["discontinuous"] = {k: checked[k] for k in jumps}
    return out


def parse(data: dict[str, Any], source: str = "<spec>") -> dict[str, Any]:
    """Validate a parsed study file and return it normalised (defaults filled).

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import parse_spec
    >>> spec = parse_spec({"study": {"name": "doc", "design": "oat"}, "loop": {"case": 1},
    ...                    "parameters": {"adaptation.Gamma": [5e-4, 5e-2]}})
    >>> spec["study"]["outputs"], spec["loop"]
    (['ise', 'max_abs_e_final'], {'case': 1, 'gain': 'bounded', 'set': {}})
    """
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
    if not out["study"]["outputs"]:
        c.error("study.outputs", "must name at least one metric to analyse and plot; got []")
    problem = name_problem(out["study"]["name"])
    if problem:
        c.error("study.name", f"must be a name without path separators, not a path "
                f"({problem}); got {_shown(out['study']['name'])}")
    if "expected_failures" in st:
        out["study"]["expected_failures"] = _expected_failures(c, st["expected_failures"])

    out["loop"] = _loop_table(c, data["loop"])
    out["simulation"] = _simulation(c, data)

    met = c.table(data.get("metrics", {}), "metrics", ("window", "recovery_tol", "functions"))
    out["metrics"] = {
        "window": c.number("metrics.window", met.get("window", 1.0), low=0),
        "recovery_tol": c.number("metrics.recovery_tol", met.get("recovery_tol", 0.05), low=0),
        "functions": c.strings("metrics.functions", met.get("functions", []))}
    for i, f in enumerate(out["metrics"]["functions"]):
        if ":" not in f:
            c.error(f"metrics.functions[{i}]", f"must be 'module:function'; got {f!r}")

    out["design"] = _design_table(c, kind, data.get("design", {}))

    params = data["parameters"]
    if not isinstance(params, dict) or not params:
        c.error("parameters", f"must be a non-empty table of parameter names; got "
                              f"{_shown(params)}")
    counts = {name: _count(c, kind, name, value) for name, value in params.items()}
    runs = DESIGNS[kind].size(list(counts.values()), **out["design"])
    why = too_many_runs(runs, columns=len(counts) + 32)
    if why:
        c.error("design" if kind in ("morris", "sobol", "fast") and out["design"]
                else "parameters", f"asks for {runs:,} runs, more than this machine can "
                                   f"hold: {why}")
    out["parameters"] = {name: _parameter(c, kind, name, value)
                         for name, value in params.items()}

    out_engine = _engine_table(c, data.get("engine", {}))
    if out_engine:
        out["engine"] = out_engine
    return out


def _gain(c, gain):
    """A gain reading by name, or a table of its name and its one parameter."""
    if not isinstance(gain, dict):
        return c.string("loop.gain", gain, _GAINS)
    name = c.string("loop.gain.name", c.table(gain, "loop.gain", ("name", *(
        gain_parameter(k)[0] for k in _GAINS)), required=("name",))["name"], _GAINS)
    param = gain_parameter(name)[0]
    for k in gain:
        if k not in ("name", param):
            c.error(f"loop.gain.{k}", f"is not a parameter of the {name!r} gain, whose "
                                      f"parameter is {param!r}")
    if param in gain:
        try:
            getattr(_gains, name)(**{param: gain[param]})
        except (TypeError, ValueError) as exc:
            parts = house_parts(exc)
            c.error(f"loop.gain.{param}", f"must be {parts[1]}; got {parts[2]}" if parts
                    else f"is not usable: {exc}")
    return dict(gain)


def _loop_table(c, data):
    lp = c.table(data, "loop", ("case", "factory", "gain", "set", "lag", "actuators",
                                "failures", "controller", "choices"))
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
        if "gain" in lp:  # it would be ignored: the factory's Loop has its own gain
            c.error("loop.gain", "is the gain of the paper's loop (loop.case) and does not "
                                 "act on a loop.factory's Loop, which has its own: fix its "
                                 "reading in [loop.set] (\"gain\" = ..., \"gain.k\" = ...) "
                                 "or vary it in [parameters]")
    loop["gain"] = _gain(c, lp.get("gain", "bounded"))
    loop_set = lp.get("set", {})
    if not isinstance(loop_set, dict):
        c.error("loop.set", f"must be a table of parameter names and values; got "
                            f"{_shown(loop_set)}")
    for k, v in loop_set.items():
        if isinstance(v, bool) or not (isinstance(v, str) or (
                isinstance(v, numbers.Real) and math.isfinite(v))):
            c.error(qualified_key("loop", "set", k), f"must be a finite number or a string; "
                                                     f"got {_shown(v)}")
    loop["set"] = dict(loop_set)
    if "actuators" in lp:
        acts = lp["actuators"]
        if not (isinstance(acts, dict) or (isinstance(acts, list) and acts
                                           and all(isinstance(a, dict) for a in acts))):
            c.error("loop.actuators", f"must be a table {{ model = ..., <keywords> }} or "
                    f"an array of them, one per actuator; got {_shown(acts)}")
        loop["actuators"] = acts
    if "failures" in lp:
        if not isinstance(lp["failures"], list):
            c.error("loop.failures", f"must be an array with one entry per actuator; got "
                    f"{_shown(lp['failures'])}")
        loop["failures"] = lp["failures"]
    if "lag" in lp:
        loop["lag"] = c.number("loop.lag", lp["lag"], low=0)
    if "controller" in lp:
        if not isinstance(lp["controller"], dict):
            c.error("loop.controller", f"must be a table {{ model = ..., <keywords> }}; "
                    f"got {_shown(lp['controller'])}")
        loop["controller"] = lp["controller"]
    choices = c.table(lp.get("choices", {}), "loop.choices",
                      ("actuators", "failures", "controller"))
    for keyword, alternatives in choices.items():
        key = f"loop.choices.{keyword}"
        if not isinstance(alternatives, dict) or not alternatives:
            c.error(key, f"must be a table of named alternatives; got {_shown(alternatives)}")
    if choices:
        loop["choices"] = {k: dict(v) for k, v in choices.items()}
    return loop


def _design_table(c, kind, data):
    des = c.table(data, "design", _DESIGN_KEYS[kind],
                  none=f"takes no keys for the {kind!r} design (its runs are the values "
                       "given in [parameters])")
    design = {}
    for k, v in des.items():
        key = f"design.{k}"
        if k in ("trajectories", "levels"):
            design[k] = c.number(key, v, low=2, closed=True, integer=True)
        elif k in ("n", "M", "num_resamples"):
            design[k] = c.number(key, v, low=1, closed=True, integer=True)
        elif k == "seed":
            design[k] = c.number(key, v, low=0, closed=True, integer=True)
        elif k == "second_order":
            design[k] = c.flag(key, v)
        elif k == "conf_level":
            design[k] = c.number(key, v, low=0)
            if design[k] >= 1:
                c.error(key, f"must be a number in (0, 1); got {v!r}")
        else:
            design[k] = c.number(key, v, low=0)
    if kind == "morris" and design.get("levels", 4) % 2:
        c.error("design.levels", f"must be an even integer >= 2 (Morris's grid of p levels "
                                 f"is unbiased only for p even); got {design['levels']!r}")
    if kind == "sobol" and "n" in design and (design["n"] < 2
                                               or design["n"] & (design["n"] - 1)):
        c.error("design.n", f"must be a power of 2 >= 2 for a Sobol design; got "
                            f"{design['n']!r}")
    if kind == "fast" and design.get("n", 65) <= 4 * design.get("M", 4) ** 2:
        c.error("design.n", f"must exceed 4 M^2 = {4 * design.get('M', 4) ** 2} for a "
                f"FAST design; got {design.get('n', 65)!r}")
    if kind == "local":
        if design.get("rel_step", 0.5) >= 1:
            c.error("design.rel_step", f"must be a number in (0, 1); got "
                                       f"{design['rel_step']!r}")
    return design


def _engine_table(c, data):
    eng = c.table(data, "engine", ("name", "workers", "scheduler", "batch_size"))
    engine = {}
    if "name" in eng:
        engine["name"] = c.string("engine.name", eng["name"], ("serial", "joblib", "dask"))
    for k in ("workers", "batch_size"):
        if k in eng:
            engine[k] = c.number(f"engine.{k}", eng[k], low=1, closed=True, integer=True)
    if "workers" in engine:
        from ._engines import workers_problem

        why = workers_problem(engine["workers"])
        if why:
            c.error("engine.workers", f"must be an integer >= 1 that this machine can "
                                      f"hold: {why}; got {engine['workers']!r}")
    if "scheduler" in eng:
        engine["scheduler"] = c.string("engine.scheduler", eng["scheduler"])
        if engine.get("name", "dask") != "dask":
            c.error("engine.scheduler", f"is only used by the 'dask' engine; the engine "
                                        f"is {engine['name']!r}")
    return engine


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


def _count(c, kind, name, value):
    """The number of values of parameter ``name`` (1 where the design samples a range),
    checked before any list of values is made."""
    key = qualified_key("parameters", name)
    if kind in ("oat", "grid") and isinstance(value, dict):
        c.table(value, key, ("low", "high", "num", "scale"), required=("low", "high", "num"))
        return c.number(f"{key}.num", value["num"], low=1, closed=True, integer=True)
    if kind in ("oat", "grid") and isinstance(value, list):
        return len(value)
    return 1


def _value(c, key, v):
    """One value of a parameter: a finite number or a string."""
    if isinstance(v, bool) or not (isinstance(v, str) or (
            isinstance(v, numbers.Real) and math.isfinite(v))):
        c.error(key, f"must be a finite number or a string; got {_shown(v)}")
    return v


def _parameter(c, kind, name, value):
    key = qualified_key("parameters", name)
    if kind in ("oat", "grid"):
        if isinstance(value, list):
            if not value:
                c.error(key, "must be a non-empty list of values or a range table")
            return [_value(c, f"{key}[{i}]", v) for i, v in enumerate(value)]
        if isinstance(value, dict):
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
                f"a {kind!r} design; got {_shown(value)}")
    if kind == "local":
        if value == "loop":
            return "loop"
        if isinstance(value, numbers.Real) and not isinstance(value, bool) \
                and math.isfinite(value):
            return float(value)
        c.error(key, f"must be a number (the point) or \"loop\" for a 'local' design; "
                f"got {_shown(value)}")
    if isinstance(value, dict):
        c.table(value, key, ("low", "high"), required=("low", "high"))
        low, high = value["low"], value["high"]
    elif isinstance(value, list) and len(value) == 2:
        low, high = value
    else:
        c.error(key, f"must be a range {{ low = ..., high = ... }} or [low, high] for a "
                f"{kind!r} design; got {_shown(value)}")
    low = c.number(f"{key}.low", low)
    high = c.number(f"{key}.high", high)
    if not low < high:
        c.error(key, f"must have low < high; got low = {low!r}, high = {high!r}")
    return {"low": low, "high": high}
