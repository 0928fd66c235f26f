"""The closed loop of the paper, wired by signal name, with any actuators."""

from __future__ import annotations

import functools
import inspect
import warnings
from typing import TYPE_CHECKING, Any

import control as ct
import numpy as np
import sympy as sp

from .. import blocks
from ..declare import (
    as_caller,
    attach,
    block_info,
    check_name,
    check_real,
    check_spd,
    discontinuous_blocks,
    fail,
)
from ..design import StrictFeedbackModel, require_known_signs
from ..failures import check_assumption_2, check_failure

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Sequence

    from numpy.typing import ArrayLike

    from ..failures import Failure
    from ..gains import HighGain
    from ..iss import ISSReport

__all__ = ["closed_loop", "actuator_block"]

_CALLER = "closed_loop"


def closed_loop(model: StrictFeedbackModel, *, a: ArrayLike | None = None,
                b: ArrayLike | None = None, eta: Any = None, d: Any = None,
                x0: ArrayLike | None = None, xi0: ArrayLike | None = None,
                reference: sp.Expr | None = None,
                controller: ct.NonlinearIOSystem | None = None, c: ArrayLike | None = None,
                gain: HighGain | str | None = None, Gamma: ArrayLike | None = None,
                Gamma_k: ArrayLike = 1.0, a_hat0: ArrayLike | None = None,
                k_hat0: ArrayLike | None = None,
                actuators: (dict[str, Any] | ct.NonlinearIOSystem
                            | Sequence[dict[str, Any] | ct.NonlinearIOSystem] | None) = None,
                failures: Sequence[Failure | Sequence[Failure] | None] | None = None,
                lag: float | None = None, iss: str | ISSReport = "warn",
                name: str = "closed_loop",
                plant: ct.NonlinearIOSystem | None = None) -> ct.InterconnectedSystem:
    """Wire plant, actuators, failure switches, controller and update laws.

    The blocks, named as in the interconnection: ``reference`` gives
    ``y_r`` and its rates to ``controller``, whose commands ``uc[j]`` (with
    their rates) drive ``actuator<j>`` (Bouc-Wen (2) by default, or any
    actuator block), whose output ``v`` passes the failure switch
    ``failure<j>`` (3) to the ``plant``; the plant's state is fed back to
    the controller and to ``adaptation``, the update laws (12)-(13), which
    exchange ``z``, ``tau``, ``omega`` and the estimates with the
    controller. There is one actuator and one failure switch per input,
    ``j = 1 .. m``, and one ``lag<j>`` in front of each actuator when
    ``lag`` is given. Connections are made by signal name with
    :func:`control.interconnect` (``check_unused`` on).

    .. image:: /_static/figures/closed_loop.svg
       :alt: The closed loop: reference, controller, actuator j, failure j,
             plant, the state fed back to the controller and the update laws.

    Parameters
    ----------
    model : StrictFeedbackModel
    a, b, eta, d, x0, xi0
        The plant's truth and initial state; see :func:`~hysteresis_ftc.blocks.plant`.
        Refused with ``plant`` (they belong to the plant block).
    reference : sympy expression of model.t, default sin(3 t)
        The reference :math:`y_r`, by default :math:`\\sin 3t` as in the
        paper's Section 5.
    controller : control.NonlinearIOSystem or None, default=None
        ``None`` builds the paper's controller,
        :func:`~hysteresis_ftc.blocks.backstepping_controller`, from ``c``, ``gain`` and
        ``Gamma``. A block is used as it is (a baseline of
        :mod:`hysteresis_ftc.blocks`, or a user's own): named
        ``controller``, reading any of the signals the paper's controller
        reads (``x[i]``, ``xi[i]``, ``yr[k]``, their rates, and the
        estimates ``a_hat[i]``, ``k_hat[i]`` with their rates if it adapts)
        and giving ``uc[j]`` and ``uc_dot[j]``. The update laws (12)-(13) are
        wired only when it also gives ``tau[i]``, ``omega[i]`` and ``z[i]``;
        their ``Gamma`` is the block's own when it records one. ``c`` and
        ``gain`` belong to the block's factory then and are refused here.
    c, gain
        Controller gains and high-gain function of the paper's controller;
        see :func:`~hysteresis_ftc.blocks.backstepping_controller` (``gain`` defaults to
        ``"bounded"``). One float ``c`` is used for every step (``c=5`` is
        ``c=[5] * rho``).
    Gamma, Gamma_k, a_hat0, k_hat0
        Adaptation gains and initial estimates; see
        :func:`~hysteresis_ftc.blocks.adaptive_laws` (``Gamma`` defaults to 1). ``Gamma``
        goes to both the update law and the controller's tuning functions.
    actuators : dict, block, or sequence of m dicts or blocks, default=paper's
        A dict is the keyword arguments of :func:`~hysteresis_ftc.blocks.bouc_wen_actuator`
        (``mu1``, ``mu2``, ``chi1``, ``chi2``, ``L``, ``zeta0``; by default all
        1 with ``chi2 = 0``), one for all actuators or one per actuator. A
        block is any actuator: one of :mod:`hysteresis_ftc.blocks` (for
        example :func:`~hysteresis_ftc.blocks.prandtl_ishlinskii_actuator`), a user's
        :func:`~hysteresis_ftc.blocks.equations_block`, or a :func:`control.nlsys` (which runs on
        the ``"python"`` back end), named ``actuator<j>``, with input ``uc``
        (and ``uc_dot`` when its law needs the command rate: it is
        connected only then) and output ``v``. Dicts and blocks may be
        mixed; see :func:`actuator_block`.
    failures : sequence of m failure patterns, default=all healthy
        The failure pattern of each actuator: ``None``, a failure of
        :mod:`hysteresis_ftc.failures`, or a list of them sorted by ``at``.
        At most ``m - 1`` may be stuck at any instant (Assumption 2).
    lag : float > 0 or None, default=None
        Time constant of a first-order lag between each command and its
        actuator. ``None`` drives the actuators with the exact command
        derivative (Theory, item 5).
    iss : {"warn", "full", "off"} or hysteresis_ftc.iss.ISSReport, default="warn"
        Check of Assumption 4 when the model has zero dynamics, at the
        plant's true ``a``: ``"warn"`` runs :func:`hysteresis_ftc.iss.budgeted_check`
        (exact linearisation and interval contraction, tens of milliseconds,
        then, when they prove only local ISS and cvxpy is installed, the SOS
        layer for at most 2 s; cached per model and ``a``), ``"full"``
        :func:`hysteresis_ftc.iss.check_zero_dynamics` (adds the SOS
        certificate and falsification), both around the zero dynamics' own
        equilibrium at ``x = 0`` (the origin, or the exact root sympy finds
        when the field has an offset); a report is used as given. An
        :class:`hysteresis_ftc.iss.ISSWarning` saying whether ISS is refuted
        or unproved is issued unless the verdict is ``"ISS"``; the report is kept in
        ``block_info(loop).params["iss"]``.
    name : str, default="closed_loop"
    plant : control.NonlinearIOSystem or None, default=None
        The plant block, when it is not :func:`~hysteresis_ftc.blocks.plant` of ``model``:
        a plant modelled elsewhere, for example a Model Exchange FMU
        (:func:`~hysteresis_ftc.blocks.fmu_block`), which the controller designed from
        ``model`` then controls ("design on the reduced model, verify on
        the detailed one"). Named ``plant``, with the plant's ports: inputs
        exactly ``u[0] .. u[m-1]``, outputs ``x[i]`` (``i < rho``), ``y``,
        ``x_dot[i]``, and ``xi[i]``, ``xi_dot[i]`` (``i < nz``) for zero
        dynamics; other outputs are left unread. Assumption 4 is not
        checked for it (its parameters are not the model's ``a``) unless
        ``iss`` is a report.

    Returns
    -------
    control.InterconnectedSystem
        No inputs. Outputs ``y``, ``y_r``, ``e = y - y_r``, ``x[i]``,
        ``xi[i]``, ``u[j]`` (actuator outputs after failure), ``v[j]``
        (hysteresis outputs), ``uc[j]``, ``uc_dot[j]``, ``a_hat[i]``,
        ``k_hat[i]``, ``z[i]``, ``alpha_rho``, ``tau[i]``, ``omega[i]`` (the
        last six when the controller and the update laws give them), and
        ``funnel``, the half-width ``rho(t)`` of a prescribed-performance
        controller's funnel.
        Signal indices start at 0; block numbers (``actuator1``) at 1.
        Initial values are recorded per block; see
        :func:`~hysteresis_ftc.initial_state`. A controller with filter states
        starts them at the values its design gives at the loop's initial point
        (a filter at the virtual control it filters).

    Raises
    ------
    ValueError
        If more than ``m - 1`` actuators are stuck at once (Assumption 2),
        or for any parameter outside its domain.

    See Also
    --------
    hysteresis_ftc.systems.paper.closed_loop_case : the paper's loops.
    hysteresis_ftc.simulate : integrates the loop across its failures.

    Examples
    --------
    Two Bouc-Wen actuators, the first stuck at 1 from :math:`t = 2` s:

    >>> import sympy as sp
    >>> import hysteresis_ftc as hf
    >>> from hysteresis_ftc.failures import Stuck
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> model = hf.StrictFeedbackModel(x=[x1, x2], phi=[x1**2, 0],
    ...                                beta=[1, 1 + x1**2], b_sign=[1, 1])
    >>> loop = hf.systems.closed_loop(model, a=[0.5], c=[5, 5],
    ...                               failures=[Stuck(at=2.0, value=1.0), None])
    >>> loop.output_labels[:5]
    ['y', 'y_r', 'e', 'x[0]', 'x[1]']
    >>> sorted(block.name for block in loop.syslist)[:4]
    ['actuator1', 'actuator2', 'adaptation', 'controller']
    """
    if not isinstance(model, StrictFeedbackModel):
        fail(_CALLER, "model", "a StrictFeedbackModel", model, TypeError)
    name = check_name(_CALLER, name)
    failures = _failure_patterns(failures, model.m)
    if lag is not None:
        lag = check_real(_CALLER, "lag", lag, low=0.0, closed="neither")
    iss = _check_iss_option(iss)
    actuator_blocks = _actuator_blocks(actuators, model.m)
    with as_caller(_CALLER, _OWN_NAMES):
        if plant is None:
            sys_plant = blocks.plant(model, a=a, b=b, eta=eta, d=d, x0=x0, xi0=xi0)
        else:
            sys_plant = _plant_block(model, plant, dict(a=a, b=b, eta=eta, d=d, x0=x0,
                                                        xi0=xi0))
        given = dict(Gamma=Gamma, a_hat0=a_hat0, k_hat0=k_hat0)
        ctrl, Gamma = _controller(model, controller, c, gain, Gamma)
        _check_simulable(ctrl, actuator_blocks, lag)
        syslist = [sys_plant, ctrl]
        if adapts(ctrl, model):
            syslist.append(blocks.adaptive_laws(model, Gamma=Gamma, Gamma_k=Gamma_k,
                                                a_hat0=a_hat0, k_hat0=k_hat0))
        else:
            _refuse_update_law_keywords(given)
    with as_caller(_CALLER, {"expr": "reference"}):
        syslist.insert(1, blocks.reference(
            sp.sin(3 * model.t) if reference is None else reference,
            order=model.rho + 1, t=model.t))
    iss_report = _assumption_4(model, sys_plant, iss)
    connections = _core_connections(model, ctrl, adapts(ctrl, model))
    for j, (act, failure) in enumerate(zip(actuator_blocks, failures)):
        sw = blocks.failure_switch(name=f"failure{j + 1}", failure=failure)
        syslist += [act, sw]
        if lag is not None:
            syslist.append(blocks.actuator_lag(name=f"lag{j + 1}", tau=lag))
        connections += _actuator_connections(j, act, lag is not None)
    outlist, outputs = _loop_outputs(model, syslist)
    loop = ct.interconnect(syslist, connections=connections, inplist=[],
                           outlist=outlist, outputs=outputs, name=name,
                           check_unused=True, ignore_outputs=_extra_outputs(syslist))
    x0_all = np.concatenate([_controller_start(s, syslist) if s is ctrl else _initial(s)
                             for s in syslist])
    events = sorted({e for s in syslist for e in _events(s)})
    return attach(loop, factory="closed_loop", x0=x0_all, events=events,
                  params=dict(model=model, failures=failures, lag=lag, iss=iss_report))


