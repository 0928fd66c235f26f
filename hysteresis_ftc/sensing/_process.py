"""The continuous part of a sampled-data loop: plant, lags, actuators, failures."""

from __future__ import annotations

import control as ct
import numpy as np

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


def flat_process(process):
    """The same system as ``process``, evaluated block by block in order.

    ``control.interconnect`` resolves the signals of a diagram generically,
    at a cost of about 0.1 ms per evaluation for the paper's loop; between
    two samples the solver evaluates the right-hand side tens of times. The
    chain ``lag -> actuator -> failure -> plant`` has no algebraic loop, so
    each block's own update and output functions can be called in that
    order instead. The result has the same states, inputs, outputs and
    recorded events as ``process`` (a test checks the two agree).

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
    chain = [(blocks[f"lag{j}"], blocks[f"actuator{j}"], blocks[f"failure{j}"])
             for j in range(1, m + 1)]
    # state layout of the interconnect: plant (n), then per j: lag w, zeta
    offsets = []
    pos = n
    for _ in range(m):
        offsets.append((pos, pos + 1))
        pos += 2
    if pos != process.nstates:
        raise RuntimeError("unexpected state layout of the actuated plant")
    none = np.zeros(0)

    def evaluate(t, x, u):
        dx = np.empty(process.nstates)
        w, v, ua = np.empty(m), np.empty(m), np.empty(m)
        for j, (lag, act, sw) in enumerate(chain):
            il, ia = offsets[j]
            xl, xa, uj = x[il:il + 1], x[ia:ia + 1], u[j:j + 1]
            lag_out = lag.outfcn(t, xl, uj, None)
            dx[il] = lag.updfcn(t, xl, uj, None)[0]
            dx[ia] = act.updfcn(t, xa, lag_out, None)[0]
            v_j = act.outfcn(t, xa, lag_out, None)
            w[j], v[j] = lag_out[0], v_j[0]
            ua[j] = sw.outfcn(t, none, v_j, None)[0]
        dx[:n] = plant.updfcn(t, x[:n], ua, None)
        return dx, w, v, ua

    def update(t, x, u, params):
        return evaluate(t, x, u)[0]

    def output(t, x, u, params):
        _, w, v, ua = evaluate(t, x, u)
        return np.concatenate([x[:n], x[:1], w, v, ua])

    sys = ct.nlsys(update, output, name=process.name + "_flat",
                   inputs=list(process.input_labels),
                   outputs=list(process.output_labels),
                   states=list(process.state_labels))
    return attach(sys, factory="flat_process", x0=info["x0"], events=info["events"],
                  params=dict(model=model))
