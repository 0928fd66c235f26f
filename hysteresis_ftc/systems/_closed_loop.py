"""The closed loop of the paper, wired by signal name."""

from __future__ import annotations

import functools
import warnings

import control as ct
import numpy as np
import sympy as sp

from .. import blocks
from .._meta import attach, block_info
from .._model import StrictFeedbackModel
from .._validation import check_name, check_real, check_spd, fail
from ..failures import check_failure
from ..failures import Stuck

__all__ = ["closed_loop"]

_CALLER = "closed_loop"
_ACTUATOR_KEYS = {"mu1", "mu2", "chi1", "chi2", "L", "zeta0"}


def _per_actuator(name, value, m, check_item):
    """Broadcast one item, or check a sequence of ``m`` items."""
    if value is None or isinstance(value, dict) or not isinstance(value, (list, tuple)):
        return [check_item(value, j) for j in range(m)]
    if len(value) != m:
        fail(_CALLER, name, f"one entry or a sequence of m = {m} entries", value)
    return [check_item(v, j) for j, v in enumerate(value)]


def closed_loop(model, *, a=None, b=None, eta=None, d=None, x0=None, xi0=None,
                reference=None, c=None, gain="bounded", Gamma=1.0, Gamma_k=1.0,
                a_hat0=None, k_hat0=None, actuators=None, failures=None,
                lag=None, iss="warn", name="closed_loop"):
    """Wire plant, actuators, failure switches, controller and update laws.

    Blocks (named as in the interconnection)::

        reference -> controller -> actuator<j> -> failure<j> -> plant
                        ^   ^--------- adaptation <---'          |
                        '------------------------------------------'

    with one Bouc-Wen ``actuator<j>`` (2) and one ``failure<j>`` switch (3)
    per input, ``j = 1 .. m`` (and one ``lag<j>`` in front of each actuator
    when ``lag`` is given). Connections are made by signal name with
    ``control.interconnect`` (``check_unused`` on).

    Parameters
    ----------
    model : StrictFeedbackModel
    a, b, eta, d, x0, xi0
        The plant's truth and initial state; see :func:`blocks.plant`.
    reference : sympy expression of ``model.t``, default=``sin(3 t)``
        The reference ``y_r``.
    c, gain
        Controller gains and high-gain function; see
        :func:`blocks.backstepping_controller`.
    Gamma, Gamma_k, a_hat0, k_hat0
        Adaptation gains and initial estimates; see
        :func:`blocks.adaptive_laws`. ``Gamma`` goes to both the update law
        and the controller's tuning functions.
    actuators : dict or sequence of m dicts, default=paper's (all 1, chi2 = 0)
        Keyword arguments of :func:`blocks.bouc_wen_actuator` (``mu1``,
        ``mu2``, ``chi1``, ``chi2``, ``L``, ``zeta0``), one dict for all or
        one per actuator.
    failures : sequence of m of None, PartialLoss or Stuck, default=all healthy
        The failure of each actuator. At most ``m - 1`` may be stuck
        (Assumption 2).
    lag : float > 0 or None, default=None
        Time constant of a first-order lag between each command and its
        actuator. ``None`` drives the actuators with the exact command
        derivative (NOTES.md item 5).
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
        ``block_info(loop)["params"]["iss"]``.
    name : str, default="closed_loop"

    Returns
    -------
    control.InterconnectedSystem
        No inputs. Outputs ``y``, ``y_r``, ``e = y - y_r``, ``x[i]``,
        ``xi[i]``, ``u[j]`` (actuator outputs after failure), ``v[j]``
        (hysteresis outputs), ``uc[j]``, ``uc_dot[j]``, ``a_hat[i]``,
        ``k_hat[i]``, ``z[i]``, ``alpha_rho``, ``tau[i]``, ``omega[i]``.
        Signal indices start at 0; block numbers (``actuator1``) at 1.
        Initial values are recorded per block; see :func:`initial_state`.

    Raises
    ------
    ValueError
        If more than ``m - 1`` actuators are stuck (Assumption 2), or for
        any parameter outside its domain.
    """
    if not isinstance(model, StrictFeedbackModel):
        fail(_CALLER, "model", "a StrictFeedbackModel", model, TypeError)
    name = check_name(_CALLER, name)
    m, rho, q, nz = model.m, model.rho, model.q, model.nz

    def check_act(value, j):
        if value is None:
            return {}
        if not isinstance(value, dict):
            fail(_CALLER, "actuators", "a dict of bouc_wen_actuator keywords or "
                 f"a sequence of {m} such dicts", value, TypeError)
        unknown = set(value) - _ACTUATOR_KEYS
        if unknown:
            fail(_CALLER, "actuators", f"dicts with keys among {sorted(_ACTUATOR_KEYS)}"
                 f" (unknown: {sorted(unknown)})", value)
        return dict(value)

    act_kw = _per_actuator("actuators", actuators, m, check_act)
    if failures is None:
        failures = [None] * m
    elif not isinstance(failures, (list, tuple)) or len(failures) != m:
        fail(_CALLER, "failures", f"a sequence of m = {m} entries (None, "
             "PartialLoss or Stuck)", failures,
             TypeError if not isinstance(failures, (list, tuple)) else ValueError)
    failures = [check_failure(_CALLER, f"failures[{j}]", f) for j, f in enumerate(failures)]
    n_stuck = sum(isinstance(f, Stuck) for f in failures)
    if n_stuck > m - 1:
        raise ValueError(
            f"The 'failures' parameter of {_CALLER} makes {n_stuck} of the "
            f"{m} actuators stuck; Assumption 2 allows at most m - 1 = {m - 1} "
            "total losses of effectiveness, since the remaining actuators "
            f"must still achieve the objective. Got {failures!r} instead.")
    if lag is not None:
        lag = check_real(_CALLER, "lag", lag, low=0.0, closed="neither")
    from .. import iss as _iss

    if not (isinstance(iss, _iss.ISSReport)
            or (isinstance(iss, str) and iss in ("warn", "full", "off"))):
        fail(_CALLER, "iss", "one of 'warn', 'full', 'off' or an ISSReport", iss)
    Gamma = check_spd(_CALLER, "Gamma", Gamma, size=q)
    if reference is None:
        reference = sp.sin(3 * model.t)

    sys_plant = blocks.plant(model, a=a, b=b, eta=eta, d=d, x0=x0, xi0=xi0)
    iss_report = None
    if nz and not (isinstance(iss, str) and iss == "off"):
        if isinstance(iss, _iss.ISSReport):
            iss_report = iss
        else:
            a_true = tuple(float(v) for v in block_info(sys_plant)["params"]["a"])
            try:
                iss_report = _zero_dynamics_report(model, a_true, iss == "full")
            except ValueError as exc:  # e.g. the origin is not an equilibrium
                warnings.warn(_iss.ISSWarning(
                    f"ISS of the zero dynamics of {model.name!r} was not checked: "
                    f"{exc}"), stacklevel=2)
        if iss_report is not None:
            _iss.warn_unless_iss(iss_report,
                                 name=f"the zero dynamics of {model.name!r}",
                                 stacklevel=2)
    sys_ref = blocks.reference(reference, order=rho + 1, t=model.t)
    sys_ctrl = blocks.backstepping_controller(model, c=c, Gamma=Gamma, gain=gain)
    sys_adapt = blocks.adaptive_laws(model, Gamma=Gamma, Gamma_k=Gamma_k,
                                     a_hat0=a_hat0, k_hat0=k_hat0)
    syslist = [sys_plant, sys_ref, sys_ctrl, sys_adapt]
    connections = [
        ["controller.x", "plant.x"],
        ["controller.x_dot", "plant.x_dot"],
        ["controller.a_hat", "adaptation.a_hat"],
        ["controller.k_hat", "adaptation.k_hat"],
        ["controller.a_hat_dot", "adaptation.a_hat_dot"],
        ["controller.k_hat_dot", "adaptation.k_hat_dot"],
        ["controller.yr", "reference.yr"],
        ["adaptation.tau", "controller.tau"],
        ["adaptation.omega", "controller.omega"],
        ["adaptation.z_rho", f"controller.z[{rho - 1}]"],
    ]
    if nz:
        connections += [["controller.xi", "plant.xi"],
                        ["controller.xi_dot", "plant.xi_dot"]]
    for j in range(m):
        act, sw = f"actuator{j + 1}", f"failure{j + 1}"
        syslist.append(blocks.bouc_wen_actuator(name=act, **act_kw[j]))
        syslist.append(blocks.failure_switch(name=sw, failure=failures[j]))
        if lag is None:
            connections += [[f"{act}.uc", f"controller.uc[{j}]"],
                            [f"{act}.uc_dot", f"controller.uc_dot[{j}]"]]
        else:
            lg = f"lag{j + 1}"
            syslist.append(blocks.actuator_lag(name=lg, tau=lag))
            connections += [[f"{lg}.uc", f"controller.uc[{j}]"],
                            [f"{act}.uc", f"{lg}.w"],
                            [f"{act}.uc_dot", f"{lg}.w_dot"]]
        connections += [[f"{sw}.v", f"{act}.v"], [f"plant.u[{j}]", f"{sw}.u"]]

    outputs = ["y", "y_r", "e"]
    outlist_specs = ["plant.y", "reference.yr[0]",
                     ["plant.y", ("reference", "yr[0]", -1)]]
    # (loop output base name, source pattern with {i} and {j1} = i + 1, count)
    vector_outputs = [
        ("x", "plant.x[{i}]", rho), ("xi", "plant.xi[{i}]", nz),
        ("u", "failure{j1}.u", m), ("v", "actuator{j1}.v", m),
        ("uc", "controller.uc[{i}]", m), ("uc_dot", "controller.uc_dot[{i}]", m),
        ("a_hat", "adaptation.a_hat[{i}]", q), ("k_hat", "adaptation.k_hat[{i}]", m + 1),
        ("z", "controller.z[{i}]", rho), ("alpha_rho", "controller.alpha_rho", None),
        ("tau", "controller.tau[{i}]", q), ("omega", "controller.omega[{i}]", m + 1),
    ]
    for base, source, count in vector_outputs:
        if count is None:
            outlist_specs.append(source)
            outputs.append(base)
            continue
        for i in range(count):
            outlist_specs.append(source.format(i=i, j1=i + 1))
            outputs.append(f"{base}[{i}]")

    loop = ct.interconnect(syslist, connections=connections, inplist=[],
                           outlist=outlist_specs, outputs=outputs, name=name,
                           check_unused=True)
    x0_all = np.concatenate([block_info(s)["x0"] for s in syslist])
    events = sorted({e for s in syslist for e in block_info(s)["events"]})
    return attach(loop, factory="closed_loop", x0=x0_all, events=events,
                  params=dict(model=model, failures=failures, lag=lag, iss=iss_report))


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