def _plant_block(model, plant, truth):
    """A plant block given to closed_loop, checked against the plant's ports."""
    if not isinstance(plant, ct.NonlinearIOSystem):
        fail(_CALLER, "plant", "None or a control.NonlinearIOSystem (for example "
             "blocks.fmu_block)", plant, TypeError)
    for key, value in truth.items():
        if value is not None:
            fail(_CALLER, key, "None with a plant block (it belongs to the block)", value)
    if plant.name != "plant":
        fail(_CALLER, "plant", "a block named 'plant'", f"a block named {plant.name!r}")
    inputs = [f"u[{j}]" for j in range(model.m)]
    outputs = ([f"x[{i}]" for i in range(model.rho)] + ["y"]
               + [f"x_dot[{i}]" for i in range(model.rho)]
               + [f"xi[{i}]" for i in range(model.nz)]
               + [f"xi_dot[{i}]" for i in range(model.nz)])
    missing = [s for s in outputs if s not in plant.output_labels]
    if sorted(plant.input_labels) != sorted(inputs) or missing:
        fail(_CALLER, "plant", f"a block with the plant's ports: inputs exactly {inputs} "
             f"and outputs {outputs} (it has inputs {list(plant.input_labels)}; missing "
             f"outputs: {missing or 'none'})", plant)
    return plant


