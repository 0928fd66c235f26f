"""A closed loop a study varies: rebuilt for every run with parameters by name.

A :class:`~hysteresis_ftc.studies.sweep.Loop` is a
:class:`~hysteresis_ftc.StrictFeedbackModel` and the keywords of
:func:`hysteresis_ftc.systems.closed_loop`, from which a fresh closed loop is
built for every run with some parameters replaced by name. The names are
read from the loop's own blocks (see
:func:`hysteresis_ftc.systems.loop_parameters`): ``plant.a[0]``,
``controller.c[1]``, ``adaptation.Gamma``, ``actuator1.chi1`` (or whatever
the actuator declares: ``actuator2.thresholds[0]``), ``actuators.mu2`` (every
actuator at once), ``failure1.rho``, ``failure2.until``, ``lag.tau``. Three
more belong to the loop itself:

``gain``
    the reading of the high-gain function (``"bounded"``, ``"literal"``,
    ``"polynomial"``, ``"constant"``);
``gain.<p>``
    the parameter of that reading's factory in :mod:`hysteresis_ftc.gains`
    (``gain.k``, ``gain.p``, ``gain.g``);
``case``
    the name of one of the loop's cases (``cases=``): the paper's failure
    case 1, 2 or 3 for loops made with :meth:`Loop.paper`;
``<keyword>`` of a choice
    the name of one of the alternatives given for a keyword of
    ``closed_loop`` (``Loop.paper(1, choices={"actuators": {"bouc_wen": {},
    "backlash_like": [...]}})`` takes ``actuators = "backlash_like"``); the
    names of the blocks then follow the alternative (``actuator1.alpha``).

:meth:`Loop.names` lists the names a loop accepts and :meth:`Loop.check`
validates a set of runs before any starts, with the blocks' own validation.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import json
import math
import numbers
import uuid
from collections.abc import Callable, Hashable, Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ... import gains as _gains
from ...declare import block_info, record_of, with_params
from ...design import StrictFeedbackModel
from ...failures import segments
from ...systems import apply_parameters, closed_loop, loop_parameters, paper as _paper
from ._designs import extreme_runs
from ._provenance import describe_value

if TYPE_CHECKING:
    import control as ct

__all__ = ["Loop", "ParameterError", "built_signature", "gain_parameter"]

_GAINS = _gains.READINGS


class ParameterError(ValueError):
    """A parameter name or value that the loop cannot take."""


def _is_real(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def gain_parameter(kind):
    """``(name, default)`` of the one parameter of a gain factory."""
    (param,) = inspect.signature(getattr(_gains, kind)).parameters.values()
    return param.name, param.default


def _gain_spec(gain):
    """``(kind, kwargs, object)`` for a gain given by name, dict or HighGain."""
    if isinstance(gain, _gains.HighGain):
        return gain.name, {}, gain
    if isinstance(gain, str):
        if gain not in _GAINS:
            raise ParameterError(f"The 'gain' parameter must be one of {sorted(_GAINS)}. "
                                 f"Got {gain!r} instead.")
        return gain, {}, None
    if isinstance(gain, dict) and set(gain) <= {"name", *(gain_parameter(k)[0] for k in _GAINS)}:
        kind = _gain_spec(gain.get("name", "bounded"))[0]
        return kind, {k: v for k, v in gain.items() if k != "name"}, None
    raise ParameterError(
        f"The 'gain' parameter must be a HighGain, one of {sorted(_GAINS)}, or a dict "
        f"{{'name': ..., <its parameter>: ...}}. Got {gain!r} instead.")


def _build_gain(kind, gkw, gobj):
    if gobj is not None and not gkw:
        return gobj
    try:
        return getattr(_gains, kind)(**gkw)
    except (TypeError, ValueError) as exc:
        bad = ", ".join(f"'gain.{k}' = {v!r}" for k, v in gkw.items())
        raise ParameterError(f"Parameter {bad} is out of its domain: {exc}") from exc


def _recipe(value):
    """Blocks in a keyword replaced by their factory call, for pickling."""
    if isinstance(value, (list, tuple)):
        return type(value)(_recipe(v) for v in value)
    if isinstance(value, dict):
        return {k: _recipe(v) for k, v in value.items()}
    info = block_info(value) if hasattr(value, "nstates") else None
    if info is not None and info.call is not None:
        return ("__block__", info.call)
    return value


def _unrecipe(value):
    if isinstance(value, tuple) and value and value[0] == "__block__":
        fn, args, kwargs = value[1]
        return fn(*args, **kwargs)
    if isinstance(value, (list, tuple)):
        return type(value)(_unrecipe(v) for v in value)
    if isinstance(value, dict):
        return {k: _unrecipe(v) for k, v in value.items()}
    return value


@dataclasses.dataclass(frozen=True)
class _Origin:
    """How a loop was made by a named constructor, to make it again.

    A loop made this way pickles as its constructor and arguments (a worker
    then makes it again, designing the controller once), describes itself
    in a saved specification by ``description`` and shows itself as
    ``text``.
    """

    make: Callable[..., Loop]
    args: tuple[Any, ...]
    kwargs: dict[str, Any]
    description: dict[str, Any]
    text: str

    def __call__(self) -> Loop:
        return self.make(*self.args, **self.kwargs)

    def packed(self) -> _Origin:
        """This origin with the blocks in its keywords replaced by their factory calls."""
        return dataclasses.replace(self, kwargs=_recipe(self.kwargs))

    def unpacked(self) -> _Origin:
        """The inverse of :meth:`packed`."""
        return dataclasses.replace(self, kwargs=_unrecipe(self.kwargs))


def _check_cases(cases, case):
    """``(cases, case)``: named sets of keywords, and the loop's own case among them."""
    if cases is None:
        if case is not None:
            raise ParameterError("The 'case' parameter of Loop needs 'cases' to choose "
                                 f"from. Got {case!r} instead.")
        return {}, None
    if not isinstance(cases, Mapping) or not cases or not all(
            isinstance(kw, Mapping) and all(isinstance(k, str) for k in kw)
            for kw in cases.values()):
        raise ParameterError("The 'cases' parameter of Loop must be a non-empty dict of "
                             "case names to dicts of closed_loop keywords. "
                             f"Got {cases!r} instead.")
    cases = {name: dict(kw) for name, kw in cases.items()}
    if case is None:
        case = next(iter(cases))
    if isinstance(case, bool) or not isinstance(case, Hashable) or case not in cases:
        raise ParameterError(f"The 'case' parameter of Loop must be one of {list(cases)}. "
                             f"Got {case!r} instead.")
    return cases, case


