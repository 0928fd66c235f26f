"""A closed loop's parameters by name, read from its blocks' declarations.

Every block of :func:`~hysteresis_ftc.systems.closed_loop` declares its
numeric parameters (:func:`hysteresis_ftc.declare._law.declared`), and every failure
pattern its fields (:func:`hysteresis_ftc.failures.failure_entries`). The
names a study varies are those declarations with the block's name in front:

* ``plant.a[0]``, ``controller.c[1]``, ``adaptation.Gamma`` (``Gamma * I``),
  ``adaptation.Gamma_k[2]`` (a diagonal entry), ``adaptation.k_hat0[0]``:
  the plant's, controller's and update laws' parameters, which are the
  keywords of ``closed_loop`` of the same names (``controller.Gamma`` is
  ``adaptation.Gamma``: one matrix serves both); with a controller block
  given to ``closed_loop``, its own parameters (a baseline's ``K``) rebuild
  the block, and ``adaptation.Gamma`` its ``Gamma`` when it has one;
* ``actuator<j>.<param>`` (``actuator1.chi1``, ``actuator2.thresholds[0]``):
  whatever the actuator declares, Bouc-Wen or not; ``actuators.<param>``
  sets a parameter of every actuator at once;
* ``failure<j>.<field>`` (``failure1.at``, ``failure2.value``,
  ``failure1.until``), indexed for a sequence (``failure1.at[1]``);
* ``lag.tau``: the time constant of every lag (``None``: no lag).

Nothing here lists a block's parameters: a new actuator model or failure
class brings its names with it.
"""

from __future__ import annotations

import re
from typing import Any

import control as ct

from ..declare import Param, block_info, declared, rebuild, record_of
from ..failures import failure_entries, with_failure_entry

__all__ = ["loop_parameters", "apply_parameters", "NAME"]

#: Blocks whose parameters are the ``closed_loop`` keywords of the same name.
_FORWARDED = ("plant", "adaptation", "controller")
_LAG = Param("tau", "Time constant of every actuator lag in seconds (None: no lag).",
             low=0.0, closed="neither")
#: ``block.param[index]``: the shape of a parameter name.
NAME = re.compile(r"^([A-Za-z_]\w*)\.([A-Za-z_]\w*)(\[\d+\])?$")


def _actuators(loop):
    return [s for s in loop.syslist if re.fullmatch(r"actuator\d+", s.name)]


def loop_parameters(loop: ct.InterconnectedSystem,
                    ) -> tuple[list[tuple[str, Any, Param]], dict[str, str]]:
    """The parameters of ``loop`` by name.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From :func:`~hysteresis_ftc.systems.closed_loop`.

    Returns
    -------
    entries : list of (name, value, Param)
        In a stable order: plant, update laws, controller, every actuator
        at once, each actuator, each failure, the lags. ``value`` is
        ``None`` where one value does not describe the parameter (a group
        whose members differ, a matrix that is not a multiple of ``I``, no
        lag).
    aliases : dict
        Other names of some entries (``controller.Gamma`` for
        ``adaptation.Gamma``).

    Examples
    --------
    >>> from hysteresis_ftc.systems import loop_parameters, paper
    >>> entries, aliases = loop_parameters(paper.closed_loop_case(3))
    >>> [(name, value) for name, value, _ in entries][:3]
    [('plant.a[0]', 2.0), ('plant.b[0]', 1.0), ('plant.b[1]', 1.0)]
    >>> [name for name, _, _ in entries if name.startswith("failure")]
    ['failure1.at', 'failure1.rho', 'failure2.at', 'failure2.value']
    >>> aliases["controller.Gamma"]
    'adaptation.Gamma'
    """
    blocks = {s.name: s for s in loop.syslist}
    entries: list[tuple[str, Any, Param]] = []
    aliases: dict[str, str] = {}
    owner: dict[str, str] = {}
    for bname in (b for b in _FORWARDED if b in blocks):
        for p, value in declared(blocks[bname]):
            for suffix, v in p.entries(value):
                name = f"{bname}.{p.name}{suffix}"
                if p.name in owner:
                    aliases[name] = f"{owner[p.name]}.{p.name}{suffix}"
                else:
                    entries.append((name, v, p))
        for p, _ in declared(blocks[bname]):
            owner.setdefault(p.name, bname)
    acts = _actuators(loop)
    per = [{p.name: (p, value) for p, value in declared(a)} for a in acts]
    factories = {getattr(block_info(a), "factory", None) for a in acts}
    if per and len(factories) == 1:
        for pname, (p, _) in per[0].items():
            if all(pname in d for d in per):
                values = [d[pname][1] for d in per]
                for k, (suffix, v) in enumerate(p.entries(values[0])):
                    same = all(p.entries(x)[k][1] == v for x in values)
                    entries.append((f"actuators.{pname}{suffix}", v if same else None, p))
    for a, d in zip(acts, per):
        for p, value in d.values():
            entries += [(f"{a.name}.{p.name}{suffix}", v, p) for suffix, v in p.entries(value)]
    for j in range(len(acts)):
        sw = blocks[f"failure{j + 1}"]
        entries += [(f"{sw.name}.{name}", v, p)
                    for name, v, p in failure_entries(record_of(sw).params["failure"])]
    entries.append(("lag.tau", record_of(loop).params["lag"], _LAG))
    return entries, aliases