def _initial(block):
    info = block_info(block)
    return info.x0 if info is not None else np.zeros(block.nstates)


def _controller_start(ctrl, syslist):
    """The controller's initial state, from the initial values of what it reads.

    A controller with states of its own (the filters of the filtered
    designs) records ``start(values)`` (see
    :func:`~hysteresis_ftc.blocks.controllers._design_block.controller_block`):
    its initial state from the initial plant state, estimates and reference
    by name; it may also refuse the loop's initial point (a funnel that does
    not hold the initial error), with the house error naming its parameter.
    """
    record = block_info(ctrl)
    start = None if record is None else record.params.get("_start")
    if start is None:
        return _initial(ctrl)
    values = {}
    for block in syslist:
        if block.name in ("plant", "adaptation"):
            values.update(zip(block.state_labels, _initial(block)))
        elif block.name == "reference":
            values.update(zip(block.output_labels,
                              np.asarray(block.output(0.0, [], []), dtype=float)))
    return np.asarray(start(values), dtype=float)


def _events(block):
    info = block_info(block)
    return info.events if info is not None else ()


def _failure_patterns(failures, m):
    """The failure pattern of each actuator, checked, with Assumption 2."""
    if failures is None:
        return [None] * m
    if not isinstance(failures, (list, tuple)) or len(failures) != m:
        fail(_CALLER, "failures", f"a sequence of m = {m} entries (None, a failure or "
             "a list of failures)", failures,
             TypeError if not isinstance(failures, (list, tuple)) else ValueError)
    patterns = [check_failure(_CALLER, f"failures[{j}]", f) for j, f in enumerate(failures)]
    check_assumption_2(_CALLER, "failures", patterns)
    return patterns