class Loop:
    """A closed loop described by its keywords, rebuilt with parameters by name.

    Parameters
    ----------
    model : StrictFeedbackModel
        The plant class the controller is designed for.
    choices : dict, optional
        Named alternatives for keywords of ``closed_loop``: ``{keyword:
        {name: value}}``, the first alternative being the loop's own. A
        study then varies ``keyword`` over the names, for example the
        actuator model or the failure scenario.
    **kwargs
        Keywords of :func:`hysteresis_ftc.systems.closed_loop` (``a``,
        ``c``, ``Gamma``, ``actuators``, ``failures``, ``lag``, ``gain``,
        ...). ``gain`` may also be a dict ``{"name": "polynomial", "p": 3}``;
        ``actuators`` may hold actuator blocks of any model.
    cases : dict, optional
        Named sets of keywords of ``closed_loop`` (``{"calm": {"failures":
        [None, None]}, "stuck": {"failures": [Stuck(at=3.0), None]}}``),
        among which a run chooses by the parameter ``case``. The loop's own
        keywords are those of its ``case``, with the keywords given here
        over them.
    case : optional
        The loop's own case, a key of ``cases`` (default: the first).

    Notes
    -----
    Use :meth:`paper` for the paper's Section 5 loop, whose cases are the
    paper's Cases 1-3. A loop pickles without its compiled blocks, so it can
    be sent to worker processes: its actuator blocks travel as their factory
    and arguments, and a loop made by :meth:`paper` as that call, so that
    each worker designs the controller once.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop
    >>> loop = Loop.paper(3)
    >>> "actuator1.chi1" in loop.names() and "failure2.value" in loop.names()
    True
    >>> loop.nominal("failure1.rho"), loop.nominal("adaptation.Gamma")
    (0.4, 0.0005)
    """

    def __init__(self, model: StrictFeedbackModel, *,
                 choices: dict[str, dict[str, Any]] | None = None,
                 cases: Mapping[Any, Mapping[str, Any]] | None = None,
                 case: Hashable | None = None, **kwargs: Any) -> None:
        if not isinstance(model, StrictFeedbackModel):
            raise TypeError("The 'model' parameter of Loop must be a "
                            f"StrictFeedbackModel. Got {model!r} instead.")
        self.model = model
        self.cases, self.case = _check_cases(cases, case)
        self._origin: _Origin | None = None
        self.kwargs = {**self.cases.get(self.case, {}), **kwargs}
        self.choices = _check_choices(choices)
        self._fixed: dict[str, Any] = {}
        self.token = uuid.uuid4().hex
        self._init_base()

    @classmethod
    def paper(cls, case: int, *, gain: Any = "bounded",
              choices: dict[str, dict[str, Any]] | None = None, **overrides: Any) -> Loop:
        """The loop of the paper's Case ``case`` with the values (26).

        Parameters
        ----------
        case : {1, 2, 3}
        gain : str, dict or HighGain, default="bounded"
        choices : dict, optional
            Named alternatives of keywords; see :class:`Loop`.
        **overrides
            Keywords of :func:`~hysteresis_ftc.systems.closed_loop` replacing
            the paper's values.
        """
        if case not in _paper.CASES:
            raise ParameterError(f"The 'case' parameter of Loop.paper must be one of "
                                 f"{sorted(_paper.CASES)}. Got {case!r} instead.")
        cases = {k: {"failures": _paper.failures(k), "name": f"paper_case{k}"}
                 for k in _paper.CASES}
        loop = cls(_paper.model(), choices=choices, cases=cases, case=case,
                   **{**_paper.TRUTH, **_paper.PARAMETERS, "gain": gain, **overrides})
        description: dict[str, Any] = {"case": case, "gain": _jsonable(gain)}
        if overrides:
            description["overrides"] = {k: _jsonable(v) for k, v in overrides.items()}
        text = f"Loop.paper({case}, gain={gain!r}" + "".join(
            f", {k}={v!r}" for k, v in overrides.items()) + (
            f", choices={sorted(choices)})" if choices else ")")
        loop._origin = _Origin(cls.paper, (case,), dict(gain=gain, choices=choices,
                                                        **overrides), description, text)
        loop.token = f"paper-{case}-{gain!r}-{overrides!r}"
        if choices:
            loop.token += f"-{_jsonable(choices)!r}"
        return loop

    def _init_base(self):
        self._gain = _gain_spec(self.kwargs.get("gain", "bounded"))
        self._systems = {}
        combos = [()]
        for alternatives in self.choices.values():
            combos = [c + (a,) for c in combos for a in alternatives]
        names = []
        for combo in combos:
            _, entries, _ = self._loop_of(combo)
            names += list(entries)
        self._system, self._entries, self._aliases = self._loop_of(self._base_combo())
        names += list(self.choices)
        if self.kwargs.get("controller") is None:
            names += ["gain"] + [f"gain.{gain_parameter(k)[0]}" for k in _GAINS]
        self._names = tuple(dict.fromkeys(names + (["case"] if self.cases else [])))

    def _base_combo(self):
        return tuple(next(iter(alternatives)) for alternatives in self.choices.values())

    def _loop_of(self, combo):
        """``(system, entries, aliases)`` of the loop with the alternatives ``combo``."""
        hit = self._systems.get(combo)
        if hit is None:
            kw = dict(self.kwargs)
            kw.pop("gain", None)
            for keyword, name in zip(self.choices, combo):
                kw[keyword] = self.choices[keyword][name]
            if kw.get("controller") is None:
                kw["gain"] = _build_gain(*self._gain)
            system = closed_loop(self.model, **_paper.case_keywords(kw, self.model))
            entries, aliases = loop_parameters(system)
            hit = self._systems[combo] = (
                system, {name: (value, p) for name, value, p in entries}, aliases)
        return hit

    def __getstate__(self):
        state = dict(self.__dict__)
        for key in ("_system", "_systems", "_entries", "_aliases", "_names", "_by_key"):
            state.pop(key, None)
        if self._origin is not None:
            for key in ("model", "kwargs", "choices", "cases"):
                state[key] = None
            state["_origin"] = self._origin.packed()
        else:
            for key in ("kwargs", "choices", "cases"):
                state[key] = _recipe(state[key])
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if self._origin is not None:
            self._origin = self._origin.unpacked()
            fresh = self._origin()
            self.model, self.kwargs = fresh.model, fresh.kwargs
            self.choices, self.cases = fresh.choices, fresh.cases
        else:
            for key in ("kwargs", "choices", "cases"):
                setattr(self, key, _unrecipe(getattr(self, key)))
        self._init_base()

    def signals(self) -> tuple[int, int]:
        """``(outputs, outputs + states)`` of the loop, the largest over its
        alternatives: what each time of a run's output grid holds."""
        systems = [hit[0] for hit in self._systems.values()] or [self._system]
        return (max(s.noutputs for s in systems),
                max(s.noutputs + s.nstates for s in systems))

    # ------------------------------------------------------------------ names
    def names(self) -> list[str]:
        """The parameter names this loop accepts, in a stable order."""
        return list(self._names)

    def canonical(self, name: str) -> str:
        """The canonical spelling of ``name``; raises :class:`ParameterError` if unknown."""
        if not isinstance(name, str):
            raise ParameterError(f"A parameter name must be a string. Got {name!r} "
                                 f"instead. {self._valid_message()}")
        name = self._aliases.get(name, name)
        if name not in self.names():
            hint = ""
            if name.startswith("failure") and "." in name:
                block = name.split(".")[0]
                failures = record_of(self._system).params["failures"]
                if block[7:].isdigit() and 0 < int(block[7:]) <= len(failures):
                    hint = f" ({block} of this loop is {failures[int(block[7:]) - 1]!r})"
            raise ParameterError(f"Unknown parameter name {name!r}{hint}. "
                                 f"{self._valid_message()}")
        return name

    def _valid_message(self):
        return "Valid names: " + ", ".join(self.names()) + "."

    # ---------------------------------------------------------------- values
    def nominal(self, name: str) -> Any:
        """The value of parameter ``name`` in this loop (``None`` if it has none)."""
        name = self.canonical(name)
        if name in self._fixed:
            return self._fixed[name]
        if name == "case":
            return self.case
        if name in self.choices:
            return next(iter(self.choices[name]))
        if name == "gain" or name.startswith("gain."):
            kind, gkw, _ = self._gain
            if name == "gain":
                return kind
            pname, default = gain_parameter(kind)
            return float(gkw.get(pname, default)) if name == f"gain.{pname}" else None
        return self._entries[name][0] if name in self._entries else None

    def _check_type(self, name, value):
        if name in self.choices:
            if not isinstance(value, str) or value not in self.choices[name]:
                raise ParameterError(f"Parameter {name!r} must be one of "
                                     f"{list(self.choices[name])}. Got {value!r} instead.")
            return value
        if name == "case":
            if (isinstance(value, bool) or not isinstance(value, Hashable)
                    or value not in self.cases):
                raise ParameterError(f"Parameter 'case' must be one of "
                                     f"{list(self.cases)}. Got {value!r} instead.")
            return next(k for k in self.cases if k == value)
        if name == "gain":
            if not isinstance(value, str) or value not in _GAINS:
                raise ParameterError(f"Parameter 'gain' must be one of {sorted(_GAINS)}. "
                                     f"Got {value!r} instead.")
            return value
        if name == "lag.tau" and value is None:
            return None
        if isinstance(value, np.generic):
            value = value.item()
        if not _is_real(value) or not math.isfinite(float(value)):
            raise ParameterError(f"Parameter {name!r} must be a finite real number. "
                                 f"Got {value!r} instead.")
        return float(value)

    def fix(self, values: dict[str, Any] | None) -> Loop:
        """A copy of this loop with ``values`` (name -> value) as its own values.

        Fixed values apply before a run's values, are not columns of a
        study's table, and count as the loop's values for :meth:`nominal`.
        """
        fixed = dict(self._fixed)
        for name, value in dict(values or {}).items():
            cname = self.canonical(name)
            fixed[cname] = self._check_type(cname, value)
        new = copy.copy(self)
        new._fixed = fixed
        # workers cache loops by token: a fixed loop is another loop
        new.token = f"{self.token.split('|fix=')[0]}|fix={sorted(fixed.items())!r}"
        new.build({})
        return new

    @property
    def fixed(self) -> dict[str, Any]:
        """The values set with :meth:`fix`."""
        return dict(self._fixed)

    def _given(self, values):
        given = {}
        for name, value in dict(values or {}).items():
            cname = self.canonical(name)
            if cname in given:
                raise ParameterError(f"Parameter {cname!r} is given twice "
                                     f"(as {name!r} too).")
            given[cname] = self._check_type(cname, value)
        return {**self._fixed, **given}

    def closed_loop_kwargs(self, values: dict[str, Any] | None = None) -> dict[str, Any]:
        """The keywords of :func:`~hysteresis_ftc.systems.closed_loop`, ``values`` applied.

        ``values`` maps parameter names to values.
        """
        canon = self._given(values)
        kw = dict(self.kwargs)
        kind, gkw, gobj = self._gain
        gkw = dict(gkw)
        combo = tuple(canon.get(k, base) for k, base in zip(self.choices,
                                                            self._base_combo()))
        system, entries, _ = self._loop_of(combo)
        for keyword, name in zip(self.choices, combo):
            kw[keyword] = self.choices[keyword][name]
        failures = None
        if "case" in canon and "failures" in self.choices:
            raise ParameterError("Parameters 'case' and 'failures' both choose the "
                                 "failures; give one of them.")
        if "case" in canon:
            own = dict(self.cases[canon["case"]])
            failures = own.pop("failures", None)
            kw.update(own)
        if "gain" in canon and canon["gain"] != kind:
            kind, gkw, gobj = canon["gain"], {}, None
        pname = gain_parameter(kind)[0]
        for name, value in canon.items():
            if name.startswith("gain."):
                if name != f"gain.{pname}":
                    raise ParameterError(
                        f"Parameter {name!r} does not apply to the {kind!r} gain, whose "
                        f"parameter is 'gain.{pname}'.")
                gkw[pname], gobj = value, None
        block_values = {n: v for n, v in canon.items() if n not in ("case", "gain")
                        and n not in self.choices and not n.startswith("gain.")}
        stray = [n for n in block_values if n not in entries]
        if stray:
            chosen = ", ".join(f"{k} = {v!r}" for k, v in zip(self.choices, combo))
            raise ParameterError(f"Parameter {', '.join(map(repr, stray))} does not apply "
                                 f"to the loop with {chosen}.")
        try:
            kw = apply_parameters(kw, system, block_values, failures=failures)
        except KeyError as exc:
            bad = ", ".join(f"'{n}'" for n in block_values if n.startswith("failure"))
            raise ParameterError(f"Parameter {bad} does not apply: {exc.args[0]}"
                                 + (f" in Case {canon['case']}" if "case" in canon else "")
                                 + ".") from None
        except (TypeError, ValueError) as exc:
            bad = ", ".join(f"{n!r} = {v!r}" for n, v in block_values.items())
            raise ParameterError(f"Parameter {bad} is out of its domain: {exc}") from exc
        if kw.get("controller") is None:
            kw["gain"] = _build_gain(kind, gkw, gobj)
        else:
            kw.pop("gain", None)
        return _paper.case_keywords(kw, self.model)

    def build(self, values: dict[str, Any] | None = None) -> ct.NonlinearIOSystem:
        """A fresh closed loop with ``values`` (a dict name -> value) applied.

        Values that are python-control parameters of one block each (an
        actuator's, the controller's gains, the update laws' gains) are set on
        the loop already built, whose blocks concerned are made again by their
        factories (:func:`~hysteresis_ftc.declare.with_params`), five times
        faster than building the loop anew; the others (the plant's, whose
        true ``a`` the ISS check reads, a failure's, the lag's, a case, a
        gain, a choice, an initial state) build it anew with
        :func:`~hysteresis_ftc.systems.closed_loop`.

        Raises
        ------
        ParameterError
            For an unknown name (the message lists the valid ones) or a
            value outside the domain of its block (the message carries the
            block factory's own).
        """
        fast = self._with_params(values)
        if fast is not None:
            return fast
        kw = self.closed_loop_kwargs(values)
        try:
            return closed_loop(self.model, **kw)
        except (TypeError, ValueError) as exc:
            shown = ", ".join(f"{k!r} = {v!r}"
                              for k, v in {**self._fixed, **(values or {})}.items())
            raise ParameterError(f"The loop cannot be built with {shown or 'its own values'}: "
                                 f"{exc}") from exc

    #: Blocks whose values the loop's own record restates (the plant's true
    #: ``a`` is the ISS check's): set by building the loop anew.
    _REBUILT_BLOCKS = ("plant", "lag", "actuators")

    def _params_of(self):
        """``{name: [(python-control key, Param, entry suffix)]}`` for the names
        that :meth:`build` sets on the built loop."""
        if "_by_key" not in self.__dict__:
            system, keys = self._system, {}
            for name, (_, p) in self._entries.items():
                block = name.split(".")[0]
                key = f"{block}.{p.name}"
                if (block in self._REBUILT_BLOCKS or block.startswith("failure")
                        or key not in system.params or not name.startswith(key)):
                    continue
                keys[name] = [(key, p, name[len(key):])]
            for alias, name in self._aliases.items():  # one value in two blocks
                block, p = alias.split(".")[0], self._entries.get(name, (None, None))[1]
                key = f"{block}.{getattr(p, 'name', '')}"
                if name in keys and key in system.params and alias.startswith(key):
                    keys[name].append((key, p, alias[len(key):]))
                else:
                    keys.pop(name, None)
            self._by_key = keys
        return self._by_key

    def _with_params(self, values):
        """The loop with ``values`` set on the built one, or ``None`` where it
        must be built anew (see :meth:`build`)."""
        canon = self._given(values)
        keys = self._params_of()
        if not canon or any(name not in keys for name in canon):
            return None
        base = self._system
        params: dict[str, Any] = {}
        for name, value in canon.items():
            for key, p, suffix in keys[name]:
                params[key] = p.with_entry(params.get(key, base.params[key]), suffix,
                                           value)
        try:
            return with_params(base, params, caller="Loop.build")
        except (TypeError, ValueError):  # building anew says it in the loop's words
            return None

    def failure_times(self, values: dict[str, Any] | None = None) -> dict[int, float]:
        """``{j: at}``: when each failing actuator ``j`` (0-based) first fails."""
        kw = self.closed_loop_kwargs(values)
        return {j: segments(f)[0][0] for j, f in enumerate(kw["failures"])
                if f is not None}

    def check(self, runs: Iterable[dict[str, Any]], *, max_builds: int = 64) -> None:
        """Validate every name, and values by building the loop, before any run.

        Every name and the type of every value are checked; the values
        themselves by building the loop (the block factories' own
        validation) for every distinct value set when there are at most
        ``max_builds`` of them, otherwise for the runs at the ends of each
        parameter's range (its smallest and largest value, each value of a
        non-numeric one). A combination that only fails in the middle of
        the ranges is then reported by its run (``status = "error"``).

        Parameters
        ----------
        runs : sequence of dict
            The value sets of the runs (name -> value).
        max_builds : int, default=64
            Largest number of distinct value sets built one by one.

        Raises
        ------
        ParameterError
            Naming the first bad parameter and value.
        """
        runs = [dict(r) for r in runs]
        values: dict[str, dict[str, Any]] = {}
        for r in runs:
            for n, v in r.items():
                values.setdefault(n, {})[repr(v)] = v
        distinct = {tuple(sorted((k, repr(v)) for k, v in r.items())): r for r in runs}
        probes = (list(distinct.values()) if len(distinct) <= max_builds
                  else extreme_runs(runs, sorted(values)))
        self.check_values({n: list(v.values()) for n, v in values.items()}, probes)

    def check_values(self, values: Mapping[str, Iterable[Any]],
                     probes: Iterable[dict[str, Any]] = ()) -> None:
        """Validate names and values, and build the loop for each of ``probes``.

        The fast form of :meth:`check` for a design that knows its values
        without listing its runs (a grid of millions of runs).

        Parameters
        ----------
        values : dict of str to sequence
            Every name and the distinct values it takes.
        probes : sequence of dict
            The value sets whose loops are built (the ends of the ranges).

        Raises
        ------
        ParameterError
            Naming the first bad parameter and value.
        """
        for n, vals in values.items():
            cname = self.canonical(n)
            for v in vals:
                self._check_type(cname, v)
        for r in probes:
            self.build(r)

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description of the loop, for the saved specification."""
        if self._origin is not None:
            out = dict(self._origin.description)
        else:
            out = {"model": _jsonable(self.model),
                   "kwargs": {k: _jsonable(v) for k, v in self.kwargs.items()}}
            if self.cases:
                out["cases"] = {str(k): _jsonable(v) for k, v in self.cases.items()}
        if self.choices:
            out["choices"] = _jsonable(self.choices)
        if self._fixed:
            out["set"] = {k: _jsonable(v) for k, v in self._fixed.items()}
        return out

    def __repr__(self):
        if self._origin is not None:
            text = self._origin.text
        else:
            text = f"Loop({self.model!r}, ...)"
        return text + (f".fix({self._fixed!r})" if self._fixed else "")


def built_signature(system):
    """A text that two built loops share exactly when their blocks are the same.

    Every block's name, recorded parameters (the values its factory was
    called with, described without memory addresses), initial state and
    event times, and the loop's own record (its failures and lag). Two
    loops with the same signature make the same runs: a parameter whose
    two values give one signature does not act on the loop.
    """
    parts = []
    for sub in getattr(system, "syslist", ()):
        record = block_info(sub)
        if record is None:  # a foreign block: its name and signals only
            parts.append([sub.name, list(sub.input_labels), list(sub.output_labels)])
            continue
        params = {k: v for k, v in record.params.items() if k != "model"}
        parts.append([sub.name, describe_value(params), np.asarray(record.x0).tolist(),
                      list(record.events)])
    own = block_info(system)
    if own is not None:
        parts.append(describe_value({k: v for k, v in own.params.items()
                                     if k not in ("model", "iss")}))
    return json.dumps(parts, sort_keys=True, default=repr)


def _check_choices(choices):
    """``{keyword: {name: value}}`` for keywords of ``closed_loop``."""
    if choices is None:
        return {}
    keywords = set(inspect.signature(closed_loop).parameters) - {"model"}
    if not isinstance(choices, dict):
        raise TypeError(f"The 'choices' parameter of Loop must be a dict of closed_loop "
                        f"keywords to dicts of alternatives. Got {choices!r} instead.")
    out = {}
    for keyword, alternatives in choices.items():
        if keyword not in keywords:
            raise ValueError(f"The 'choices' parameter of Loop must name keywords of "
                             f"closed_loop ({', '.join(sorted(keywords))}). Got "
                             f"{keyword!r} instead.")
        if (not isinstance(alternatives, dict) or not alternatives
                or not all(isinstance(k, str) for k in alternatives)):
            raise TypeError(f"The alternatives of {keyword!r} in the 'choices' parameter "
                            f"of Loop must be a non-empty dict of names to values. Got "
                            f"{alternatives!r} instead.")
        out[keyword] = dict(alternatives)
    return out


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, StrictFeedbackModel):
        return value.describe()
    info = block_info(value) if hasattr(value, "nstates") else None
    if info is not None:
        return {"block": value.name, "factory": info.factory,
                "params": {str(k): _jsonable(v) for k, v in info.params.items()
                           if not k.startswith("_")}}
    return describe_value(value)  # a callable by module, name and code; no address
