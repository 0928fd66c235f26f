"""The continuous part of a sampled-data loop: plant, lags, actuators, failures."""

from __future__ import annotations

from typing import TYPE_CHECKING

import control as ct
import numpy as np
import sympy as sp

from ..declare import attach, block_info, fail, kernel_of

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Callable, Sequence

    from numpy.typing import ArrayLike

__all__ = ["loop_blocks", "actuated_plant", "held_process", "all_outputs", "channels",
           "flat_process", "memory_projection"]


def loop_blocks(caller, loop):
    """The blocks of a :func:`hysteresis_ftc.systems.closed_loop`, by name.

    Checks that ``loop`` is such a loop and that it has actuator lags: a
    zero-order hold makes the command piecewise constant, and the Bouc-Wen
    law needs the derivative of what drives it, which only a physical
    actuator (the lag) provides.
    """
    info = block_info(loop)
    if (not isinstance(loop, ct.InterconnectedSystem) or info is None
            or info.factory != "closed_loop"):
        fail(caller, "loop", "a loop from hysteresis_ftc.systems.closed_loop "
             "(or systems.paper.closed_loop_case)", loop, TypeError)
    blocks = {s.name: s for s in loop.syslist}
    model = info.params["model"]
    if info.params.get("lag") is None:
        fail(caller, "loop", "a closed loop built with lag=tau > 0 (the "
             "zero-order hold needs a physical actuator bandwidth in front of "
             "the hysteresis: closed_loop(..., lag=1e-3))", loop)
    ctrl = block_info(blocks["controller"])
    if (ctrl is None or ctrl.factory != "backstepping_controller"
            or "adaptation" not in blocks):
        fail(caller, "loop", "a closed loop with the paper's controller and update "
             "laws (the computer runs backstepping_controller and adaptive_laws; a "
             "controller block of one's own is not sampled yet)", loop)
    return model, blocks


def actuated_plant(loop: ct.InterconnectedSystem, *,
                   name: str = "process") -> ct.InterconnectedSystem:
    """The loop's plant with its lags, actuators and failure switches.

    The blocks of ``loop`` are wired again with :func:`control.interconnect`:
    ``lag<j> -> actuator<j> -> failure<j> -> plant``, the command ``uc[j]``
    of each lag being an external input. The lag's ``w`` drives the
    actuator's ``uc``, and its ``w_dot`` the actuator's ``uc_dot`` when the
    actuator reads one (a Prandtl-Ishlinskii actuator does not), as in
    :func:`hysteresis_ftc.systems.closed_loop`. Actuators may be of any
    model and have any number of states.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From :func:`hysteresis_ftc.systems.closed_loop` with ``lag`` set.
    name : str, default="process"

    Returns
    -------
    control.InterconnectedSystem
        Inputs ``uc[j]``; outputs ``x[i]``, ``xi[i]``, ``y``, ``w[j]`` (lag
        outputs), ``v[j]`` (hysteresis outputs), ``u[j]`` (after failure).
        Its states are named as in ``loop`` (``plant_x[0]``, ``lag1_w``,
        ``actuator1_zeta``) and its failure instants are recorded.

    Examples
    --------
    >>> from hysteresis_ftc.sensing import actuated_plant
    >>> from hysteresis_ftc.systems import paper
    >>> process = actuated_plant(paper.closed_loop_case(1, lag=1e-3))
    >>> process.input_labels
    ['uc[0]', 'uc[1]']
    >>> process.state_labels
    ['plant_x[0]', 'plant_x[1]', 'lag1_w', 'actuator1_zeta', 'lag2_w', 'actuator2_zeta']
    """
    return _wired("actuated_plant", loop, name, hold=False)


def held_process(loop, *, name="held_process"):
    """The process of :func:`actuated_plant` closed by a zero-order hold.

    The same blocks and connections, with the lags' commands read from a
    block ``hold`` whose states ``uc0 .. uc<m-1>`` are the commands held
    over a sampling period (their rate is zero): a system without inputs,
    which :func:`hysteresis_ftc.compile_loop` compiles, so that the
    compiled sampled-data engine of :func:`simulate_sampled` integrates the
    process between two instants with the command as the hold's state.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From :func:`hysteresis_ftc.systems.closed_loop` with ``lag`` set.
    name : str, default="held_process"

    Returns
    -------
    control.InterconnectedSystem
        The outputs of :func:`actuated_plant`; its states, those of
        :func:`actuated_plant` in the same order, then the hold's.
    """
    return _wired("held_process", loop, name, hold=True)


def _zero_order_hold(m):
    """The hold: ``m`` states of zero rate, each an output ``uc[j]``."""
    from ..blocks import equations_block

    held = [sp.Symbol(f"uc{j}", real=True) for j in range(m)]
    return equations_block(name="hold", states=held, update=[sp.Integer(0)] * m,
                           outputs={f"uc[{j}]": h for j, h in enumerate(held)})