def actuator_block(spec: dict[str, Any] | ct.NonlinearIOSystem | None, j: int, *,
                   caller: str = _CALLER, name: str = "actuators") -> ct.NonlinearIOSystem:
    """The block of actuator ``j`` (0-based) from a dict or a block.

    Parameters
    ----------
    spec : dict, control.NonlinearIOSystem or None
        A dict is the keywords of :func:`~hysteresis_ftc.blocks.bouc_wen_actuator` (``None``
        its defaults); a block must be named ``actuator<j + 1>``, read
        ``uc`` (and, if its law needs the command rate, ``uc_dot``) and
        give ``v``.
    j : int
        The actuator's index, from 0.
    caller, name : str
        The function and parameter named in messages.

    Returns
    -------
    control.NonlinearIOSystem

    Raises
    ------
    TypeError, ValueError
        Naming ``name`` and what is wrong.

    Examples
    --------
    >>> from hysteresis_ftc import blocks
    >>> from hysteresis_ftc.systems import actuator_block
    >>> block = actuator_block({"chi1": 2.0}, 0)  # Bouc-Wen keywords
    >>> block.name, block.input_labels, block.output_labels
    ('actuator1', ['uc', 'uc_dot'], ['v'])
    >>> actuator_block(blocks.bouc_wen_actuator(name="actuator2"), 1).name
    'actuator2'
    """
    label = f"actuator{j + 1}"
    if spec is None:
        spec = {}
    if isinstance(spec, dict):
        keys = [p.name for p in blocks.bouc_wen_actuator.declared_params]
        unknown = set(spec) - set(keys)
        if unknown:
            fail(caller, name, f"dicts with keys among {sorted(keys)} (unknown: "
                 f"{sorted(unknown)}), or actuator blocks", spec)
        with as_caller(caller, {k: f"{name}[{j}][{k!r}]" for k in keys}):
            return blocks.bouc_wen_actuator(name=label, **spec)
    if not isinstance(spec, ct.NonlinearIOSystem):
        fail(caller, name, "a dict of bouc_wen_actuator keywords, an actuator block, "
             "or a sequence of them", spec, TypeError)
    if spec.name != label:
        fail(caller, name, f"blocks named after their place: entry {j} must be "
             f"named {label!r}", f"a block named {spec.name!r}")
    inputs, outputs = list(spec.input_labels), list(spec.output_labels)
    if "uc" not in inputs or set(inputs) - {"uc", "uc_dot"}:
        fail(caller, name, f"an actuator block whose inputs are 'uc' and, if its law "
             f"needs the rate, 'uc_dot' ({label} has inputs {inputs})", spec)
    if "v" not in outputs:
        fail(caller, name, f"an actuator block with an output 'v' ({label} has "
             f"outputs {outputs})", spec)
    return spec


