"""The continuous part of a sampled-data loop: plant, lags, actuators, failures."""

from __future__ import annotations

import control as ct
import numpy as np

from .._kernel import kernel_of
from .._meta import attach, block_info
from .._validation import fail

__all__ = ["loop_blocks", "actuated_plant", "flat_process"]


def loop_blocks(caller, loop):
    """The blocks of a :func:`hysteresis_ftc.systems.closed_loop`, by name.

    Checks that ``loop`` is such a loop and that it has actuator lags: a
    zero-order hold makes the command piecewise constant, and the Bouc-Wen
    law needs the derivative of what drives it, which only a physical
    actuator (the lag) provides.
    """
    info = block_info(loop)
    if (not isinstance(loop, ct.InterconnectedSystem) or info is None
            or info["factory"] != "closed_loop"):
        fail(caller, "loop", "a loop from hysteresis_ftc.systems.closed_loop "
             "(or systems.paper.closed_loop_case)", loop, TypeError)
    blocks = {s.name: s for s in loop.syslist}
    model = info["params"]["model"]
    if info["params"].get("lag") is None:
        fail(caller, "loop", "a closed loop built with lag=tau > 0 (the "
             "zero-order hold needs a physical actuator bandwidth in front of "
             "the hysteresis: closed_loop(..., lag=1e-3))", loop)
    return model, blocks


def actuated_plant(loop, *, name="process"):
    """The loop's plant with its lags, actuators and failure switches.

    The package's own blocks of ``loop`` are wired again with
    ``control.interconnect``: ``lag<j> -> actuator<j> -> failure<j> ->
    plant``, the command ``uc[j]`` of each lag being an external input.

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
    """
    model, blocks = loop_blocks("actuated_plant", loop)
    m, rho, nz = model.m, model.rho, model.nz
    syslist = [blocks["plant"]]
    connections, inplist, inputs = [], [], []
    for j in range(1, m + 1):
        syslist += [blocks[f"lag{j}"], blocks[f"actuator{j}"], blocks[f"failure{j}"]]
        connections += [[f"actuator{j}.uc", f"lag{j}.w"],
                        [f"actuator{j}.uc_dot", f"lag{j}.w_dot"],
                        [f"failure{j}.v", f"actuator{j}.v"],
                        [f"plant.u[{j - 1}]", f"failure{j}.u"]]
        inplist.append(f"lag{j}.uc")
        inputs.append(f"uc[{j - 1}]")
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
    x0 = np.concatenate([block_info(s)["x0"] for s in syslist])
    events = sorted({e for s in syslist for e in block_info(s)["events"]})
    return attach(sys, factory="actuated_plant", x0=x0, events=events,
                  params=dict(model=model))


def _all_outputs(kernel, nout):
    """``outputs(t, xs, us) -> list``: every stage of a block, in output order."""
    stages = [(st.outputs, st.fn) for st in kernel.stages]

    def outputs(t, xs, us):
        out = [0.0] * nout
        for idx, fn in stages:
            for i, value in zip(idx, fn(t, xs, us)):
                out[i] = value
        return out

    return outputs


def flat_process(process):
    """The same system as ``process``, evaluated block by block in order.

    ``control.interconnect`` resolves the signals of a diagram generically,
    at a cost of about 0.1 ms per evaluation for the paper's loop; between
    two samples the solver evaluates the right-hand side tens of times. The
    chain ``lag -> actuator -> failure -> plant`` has no algebraic loop, so
    each block's fast kernel (the scalar functions that
    :func:`hysteresis_ftc.compile_loop` uses) can be called once, in that
    order, instead. The result has the same states, inputs, outputs and
    recorded events as ``process`` (a test checks that the two agree).

    Parameters
    ----------
    process : control.InterconnectedSystem
        From :func:`actuated_plant`.

    Returns
    -------
    control.NonlinearIOSystem
    """
    info = block_info(process)
    model = info["params"]["model"]
    m, n = model.m, model.n
    blocks = {s.name: s for s in process.syslist}
    plant = blocks["plant"]
    plant_update = kernel_of(plant).update
    chain = []
    pos = n
    for j in range(1, m + 1):
        lag, act, sw = blocks[f"lag{j}"], blocks[f"actuator{j}"], blocks[f"failure{j}"]
        kl, ka, ks = kernel_of(lag), kernel_of(act), kernel_of(sw)
        chain.append((pos, pos + 1, _all_outputs(kl, lag.noutputs), kl.update,
                      _all_outputs(ka, act.noutputs), ka.update,
                      _all_outputs(ks, sw.noutputs)))
        pos += 2
    if pos != process.nstates:
        raise RuntimeError("unexpected state layout of the actuated plant")
    nx = process.nstates

    def evaluate(t, x, u):
        xl, ul = x.tolist(), u.tolist()
        dx = [0.0] * nx
        w, v, ua = [0.0] * m, [0.0] * m, [0.0] * m
        for j, (il, ia, lag_out, lag_upd, act_out, act_upd, sw_out) in enumerate(chain):
            xs_l, xs_a, us_l = xl[il:il + 1], xl[ia:ia + 1], ul[j:j + 1]
            wl = lag_out(t, xs_l, us_l)
            dx[il] = lag_upd(t, xs_l, us_l)[0]
            dx[ia] = act_upd(t, xs_a, wl)[0]
            vj = act_out(t, xs_a, wl)
            w[j], v[j] = wl[0], vj[0]
            ua[j] = sw_out(t, (), vj)[0]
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
    return attach(sys, factory="flat_process", x0=info["x0"], events=info["events"],
                  params=dict(model=model))