def _wired(caller, loop, name, *, hold):
    model, blocks = loop_blocks(caller, loop)
    m, rho, nz = model.m, model.rho, model.nz
    syslist = [blocks["plant"]]
    connections, inplist, inputs = [], [], []
    for j in range(1, m + 1):
        act = blocks[f"actuator{j}"]
        syslist += [blocks[f"lag{j}"], act, blocks[f"failure{j}"]]
        connections.append([f"actuator{j}.uc", f"lag{j}.w"])
        if "uc_dot" in act.input_labels:
            connections.append([f"actuator{j}.uc_dot", f"lag{j}.w_dot"])
        connections += [[f"failure{j}.v", f"actuator{j}.v"],
                        [f"plant.u[{j - 1}]", f"failure{j}.u"]]
        if hold:
            connections.append([f"lag{j}.uc", f"hold.uc[{j - 1}]"])
        else:
            inplist.append(f"lag{j}.uc")
            inputs.append(f"uc[{j - 1}]")
    if hold:
        syslist.append(_zero_order_hold(m))
    outlist = ([f"plant.x[{i}]" for i in range(rho)]
               + [f"plant.xi[{i}]" for i in range(nz)] + ["plant.y"]
               + [f"lag{j}.w" for j in range(1, m + 1)]
               + [f"actuator{j}.v" for j in range(1, m + 1)]
               + [f"failure{j}.u" for j in range(1, m + 1)])
    outputs = ([f"x[{i}]" for i in range(rho)] + [f"xi[{i}]" for i in range(nz)]
               + ["y"] + [f"w[{j}]" for j in range(m)] + [f"v[{j}]" for j in range(m)]
               + [f"u[{j}]" for j in range(m)])
    sys = ct.interconnect(syslist, connections=connections, inplist=inplist,
                          inputs=inputs, outlist=outlist, outputs=outputs,
                          name=name, check_unused=False)
    infos = [block_info(s) for s in syslist]
    x0 = np.concatenate([np.zeros(s.nstates) if i is None else i.x0
                         for s, i in zip(syslist, infos)])
    events = sorted({e for i in infos if i is not None for e in i.events})
    return attach(sys, factory=caller, x0=x0, events=events, params=dict(model=model))


def all_outputs(kernel, nout):
    """``outputs(t, xs, us) -> list``: every stage of a block, in output order."""
    stages = [(st.outputs, st.fn) for st in kernel.stages]

    def outputs(t, xs, us):
        out = [0.0] * nout
        for idx, fn in stages:
            for i, value in zip(idx, fn(t, xs, us)):
                out[i] = value
        return out

    return outputs


class _Channel:
    """Actuator ``j`` of an actuated plant: its lag, actuator and switch, in order.

    ``lag`` and ``act`` are the slices of their states in the process's
    state; ``feed`` the lag outputs that make the actuator's inputs, in the
    actuator's input order (``w`` for ``uc``, ``w_dot`` for ``uc_dot``).
    """

    def __init__(self, lag, act, sw, pos):
        kl, ka, ks = kernel_of(lag), kernel_of(act), kernel_of(sw)
        self.lag = slice(pos, pos + lag.nstates)
        self.act = slice(self.lag.stop, self.lag.stop + act.nstates)
        self.lag_out, self.lag_update = all_outputs(kl, lag.noutputs), kl.update
        self.act_out, self.act_update = all_outputs(ka, act.noutputs), ka.update
        self.sw_out = all_outputs(ks, sw.noutputs)
        lag_index = {lab: i for i, lab in enumerate(lag.output_labels)}
        self.i_w = lag_index["w"]
        self.feed = [lag_index["w_dot" if lab == "uc_dot" else "w"]
                     for lab in act.input_labels]
        self.i_v = act.output_labels.index("v")
        self.act_memory = ka.memory if ka.event is not None else None

    def inputs(self, t, xl, uc):
        """The lag's outputs at ``t`` and the actuator's inputs made of them."""
        wl = self.lag_out(t, xl[self.lag], [uc])
        return wl, [wl[i] for i in self.feed]


def channels(process):
    """The :class:`_Channel` of each actuator of ``process``, checked against its states."""
    model = block_info(process).params["model"]
    blocks = {s.name: s for s in process.syslist}
    out, pos = [], model.n
    for j in range(1, model.m + 1):
        ch = _Channel(blocks[f"lag{j}"], blocks[f"actuator{j}"], blocks[f"failure{j}"],
                      pos)
        out.append(ch)
        pos = ch.act.stop
    if pos != process.nstates:
        raise RuntimeError("unexpected state layout of the actuated plant")
    return out