def _split(name):
    block, attr, index = NAME.match(name).groups()
    return block, attr, index or ""


def apply_parameters(kwargs: dict[str, Any], loop: ct.InterconnectedSystem,
                     values: dict[str, Any], failures: Any = None) -> dict[str, Any]:
    """The keywords of ``closed_loop`` that build ``loop`` with ``values`` set.

    Parameters
    ----------
    kwargs : dict
        The keywords ``loop`` was built with.
    loop : control.InterconnectedSystem
        The loop they build (its blocks give every current value).
    values : dict
        Canonical parameter names (:func:`loop_parameters`) to values,
        applied group names first.
    failures : sequence, optional
        The failure patterns to change (default: those of ``loop``).

    Returns
    -------
    dict

    Raises
    ------
    KeyError
        For a failure field the actuator's failure does not have (its
        message names the failure).

    Examples
    --------
    >>> from hysteresis_ftc.systems import apply_parameters, paper
    >>> kwargs = dict(paper.TRUTH, **paper.PARAMETERS, failures=paper.failures(3))
    >>> loop = paper.closed_loop_case(3)
    >>> changed = apply_parameters(kwargs, loop, {"failure2.value": 30.0})
    >>> changed["failures"]
    [PartialLoss(at=6.0, rho=0.4), Stuck(at=3.0, value=30.0)]
    """
    kw = dict(kwargs)
    blocks = {s.name: s for s in loop.syslist}
    acts = _actuators(loop)
    changes: list[dict[str, Any]] = [{} for _ in acts]
    failures = list(record_of(loop).params["failures"] if failures is None
                    else failures)
    own_controller = kw.get("controller") is not None
    controller_changes: dict[str, Any] = {}
    current: dict[str, Any] = {}
    for name in sorted(values, key=lambda n: not n.startswith("actuators.")):
        value = values[name]
        block, attr, index = _split(name)
        if block == "lag":
            kw["lag"] = value
        elif block in _FORWARDED and not (block != "plant" and own_controller):
            p, base = next((p, v) for p, v in declared(blocks[block]) if p.name == attr)
            base = current.get(attr, base)
            current[attr] = kw[attr] = p.with_entry(base, index, value)
        elif block in _FORWARDED:  # the user's controller block and its update laws
            target = "controller" if any(p.name == attr for p, _ in
                                         declared(blocks["controller"])) else block
            p, base = next((p, v) for p, v in declared(blocks[target]) if p.name == attr)
            if target == "controller":
                base = controller_changes.get(attr, base)
                controller_changes[attr] = p.with_entry(base, index, value)
                if attr in kw:  # Gamma: the update laws' matrix is the block's own
                    kw[attr] = controller_changes[attr]
            else:
                base = current.get(attr, base)
                current[attr] = kw[attr] = p.with_entry(base, index, value)
        elif block.startswith("failure"):
            j = int(block[7:]) - 1
            try:
                failures[j] = with_failure_entry(failures[j], attr + index, value)
            except KeyError:
                raise KeyError(f"actuator {j + 1} has the failure {failures[j]!r}, "
                               f"without a field {attr + index!r}") from None
        else:
            targets = range(len(acts)) if block == "actuators" else [int(block[8:]) - 1]
            for j in targets:
                p, base = next((p, v) for p, v in declared(acts[j]) if p.name == attr)
                base = changes[j].get(attr, base)
                changes[j][attr] = p.with_entry(base, index, value)
    kw["failures"] = failures
    if controller_changes:
        kw["controller"] = rebuild(blocks["controller"], **controller_changes)
    if any(changes):
        kw["actuators"] = [rebuild(a, **c) if c else a for a, c in zip(acts, changes)]
    return kw