def _actuator_blocks(actuators, m):
    if actuators is None or isinstance(actuators, (dict, ct.NonlinearIOSystem)):
        if isinstance(actuators, ct.NonlinearIOSystem) and m > 1:
            fail(_CALLER, "actuators", f"a sequence of m = {m} blocks (one block cannot "
                 "serve every input)", actuators, TypeError)
        return [actuator_block(actuators, j) for j in range(m)]
    if not isinstance(actuators, (list, tuple)):
        fail(_CALLER, "actuators", "a dict of bouc_wen_actuator keywords, an actuator "
             f"block, or a sequence of m = {m} of them", actuators, TypeError)
    if len(actuators) != m:
        fail(_CALLER, "actuators", f"one entry or a sequence of m = {m} entries",
             actuators)
    return [actuator_block(spec, j) for j, spec in enumerate(actuators)]


def _check_iss_option(iss):
    from .. import iss as _iss

    if not (isinstance(iss, _iss.ISSReport)
            or (isinstance(iss, str) and iss in ("warn", "full", "off"))):
        fail(_CALLER, "iss", "one of 'warn', 'full', 'off' or an ISSReport", iss)
    return iss


def _assumption_4(model, sys_plant, iss):
    """The ISS report of the zero dynamics (None without them, or when off)."""
    from .. import iss as _iss

    if not model.nz or (isinstance(iss, str) and iss == "off"):
        return None
    report = None
    record = block_info(sys_plant)
    if isinstance(iss, _iss.ISSReport):
        report = iss
    elif record is None or "a" not in record.params:
        warnings.warn(_iss.ISSWarning(
            f"ISS of the zero dynamics of {model.name!r} was not checked: the plant "
            f"block {record.factory if record else 'given'!r} does not know the model's "
            "a (pass iss=a report, or iss='off')"), stacklevel=3)
    else:
        a_true = tuple(float(v) for v in block_info(sys_plant).params["a"])
        try:
            report = _zero_dynamics_report(model, a_true, iss == "full")
        except ValueError as exc:  # e.g. the origin is not an equilibrium
            warnings.warn(_iss.ISSWarning(
                f"ISS of the zero dynamics of {model.name!r} was not checked: "
                f"{exc}"), stacklevel=3)
    if report is not None:
        _iss.warn_unless_iss(report, name=f"the zero dynamics of {model.name!r}",
                             stacklevel=3)
    return report


#: What the controller may read: its input's base name and the block it comes from.
_CONTROLLER_INPUTS = {"x": "plant", "xi": "plant", "x_dot": "plant", "xi_dot": "plant",
                      "yr": "reference", "a_hat": "adaptation", "k_hat": "adaptation",
                      "a_hat_dot": "adaptation", "k_hat_dot": "adaptation"}


def _bases(labels):
    return {lab.split("[")[0] for lab in labels}


