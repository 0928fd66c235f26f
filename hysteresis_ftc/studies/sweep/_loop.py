"""Parameters of a closed loop by readable name, and the loop rebuilt per run.

A :class:`Loop` is what a study varies: a :class:`StrictFeedbackModel` and
the keywords of :func:`hysteresis_ftc.systems.closed_loop`, from which a
fresh closed loop is built for every run with some parameters replaced by
name. The names follow the blocks of the loop:

==============================  ==============================================
name                            closed_loop keyword it changes
==============================  ==============================================
``plant.a[i]``                  entry ``i`` of ``a`` (true parameters)
``plant.b[j]``                  entry ``j`` of ``b`` (true input gains)
``plant.x0[i]``, ``plant.xi0[i]``  initial plant state
``controller.c[i]``             design gain ``c_(i+1)`` of (6), (8)
``adaptation.Gamma``            ``Gamma = value * I`` of (12), in both the
                                controller and the update law
                                (``controller.Gamma`` is the same parameter)
``adaptation.Gamma[i]``         diagonal entry ``i`` of ``Gamma`` (q > 1)
``adaptation.Gamma_k``          ``Gamma_k = value * I`` of (13)
``adaptation.Gamma_k[i]``       diagonal entry ``i`` of ``Gamma_k``
``adaptation.a_hat0[i]``        initial estimate ``a_hat(0)``
``adaptation.k_hat0[i]``        initial estimate ``k_hat(0)``
``actuator<j>.<key>``           ``actuators[j-1][key]``, key among ``mu1``,
                                ``mu2``, ``chi1``, ``chi2``, ``L``, ``zeta0``
``actuators.<key>``             the same key of every actuator at once
``failure<j>.at``               instant of the failure of actuator ``j``
``failure<j>.value``            stuck value (a :class:`~hysteresis_ftc.failures.Stuck` failure)
``failure<j>.rho``              remaining effectiveness (a
                                :class:`~hysteresis_ftc.failures.PartialLoss`)
``lag.tau``                     time constant of the actuator lags
                                (``None``: exact command derivative)
``gain``                        reading of the high-gain function:
                                ``"bounded"``, ``"literal"``,
                                ``"polynomial"``, ``"constant"``
``gain.k``, ``gain.p``, ``gain.g``  the parameter of that reading
                                (``k`` of bounded and literal, ``p`` of
                                polynomial, ``g`` of constant)
``case``                        the paper's failure case 1, 2 or 3 (loops
                                made with :meth:`Loop.paper` only)
==============================  ==============================================

Signal indices start at 0 (``plant.a[0]``), block numbers at 1
(``actuator1``), as in :func:`~hysteresis_ftc.systems.closed_loop`.
:meth:`Loop.names` lists the names a given loop accepts, and
:meth:`Loop.check` validates a set of runs before any of them starts,
with the block factories' own validation.
"""

from __future__ import annotations

import copy
import inspect
import math
import numbers
import re
import uuid

import numpy as np

from ... import gains as _gains
from ..._meta import block_info
from ..._model import StrictFeedbackModel
from ...failures import PartialLoss, Stuck
from ...systems import closed_loop
from ...systems import paper as _paper
from ._provenance import describe_value

__all__ = ["Loop", "ParameterError"]

_ACT_KEYS = ("mu1", "mu2", "chi1", "chi2", "L", "zeta0")
_GAIN_PARAMS = {"bounded": "k", "literal": "k", "polynomial": "p", "constant": "g"}
_NAME_RE = re.compile(r"^([A-Za-z_]\w*)(?:\.([A-Za-z_]\w*))?(?:\[(\d+)\])?$")


class ParameterError(ValueError):
    """A parameter name or value that the loop cannot take."""