def memory_projection(process: ct.InterconnectedSystem) -> Callable[
        [float, ArrayLike, Sequence[float] | np.ndarray], np.ndarray] | None:
    """The projection of the memories of ``process`` at an instant.

    A memory block (a Prandtl-Ishlinskii actuator's plays, see
    :class:`~hysteresis_ftc.declare._kernel.Kernel`) holds states that do not move
    between the reversals of its input; at a reversal each takes a new
    value, its kernel's ``memory``. The projection is exact at any instant
    since which the input has been monotone. In a sampled-data loop the
    command is held over each period, so the lag output that drives the
    actuator, ``w(s) = uc + (w0 - uc) exp(-s / tau)``, is monotone within
    the period: :func:`simulate_sampled` projects at every sampling and
    failure instant, and the memories are then the plays of the sampled
    lag output.

    Parameters
    ----------
    process : control.InterconnectedSystem
        From :func:`actuated_plant`.

    Returns
    -------
    callable or None
        ``project(t, x, uc) -> x``: the state ``x`` of ``process`` with the
        states of each memory actuator replaced by their projection at
        ``t``, the actuator's inputs being the lag's outputs under the
        command ``uc``; ``None`` when no actuator has a memory.

    Examples
    --------
    >>> from hysteresis_ftc import blocks
    >>> from hysteresis_ftc.sensing import actuated_plant, memory_projection
    >>> from hysteresis_ftc.systems import paper
    >>> memory_projection(actuated_plant(paper.closed_loop_case(1, lag=1e-3))) is None
    True
    >>> actuators = [blocks.prandtl_ishlinskii_actuator(name=f"actuator{j}", p0=0.5,
    ...                                                 thresholds=[0.5, 1.5],
    ...                                                 weights=[0.25, 0.25]) for j in (1, 2)]
    >>> loop = paper.closed_loop_case(1, lag=1e-3, actuators=actuators)
    >>> callable(memory_projection(actuated_plant(loop)))
    True
    """
    held = [(j, ch) for j, ch in enumerate(channels(process))
            if ch.act_memory is not None]
    if not held:
        return None

    def project(t, x, uc):
        x = np.array(x, dtype=float)
        xl = x.tolist()
        for j, ch in held:
            _, us = ch.inputs(t, xl, float(uc[j]))
            x[ch.act] = ch.act_memory(t, xl[ch.act], us)
        return x

    return project


def flat_process(process: ct.InterconnectedSystem) -> ct.NonlinearIOSystem:
    """The same system as ``process``, evaluated block by block in order.

    :func:`control.interconnect` resolves the signals of a diagram generically,
    at a cost of about 0.1 ms per evaluation for the paper's loop; between
    two samples the solver evaluates the right-hand side tens of times. The
    chain ``lag -> actuator -> failure -> plant`` has no algebraic loop, so
    each block's fast kernel (the scalar functions that
    :func:`hysteresis_ftc.compile_loop` uses) can be called once, in that
    order, instead, whatever the actuators' model and number of states. The
    result has the same states, inputs, outputs and recorded events as
    ``process`` (a test checks that the two agree).

    Parameters
    ----------
    process : control.InterconnectedSystem
        From :func:`actuated_plant`.

    Returns
    -------
    control.NonlinearIOSystem

    Examples
    --------
    >>> import numpy as np
    >>> from hysteresis_ftc.sensing import actuated_plant, flat_process
    >>> from hysteresis_ftc.systems import paper
    >>> process = actuated_plant(paper.closed_loop_case(1, lag=1e-3))
    >>> flat = flat_process(process)
    >>> x, u = np.full(process.nstates, 0.1), np.array([0.5, -0.5])
    >>> bool(np.allclose(flat.dynamics(0.0, x, u), process.dynamics(0.0, x, u)))
    True
    """
    info = block_info(process)
    model = info.params["model"]  # type: ignore[union-attr]  # recorded by actuated_plant
    m, n = model.m, model.n
    plant_update = kernel_of(next(s for s in process.syslist
                                  if s.name == "plant")).update
    chain = channels(process)
    nx = process.nstates

    def evaluate(t, x, u):
        xl, ul = x.tolist(), u.tolist()
        dx = [0.0] * nx
        w, v, ua = [0.0] * m, [0.0] * m, [0.0] * m
        for j, ch in enumerate(chain):
            xs_l, xs_a = xl[ch.lag], xl[ch.act]
            wl, us_a = ch.inputs(t, xl, ul[j])
            dx[ch.lag] = ch.lag_update(t, xs_l, ul[j:j + 1])
            if ch.act_update is not None:
                dx[ch.act] = ch.act_update(t, xs_a, us_a)
            vj = ch.act_out(t, xs_a, us_a)[ch.i_v]
            w[j], v[j] = wl[ch.i_w], vj
            ua[j] = ch.sw_out(t, (), [vj])[0]
        dx[:n] = plant_update(t, xl[:n], ua)
        return dx, w, v, ua

    def update(t, x, u, params):
        return np.array(evaluate(t, x, u)[0])

    def output(t, x, u, params):
        _, w, v, ua = evaluate(t, x, u)
        return np.array([*x[:n].tolist(), float(x[0]), *w, *v, *ua])

    sys = ct.nlsys(update, output, name=process.name + "_flat",
                   inputs=list(process.input_labels),
                   outputs=list(process.output_labels),
                   states=list(process.state_labels))
    return attach(sys, factory="flat_process", x0=info.x0, events=info.events,  # type: ignore[union-attr]
                  params=dict(model=model))