def _controller(model, controller, c, gain, Gamma):
    """The controller block, and the ``Gamma`` of the update laws."""
    if controller is None:
        require_known_signs(_CALLER, model)  # the paper's law (11) needs them
        Gamma = 1.0 if Gamma is None else Gamma
        return (blocks.backstepping_controller(
            model, c=c, Gamma=Gamma, gain="bounded" if gain is None else gain), Gamma)
    if not isinstance(controller, ct.NonlinearIOSystem):
        fail(_CALLER, "controller", "None or a control.NonlinearIOSystem", controller,
             TypeError)
    for key, value in (("c", c), ("gain", gain)):
        if value is not None:
            fail(_CALLER, key, "None with a controller block (it belongs to the "
                 "block's factory)", value)
    if controller.name != "controller":
        fail(_CALLER, "controller", "a block named 'controller'",
             f"a block named {controller.name!r}")
    want = [f"{s}[{j}]" for s in ("uc", "uc_dot") for j in range(model.m)]
    missing = [s for s in want if s not in controller.output_labels]
    stray = sorted(_bases(controller.input_labels) - set(_CONTROLLER_INPUTS))
    if missing or stray:
        fail(_CALLER, "controller", f"a block that gives {want} and reads only "
             f"{sorted(_CONTROLLER_INPUTS)} (missing outputs {missing}, unknown "
             f"inputs {stray})", controller)
    reads = _bases(controller.input_labels)
    if not adapts(controller, model) and reads & {"a_hat", "k_hat", "a_hat_dot",
                                                    "k_hat_dot"}:
        fail(_CALLER, "controller", "a block that reads the estimates only if it gives "
             "tau, omega and z for the update laws", controller)
    record = block_info(controller)
    recorded = None if record is None else record.params.get("Gamma")
    if recorded is not None:
        if Gamma is not None and not np.allclose(check_spd(_CALLER, "Gamma", Gamma,
                                                           size=model.q), recorded):
            fail(_CALLER, "Gamma", "None or the controller's own Gamma (its tuning "
                 f"functions use {np.asarray(recorded).tolist()})", Gamma)
        Gamma = recorded
    return controller, 1.0 if Gamma is None else Gamma


def _check_simulable(controller, actuators, lag):
    """Refuse a discontinuous command fed, without a lag, to an actuator reading its rate."""
    if not discontinuous_blocks(controller):
        return
    rated = [a.name for a in actuators if "uc_dot" in a.input_labels]
    if lag is None and rated:
        fail(_CALLER, "lag", "a time constant > 0 with a discontinuous controller: its "
             "command jumps with sign(z_rho), so its rate is a Dirac impulse that the "
             f"actuators reading uc_dot ({', '.join(rated)}) cannot be driven by; give "
             "lag=tau (a physical actuator bandwidth) or the controller a boundary "
             "layer", lag)


def _refuse_update_law_keywords(given):
    """Refuse the update laws' keywords for a controller that wires none."""
    for key, value in given.items():
        if value is not None:
            fail(_CALLER, key, "None with a controller block that gives no tau, omega "
                 "and z (no update laws are wired)", value)


def adapts(controller, model):
    """Whether the controller gives the update laws their inputs (12)-(13)."""
    outs = set(controller.output_labels)
    need = ([f"tau[{i}]" for i in range(model.q)]
            + [f"omega[{i}]" for i in range(model.m + 1)] + [f"z[{model.rho - 1}]"])
    return all(s in outs for s in need)


def _core_connections(model, controller, adapts):
    connections = [[f"controller.{lab}", f"{_CONTROLLER_INPUTS[lab.split('[')[0]]}.{lab}"]
                   for lab in controller.input_labels]
    if adapts:
        connections += [["adaptation.tau", "controller.tau"],
                        ["adaptation.omega", "controller.omega"],
                        ["adaptation.z_rho", f"controller.z[{model.rho - 1}]"]]
    return connections


def _actuator_connections(j, act, lagged):
    """Command (through the lag, if any) into actuator ``j``, then its switch."""
    a, sw = act.name, f"failure{j + 1}"
    rate = "uc_dot" in act.input_labels
    if lagged:
        lg = f"lag{j + 1}"
        out = [[f"{lg}.uc", f"controller.uc[{j}]"], [f"{a}.uc", f"{lg}.w"]]
        if rate:
            out.append([f"{a}.uc_dot", f"{lg}.w_dot"])
    else:
        out = [[f"{a}.uc", f"controller.uc[{j}]"]]
        if rate:
            out.append([f"{a}.uc_dot", f"controller.uc_dot[{j}]"])
    return out + [[f"{sw}.v", f"{a}.v"], [f"plant.u[{j}]", f"{sw}.u"]]