def _is_real(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _gain_spec(gain):
    """``(kind, kwargs, object)`` for a gain given by name, dict or HighGain."""
    if isinstance(gain, _gains.HighGain):
        return gain.name, {}, gain
    if isinstance(gain, str):
        if gain not in _GAIN_PARAMS:
            raise ParameterError(
                f"The 'gain' parameter must be one of {sorted(_GAIN_PARAMS)}. "
                f"Got {gain!r} instead.")
        return gain, {}, None
    if isinstance(gain, dict) and set(gain) <= {"name", *_GAIN_PARAMS.values()}:
        kind = gain.get("name", "bounded")
        kw = {k: v for k, v in gain.items() if k != "name"}
        return _gain_spec(kind)[0], kw, None
    raise ParameterError(
        "The 'gain' parameter must be a HighGain, one of "
        f"{sorted(_GAIN_PARAMS)}, or a dict {{'name': ..., 'k'|'p'|'g': ...}}. "
        f"Got {gain!r} instead.")


def _gain_default(kind):
    factory = getattr(_gains, kind)
    param = _GAIN_PARAMS[kind]
    return inspect.signature(factory).parameters[param].default


class Loop:
    """A closed loop described by its keywords, rebuilt with parameters by name.

    Parameters
    ----------
    model : StrictFeedbackModel
        The plant class the controller is designed for.
    **kwargs
        Keywords of :func:`hysteresis_ftc.systems.closed_loop` (``a``,
        ``c``, ``Gamma``, ``actuators``, ``failures``, ``lag``, ``gain``,
        ...). ``gain`` may also be a dict ``{"name": "polynomial", "p": 3}``.

    Notes
    -----
    Use :meth:`paper` for the paper's Section 5 loop. A loop pickles
    without its compiled blocks, so it can be sent to worker processes; the
    paper's loop pickles by reference to :func:`hysteresis_ftc.systems.paper.model`
    so that each worker designs the controller once.

    Examples
    --------
    >>> from hysteresis_ftc.studies.sweep import Loop
    >>> loop = Loop.paper(3)
    >>> "actuator1.chi1" in loop.names() and "failure2.value" in loop.names()
    True
    >>> loop.nominal("failure1.rho"), loop.nominal("adaptation.Gamma")
    (0.4, 0.0005)
    """

    def __init__(self, model, **kwargs):
        if not isinstance(model, StrictFeedbackModel):
            raise TypeError("The 'model' parameter of Loop must be a "
                            f"StrictFeedbackModel. Got {model!r} instead.")
        self.model = model
        self._paper_case = None
        self.kwargs = dict(kwargs)
        self._fixed = {}
        self.token = uuid.uuid4().hex
        self._base = None
        self._names = None
        self._init_base()

    # ------------------------------------------------------------------ build
    @classmethod
    def paper(cls, case, *, gain="bounded", **overrides):
        """The loop of the paper's Case ``case`` with the values (26).

        Parameters
        ----------
        case : {1, 2, 3}
        gain : str, dict or HighGain, default="bounded"
        **overrides
            Keywords of :func:`~hysteresis_ftc.systems.closed_loop` replacing
            the paper's values.
        """
        if case not in _paper.CASES:
            raise ParameterError(f"The 'case' parameter of Loop.paper must be one of "
                                 f"{sorted(_paper.CASES)}. Got {case!r} instead.")
        kwargs = dict(_paper.TRUTH, **_paper.PARAMETERS,
                      failures=_paper.failures(case), gain=gain,
                      name=f"paper_case{case}")
        kwargs.update(overrides)
        loop = cls(_paper.model(), **kwargs)
        loop._paper_case = (case, gain, dict(overrides))
        loop.token = f"paper-{case}-{gain!r}-{overrides!r}"
        return loop

    def _init_base(self):
        kw = dict(self.kwargs)
        kind, gkw, gobj = _gain_spec(kw.pop("gain", "bounded"))
        self._gain = (kind, gkw, gobj)
        system = closed_loop(self.model, gain=self._build_gain(kind, gkw, gobj), **kw)
        blocks = {s.name: block_info(s)["params"] for s in system.syslist}
        m = self.model.m
        base = dict(kw)
        pl = blocks["plant"]
        for key in ("a", "b", "x0", "xi0"):
            base[key] = np.array(pl[key], dtype=float)
        base["c"] = np.array(blocks["controller"]["c"], dtype=float)
        ad = blocks["adaptation"]
        for key in ("Gamma", "Gamma_k"):
            base[key] = np.array(ad[key], dtype=float)
        for key in ("a_hat0", "k_hat0"):
            base[key] = np.array(ad[key], dtype=float)
        base["actuators"] = [{k: blocks[f"actuator{j + 1}"][k] for k in _ACT_KEYS}
                             for j in range(m)]
        base["failures"] = [blocks[f"failure{j + 1}"]["failure"] for j in range(m)]
        base["lag"] = block_info(system)["params"]["lag"]
        self._base = base

    @staticmethod
    def _build_gain(kind, gkw, gobj):
        if gobj is not None and not gkw:
            return gobj
        return getattr(_gains, kind)(**gkw)

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_names"] = None
        if self._paper_case is not None:
            state["model"] = None
            state["kwargs"] = None
            state["_base"] = None
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if self._paper_case is not None:
            case, gain, overrides = self._paper_case
            fresh = Loop.paper(case, gain=gain, **overrides)
            self.model, self.kwargs, self._base = fresh.model, fresh.kwargs, fresh._base

    # ------------------------------------------------------------------ names
    def names(self):
        """The parameter names this loop accepts, in a stable order."""
        if self._names is not None:
            return list(self._names)
        b, model = self._base, self.model
        out = []
        out += [f"plant.a[{i}]" for i in range(model.q)]
        out += [f"plant.b[{j}]" for j in range(model.m)]
        out += [f"plant.x0[{i}]" for i in range(model.rho)]
        out += [f"plant.xi0[{i}]" for i in range(model.nz)]
        out += [f"controller.c[{i}]" for i in range(model.rho)]
        for key in ("Gamma", "Gamma_k"):
            out.append(f"adaptation.{key}")
            size = b[key].shape[0]
            if size > 1:
                out += [f"adaptation.{key}[{i}]" for i in range(size)]
        out += [f"adaptation.a_hat0[{i}]" for i in range(model.q)]
        out += [f"adaptation.k_hat0[{i}]" for i in range(model.m + 1)]
        out += [f"actuators.{k}" for k in _ACT_KEYS]
        for j in range(model.m):
            out += [f"actuator{j + 1}.{k}" for k in _ACT_KEYS]
        for j, f in enumerate(b["failures"]):
            if isinstance(f, Stuck):
                out += [f"failure{j + 1}.at", f"failure{j + 1}.value"]
            elif isinstance(f, PartialLoss):
                out += [f"failure{j + 1}.at", f"failure{j + 1}.rho"]
        out += ["lag.tau", "gain", "gain.k", "gain.p", "gain.g"]
        if self._paper_case is not None:
            out.append("case")
        self._names = tuple(out)
        return list(out)

    def _canonical(self, name):
        if not isinstance(name, str):
            raise ParameterError(f"A parameter name must be a string. Got {name!r} "
                                 f"instead. {self._valid_message()}")
        if name.startswith("controller.Gamma"):
            name = "adaptation." + name[len("controller."):]
        if name not in self.names():
            hint = ""
            mm = re.match(r"^failure(\d+)\.", name)
            if mm and f"failure{mm.group(1)}" in {f"failure{j + 1}" for j in range(self.model.m)}:
                hint = (f" (failure{mm.group(1)} of this loop is "
                        f"{self._base['failures'][int(mm.group(1)) - 1]!r})")
            raise ParameterError(f"Unknown parameter name {name!r}{hint}. "
                                 f"{self._valid_message()}")
        return name

    def _valid_message(self):
        return "Valid names: " + ", ".join(self.names()) + "."

    def canonical(self, name):
        """The canonical spelling of ``name``; raises :class:`ParameterError` if unknown."""
        return self._canonical(name)

    # ---------------------------------------------------------------- values
    def nominal(self, name):
        """The value of parameter ``name`` in this loop (``None`` if it has none)."""
        name = self._canonical(name)
        if name in self._fixed:
            return self._fixed[name]
        b = self._base
        block, attr, idx = _NAME_RE.match(name).groups()
        idx = None if idx is None else int(idx)
        if block == "plant":
            return float(b[attr][idx])
        if block == "controller":
            return float(b["c"][idx])
        if block == "adaptation":
            arr = b[attr]
            if attr in ("Gamma", "Gamma_k"):
                if idx is not None:
                    return float(arr[idx, idx])
                d = np.diag(arr)
                if np.allclose(arr, d[0] * np.eye(arr.shape[0]), rtol=0, atol=0):
                    return float(d[0])
                return None
            return float(arr[idx])
        if block == "actuators":
            vals = {a[attr] for a in b["actuators"]}
            return float(vals.pop()) if len(vals) == 1 else None
        if block.startswith("actuator"):
            return float(b["actuators"][int(block[8:]) - 1][attr])
        if block.startswith("failure"):
            return float(getattr(b["failures"][int(block[7:]) - 1], attr))
        if block == "lag":
            return b["lag"]
        if block == "case":
            return self._paper_case[0]
        if block == "gain":
            kind, gkw, _ = self._gain
            if attr is None:
                return kind
            if _GAIN_PARAMS[kind] != attr:
                return None
            return float(gkw.get(attr, _gain_default(kind)))
        raise AssertionError(name)  # pragma: no cover

    def _check_type(self, name, value):
        if name == "case":
            if value not in _paper.CASES or isinstance(value, bool):
                raise ParameterError(f"Parameter 'case' must be one of "
                                     f"{sorted(_paper.CASES)}. Got {value!r} instead.")
            return int(value)
        if name == "gain":
            if not isinstance(value, str) or value not in _GAIN_PARAMS:
                raise ParameterError(
                    f"Parameter 'gain' must be one of {sorted(_GAIN_PARAMS)}. "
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

    def fix(self, values):
        """A copy of this loop with ``values`` (name -> value) as its own values.

        Fixed values apply before a run's values, are not columns of a
        study's table, and count as the loop's values for :meth:`nominal`.
        """
        values = dict(values or {})
        fixed = dict(self._fixed)
        for name, value in values.items():
            cname = self._canonical(name)
            fixed[cname] = self._check_type(cname, value)
        new = copy.copy(self)
        new._fixed = fixed
        # workers cache loops by token: a fixed loop is another loop
        new.token = f"{self.token.split('|fix=')[0]}|fix={sorted(fixed.items())!r}"
        new.build({})
        return new

    @property
    def fixed(self):
        """The values set with :meth:`fix`."""
        return dict(self._fixed)

    def closed_loop_kwargs(self, values=None):
        """The keywords of :func:`closed_loop` with ``values`` (name -> value) applied."""
        given = {}
        for name, value in dict(values or {}).items():
            cname = self._canonical(name)
            if cname in given:
                raise ParameterError(f"Parameter {cname!r} is given twice "
                                     f"(as {name!r} too).")
            given[cname] = self._check_type(cname, value)
        canon = {**self._fixed, **given}
        kw = copy.deepcopy({k: v for k, v in self._base.items()
                            if k not in ("eta", "d", "reference", "model")})
        for k in ("eta", "d", "reference"):
            if k in self._base:
                kw[k] = self._base[k]
        kind, gkw, gobj = self._gain
        gkw = dict(gkw)
        # group settings first, then specific ones
        order = sorted(canon, key=lambda n: (not (n.startswith("actuators.") or n == "gain"
                                                  or n in ("adaptation.Gamma",
                                                           "adaptation.Gamma_k")), n))
        fail_kw = {}
        if "case" in canon:
            kw["failures"] = _paper.failures(canon["case"])
            if "name" not in self._paper_case[2]:  # label the run by its case
                kw["name"] = f"paper_case{canon['case']}"
        for name in order:
            value = canon[name]
            if name == "case":
                continue
            block, attr, idx = _NAME_RE.match(name).groups()
            idx = None if idx is None else int(idx)
            if block in ("plant", "controller"):
                key = "c" if block == "controller" else attr
                kw[key] = np.array(kw[key], dtype=float)
                kw[key][idx] = value
            elif block == "adaptation":
                if attr in ("Gamma", "Gamma_k"):
                    arr = np.array(kw[attr], dtype=float)
                    if idx is None:
                        arr = value * np.eye(arr.shape[0])
                    else:
                        arr[idx, idx] = value
                    kw[attr] = arr
                else:
                    kw[attr] = np.array(kw[attr], dtype=float)
                    kw[attr][idx] = value
            elif block == "actuators":
                for a in kw["actuators"]:
                    a[attr] = value
            elif block.startswith("actuator"):
                kw["actuators"][int(block[8:]) - 1][attr] = value
            elif block.startswith("failure"):
                fail_kw.setdefault(int(block[7:]) - 1, {})[attr] = value
            elif block == "lag":
                kw["lag"] = value
            elif block == "gain":
                if attr is None:
                    if value != kind:
                        kind, gkw, gobj = value, {}, None
                else:
                    gkw[attr] = value
                    gobj = None
        for j, changes in fail_kw.items():
            f = kw["failures"][j]
            if f is None:
                bad = ", ".join(f"'failure{j + 1}.{k}'" for k in changes)
                raise ParameterError(f"Parameter {bad} does not apply: actuator {j + 1} "
                                     f"does not fail in Case {canon.get('case')}.")
            if (isinstance(f, Stuck) and "rho" in changes) or (
                    isinstance(f, PartialLoss) and "value" in changes):
                bad = ", ".join(f"'failure{j + 1}.{k}'" for k in changes)
                raise ParameterError(f"Parameter {bad} does not apply to the failure "
                                     f"{f!r} of actuator {j + 1}.")
            fields = {"at": f.at, **({"value": f.value} if isinstance(f, Stuck)
                                     else {"rho": f.rho}), **changes}
            try:
                kw["failures"][j] = type(f)(**fields)
            except (TypeError, ValueError) as exc:
                bad = ", ".join(f"'failure{j + 1}.{k}' = {v!r}" for k, v in changes.items())
                raise ParameterError(f"Parameter {bad} is out of its domain: {exc}") from exc
        for attr in set(gkw) - {_GAIN_PARAMS[kind]}:
            raise ParameterError(
                f"Parameter 'gain.{attr}' does not apply to the {kind!r} gain, whose "
                f"parameter is 'gain.{_GAIN_PARAMS[kind]}'.")
        kw["gain"] = self._build_gain_checked(kind, gkw, gobj)
        return kw

    def _build_gain_checked(self, kind, gkw, gobj):
        try:
            return self._build_gain(kind, gkw, gobj)
        except (TypeError, ValueError) as exc:
            bad = ", ".join(f"'gain.{k}' = {v!r}" for k, v in gkw.items())
            raise ParameterError(f"Parameter {bad} is out of its domain: {exc}") from exc

    def build(self, values=None):
        """A fresh closed loop with ``values`` (a dict name -> value) applied.

        Raises
        ------
        ParameterError
            For an unknown name (the message lists the valid ones) or a
            value outside the domain of its block (the message carries the
            block factory's own).
        """
        kw = self.closed_loop_kwargs(values)
        try:
            return closed_loop(self.model, **kw)
        except (TypeError, ValueError) as exc:
            shown = ", ".join(f"{k!r} = {v!r}"
                              for k, v in {**self._fixed, **(values or {})}.items())
            raise ParameterError(f"The loop cannot be built with {shown or 'its own values'}: "
                                 f"{exc}") from exc

    def failure_times(self, values=None):
        """``{j: at}`` for each failing actuator ``j`` (0-based) after ``values``."""
        values = {**self._fixed, **dict(values or {})}
        out = {}
        failures = self._base["failures"]
        if "case" in values:
            failures = _paper.failures(values["case"])
        for j, f in enumerate(failures):
            if f is None:
                continue
            key = f"failure{j + 1}.at"
            out[j] = float(values.get(key, f.at))
        return out

    def check(self, runs, *, max_builds=64):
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
        names = sorted({n for r in runs for n in r})
        for n in names:
            self._canonical(n)
        for r in runs:
            for n, v in r.items():
                self._check_type(self._canonical(n), v)
        distinct = {tuple(sorted((k, _key(v)) for k, v in r.items())): r for r in runs}
        if len(distinct) <= max_builds:
            candidates = list(distinct.values())
        else:
            candidates = _extremes(runs, names)
        for r in candidates:
            self.build(r)

    def describe(self):
        """A JSON-ready description of the loop, for the saved specification."""
        if self._paper_case is not None:
            case, gain, overrides = self._paper_case
            out = {"case": case, "gain": _jsonable(gain)}
            if overrides:
                out["overrides"] = {k: _jsonable(v) for k, v in overrides.items()}
        else:
            out = {"model": self.model.describe(),
                   "kwargs": {k: _jsonable(v) for k, v in self.kwargs.items()}}
        if self._fixed:
            out["set"] = {k: _jsonable(v) for k, v in self._fixed.items()}
        return out

    def __repr__(self):
        if self._paper_case is not None:
            case, gain, overrides = self._paper_case
            extra = "".join(f", {k}={v!r}" for k, v in overrides.items())
            text = f"Loop.paper({case}, gain={gain!r}{extra})"
        else:
            text = f"Loop({self.model!r}, ...)"
        return text + (f".fix({self._fixed!r})" if self._fixed else "")


def _key(v):
    return repr(v)


def _extremes(runs, names):
    """The runs that hold each parameter's smallest and largest value (or each
    distinct value of a non-numeric one): real runs, so no combination is
    probed that the study would not make."""
    picks = {}
    for n in names:
        having = [(i, r[n]) for i, r in enumerate(runs) if n in r]
        if all(_is_real(v) for _, v in having):
            picks[min(having, key=lambda p: p[1])[0]] = None
            picks[max(having, key=lambda p: p[1])[0]] = None
        else:
            first = {}
            for i, v in having:
                first.setdefault(_key(v), i)
            picks.update(dict.fromkeys(first.values()))
    return [runs[i] for i in picks]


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
    return describe_value(value)  # a callable by module, name and code; no address