def _extra_outputs(syslist):
    """Outputs of the loop's blocks that nothing reads, by design.

    A lag's ``w_dot`` when its actuator does not need the rate, an
    actuator's outputs besides ``v``, what a controller block gives beyond
    the loop's signals, and what it does not read of the reference and the
    plant.
    """
    names = {s.name: s for s in syslist}
    extra = []
    ctrl = names["controller"]
    extra += [f"plant.{o}" for o in names["plant"].output_labels  # a given plant's own
              if o.split("[")[0] not in ("x", "xi", "x_dot", "xi_dot", "y")]
    reads = set(ctrl.input_labels)
    for source in ("plant", "reference", "adaptation"):
        if source in names:
            extra += [f"{source}.{o}" for o in names[source].output_labels
                      if o.split("[")[0] in _CONTROLLER_INPUTS and o not in reads
                      and (source != "adaptation" or o.split("[")[0] not in
                           ("a_hat", "k_hat"))]
    loop_signals = {"uc", "uc_dot", "z", "alpha_rho", "tau", "omega", "funnel"}
    extra += [f"controller.{o}" for o in ctrl.output_labels
              if o.split("[")[0] not in loop_signals]
    for s in syslist:
        if s.name.startswith("lag"):
            act = names["actuator" + s.name[3:]]
            if "uc_dot" not in act.input_labels:
                extra.append(f"{s.name}.w_dot")
        elif s.name.startswith("actuator"):
            extra += [f"{s.name}.{o}" for o in s.output_labels if o != "v"]
    return extra


#: The loop's outputs: (base name, source with ``{i}`` and ``{j1}`` = i + 1,
#: count as a function of the model, or None for a scalar).
_VECTOR_OUTPUTS = (
    ("x", "plant.x[{i}]", lambda md: md.rho), ("xi", "plant.xi[{i}]", lambda md: md.nz),
    ("u", "failure{j1}.u", lambda md: md.m), ("v", "actuator{j1}.v", lambda md: md.m),
    ("uc", "controller.uc[{i}]", lambda md: md.m),
    ("uc_dot", "controller.uc_dot[{i}]", lambda md: md.m),
    ("a_hat", "adaptation.a_hat[{i}]", lambda md: md.q),
    ("k_hat", "adaptation.k_hat[{i}]", lambda md: md.m + 1),
    ("z", "controller.z[{i}]", lambda md: md.rho), ("alpha_rho", "controller.alpha_rho", None),
    ("tau", "controller.tau[{i}]", lambda md: md.q),
    ("omega", "controller.omega[{i}]", lambda md: md.m + 1),
    ("funnel", "controller.funnel", None),
)


def _loop_outputs(model, syslist):
    """The loop's outputs, those of the table that its blocks give."""
    have = {f"{s.name}.{o}" for s in syslist for o in s.output_labels}
    outputs = ["y", "y_r", "e"]
    outlist = ["plant.y", "reference.yr[0]", ["plant.y", ("reference", "yr[0]", -1)]]
    for base, source, count in _VECTOR_OUTPUTS:
        if count is None:
            if source in have:
                outlist.append(source)
                outputs.append(base)
            continue
        for i in range(count(model)):
            if source.format(i=i, j1=i + 1) in have:
                outlist.append(source.format(i=i, j1=i + 1))
                outputs.append(f"{base}[{i}]")
    return outlist, outputs


@functools.lru_cache(maxsize=64)
def _zero_dynamics_report(model, a_true, full):
    """ISS report of ``model``'s zero dynamics at ``a = a_true`` (cached per model and box).

    By default the quick layers, then (with cvxpy, the ``iss`` extra) the SOS
    layer within 2 s of solver time when they prove only local ISS;
    ``full`` runs every layer.
    """
    from .. import iss as _iss

    box = [(v, v) for v in a_true]
    if full:
        return _iss.check_zero_dynamics(model, a_box=box)
    return _iss.budgeted_check(model, a_box=box, sos_budget=2.0)


#: closed_loop's keywords, which it forwards to the blocks under the same names;
#: an error of a block about one of them names closed_loop.
_OWN_NAMES = {k: k for k in inspect.signature(closed_loop).parameters if k != "model"}
