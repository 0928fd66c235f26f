"""A continuous loop (or one block) as the variables and C source of a Model Exchange FMU.

The equations are the loop's own pass, printed in C by
:func:`hysteresis_ftc.codegen.loop_source_c` (the printer the C export and
the numba back end share): ``model_eval(t, x, p, dx, y)`` gives the state
derivative and every output from the time, the state and the parameter
vector ``p``. The FMU's variables are read off the loop:

* its continuous states, named as the loop's states (``plant_x[0]``,
  ``actuator1_zeta``), with the loop's initial values as start values, and
  their derivatives ``der(<state>)``;
* its outputs, named as the loop's outputs (``y``, ``y_r``, ``e``, ``u[0]``);
* the blocks' parameters, entries of ``p``, named ``<block>.<parameter>``
  (``controller.c1``, ``actuator1.chi1``, ``failure2.start[0]``): tunable,
  except the instants of the blocks' events (the failures), which are
  fixed because the time events are scheduled from them.

One block with inputs (the plant) is exported the same way, wrapped with a
source block whose outputs are its inputs (entries of ``p`` the FMU's
inputs write): its states keep the block's names, an output that is a
state (the plant's ``x[i]``) is that state, one that is the state's
derivative (``x_dot[i]``) is that derivative, and every output declares the
states and inputs it depends on, from which
:func:`hysteresis_ftc.blocks.fmu_block` reads the stages a loop evaluates
in order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np
import sympy as sp

from ..blocks import equations_block
from ..codegen import CompiledLoop, NotExportableError, identifier, loop_source_c
from ..declare import block_info, input_symbols, kernel_of, state_symbols
from ._c_api import c_array, common_source, model_exchange_source
from ._description import Variable

__all__ = ["ModelExchange", "model_exchange"]

#: The name of the source block whose outputs are an exported block's inputs.
INPUTS = "inputs"


@dataclass(frozen=True)
class ModelExchange:
    """What a Model Exchange FMU of a loop holds.

    Attributes
    ----------
    variables : list of Variable
    outputs : list of str
        The output variables' names in the system's order of outputs.
    source : str
        The C source of the model (the equations and the FMI functions).
    events : tuple of float
        The time events at the start values.
    description : str
    """

    variables: list
    outputs: list
    source: str
    events: tuple
    description: str


def _refuse(caller, block, why):
    raise NotExportableError(caller, block, why)


def _wrapped(block):
    """``block`` (with inputs) in a loop without inputs: its inputs are the
    parameters of a source block."""
    symbols = {name: sp.Symbol(name, real=True) for name in block.input_labels}
    source = equations_block(name=INPUTS, outputs=dict(symbols),
                             params={s: 0.0 for s in symbols.values()})
    connections = [[f"{block.name}.{name}", f"{INPUTS}.{name}"] for name in symbols]
    loop = ct.interconnect([source, block], connections=connections, inplist=[],
                           outlist=[f"{block.name}.{o}" for o in block.output_labels],
                           outputs=list(block.output_labels), name=block.name)
    return loop


def _plan(caller, system):
    """The loop to export, whether it wraps one block, and its compiled plan."""
    if isinstance(system, ct.InterconnectedSystem):
        if system.ninputs:
            from ..declare import fail

            fail(caller, "system", "a loop without inputs (from systems.closed_loop) or "
                 "one block", f"an interconnection with {system.ninputs} inputs")
        loop, single = system, False
    else:
        loop, single = _wrapped(system), True
    for block in loop.syslist:
        kernel = kernel_of(block)
        if kernel.symbolic is None:
            _refuse(caller, block.name, "has no symbolic form (a control.nlsys of "
                    "callables, or a plant with a callable eta or d): only equations "
                    "can be printed in C")
        if kernel.event is not None:
            _refuse(caller, block.name, "has a memory (the plays of a Prandtl-Ishlinskii "
                    "model): its states jump at every reversal of its input, which a "
                    "Model Exchange FMU would have to find by state events on the "
                    "input's rate, and this export does not print them; export a loop "
                    "of Bouc-Wen or backlash-like actuators, or simulate this one with "
                    "hysteresis_ftc.simulate")
    return loop, single, CompiledLoop(loop, "python")


def _initial(system):
    """The initial state its blocks record (zeros for a block without a record)."""
    record = block_info(system)
    if record is not None and record.x0.size == system.nstates:
        return record.x0
    subs = getattr(system, "syslist", None)
    if subs is None:
        return np.zeros(system.nstates)
    return np.concatenate([_initial(s) for s in subs] or [np.zeros(0)])


def _parameter_names(plan):
    """``[(block, label)]`` of every entry of ``p``, in order."""
    names = []
    for block, kernel in zip(plan.loop.syslist, plan.kernels):
        symbolic = kernel.symbolic
        labels = symbolic.labels() if symbolic.labels is not None else {}
        names += [(block.name, labels.get(f"_P{k}", (f"p{k}", ""))[0])
                  for k in range(len(symbolic.params))]
    return names


def _links(names, values):
    """``{follower: leader}``: the controller's copy of the update law's ``Gamma``
    (its tuning functions (6) use the same matrix as (12)) follows it."""
    by_name = {(b, lab): k for k, (b, lab) in enumerate(names)}
    links = {}
    for k, (block, label) in enumerate(names):
        if block != "adaptation" or not label.startswith("Gamma["):
            continue
        twin = by_name.get(("controller", identifier(label)))
        if twin is not None and values[twin] == values[k]:
            links[twin] = k
    return links


def _event_entries(plan, names, values):
    """The entries of ``p`` that are a block's event instants, and the events
    that are no entry (printed as constants)."""
    entries, fixed = [], []
    offset = 0
    for block, kernel in zip(plan.loop.syslist, plan.kernels):
        n = len(kernel.symbolic.params)
        record = block_info(block)
        for event in (record.events if record is not None else ()):
            own = [k for k in range(offset, offset + n) if values[k] == event]
            if own:
                entries += [k for k in own if k not in entries]
            else:
                fixed.append(event)
        offset += n
    return sorted(entries), sorted(set(fixed))


def _block_ports(block, state_names):
    """For an exported block: the outputs that are states, those that are
    derivatives, and each output's dependencies (states and inputs)."""
    kernel = kernel_of(block)
    outputs, _, *_ = kernel.symbolic.build()
    X, U = state_symbols(block.nstates), input_symbols(block.ninputs)
    is_state, is_derivative, depends = {}, {}, {}
    derivs = kernel.derivative_outputs or ()
    for o, (label, expr) in enumerate(zip(block.output_labels, outputs)):
        expr = sp.sympify(expr)
        free = expr.free_symbols
        depends[label] = tuple([state_names[i] for i, s in enumerate(X) if s in free]
                               + [block.input_labels[i] for i, s in enumerate(U)
                                  if s in free])
        for i, s in enumerate(X):
            if expr == s and label == block.state_labels[i]:
                is_state[label] = i
        if o in derivs and label not in is_state:
            is_derivative[label] = derivs.index(o)
    return is_state, is_derivative, depends


def model_exchange(system, *, caller: str, guid: str, banner: str) -> ModelExchange:
    """The variables and the C source of the Model Exchange FMU of ``system``.

    Parameters
    ----------
    system : control.NonlinearIOSystem
        A loop without inputs from :func:`hysteresis_ftc.systems.closed_loop`,
        or one block (the plant) whose inputs become the FMU's inputs.
    caller : str
        The function named in errors.
    guid, banner : str
        The FMU's GUID, and the comment at the top of the source.

    Raises
    ------
    NotExportableError
        For a block without a symbolic form, or with a memory.
    """
    loop, single, plan = _plan(caller, system)
    source, params = loop_source_c(plan, prefix="model", static=True, combined=True)
    values = [float(v) for v in params]
    names = _parameter_names(plan)
    n_x, n_y, n_p = loop.nstates, loop.noutputs, len(values)
    vr_dx, vr_y, vr_p = n_x, 2 * n_x, 2 * n_x + n_y
    x0 = _initial(loop)
    if single:
        x0 = _initial(system)
        states = list(system.state_labels)
        is_state, is_derivative, depends = _block_ports(system, states)
    else:
        states, is_state, is_derivative, depends = list(loop.state_labels), {}, {}, {}
    derivative_name = {i: f"der({s})" for i, s in enumerate(states)}
    for label, i in is_derivative.items():
        derivative_name[i] = label
    state_outputs = {i for i in is_state.values()}
    variables = []
    for i, s in enumerate(states):
        variables.append(Variable(
            s, i, "output" if i in state_outputs else "local", "continuous",
            start=float(x0[i]), description=f"continuous state {s}",
            dependencies=depends.get(s) if i in state_outputs else None))
    for i, s in enumerate(states):
        name = derivative_name[i]
        variables.append(Variable(
            name, vr_dx + i, "output" if name in is_derivative else "local", "continuous",
            description=f"d/dt {s}", derivative_of=s,
            dependencies=depends.get(name) if name in is_derivative else None))
    for r, label in enumerate(loop.output_labels):
        if label in is_state or label in is_derivative:
            continue
        variables.append(Variable(label, vr_y + r, "output", "continuous",
                                  description=f"output {label}",
                                  dependencies=depends.get(label) if single else None))
    links = _links(names, values)
    event_entries, event_fixed = _event_entries(plan, names, values)
    kinds = []
    for k, ((block, label), value) in enumerate(zip(names, values)):
        if block == INPUTS and single:
            variables.append(Variable(label, vr_p + k, "input", "continuous", start=0.0,
                                      description=f"input {label}"))
            kinds.append("i")
        elif k in links or not math.isfinite(value):
            kinds.append("c")  # follows another entry, or infinite: no variable
        else:
            fixed = k in event_entries
            follower = [f for f, leader in links.items() if leader == k]
            note = (" (also the controller's, in its tuning functions (6))" if follower
                    else "")
            what = ("an instant of the block's events (fixed: the time events are "
                    "scheduled from it)" if fixed else "parameter")
            variables.append(Variable(f"{block}.{label}", vr_p + k, "parameter",
                                      "fixed" if fixed else "tunable", start=value,
                                      description=f"{block}: {what}{note}"))
            kinds.append("f" if fixed else "t")
    link = [-1] * n_p
    for follower, leader in links.items():
        link[leader] = follower
    tables = "\n\n".join([
        f"#define N_X {n_x}", f"#define N_Y {n_y}", f"#define N_P {n_p}",
        f"#define N_EP {len(event_entries)}", f"#define N_EF {len(event_fixed)}",
        f"#define VR_DX {vr_dx}u\n#define VR_Y {vr_y}u\n#define VR_P {vr_p}u\n"
        f"#define VR_END {vr_p + n_p}u",
        f'#define GUID "{guid}"',
        "/* the start values of the states and of the parameter vector */",
        c_array("double", "X_START", list(x0)),
        c_array("double", "P_START", values),
        "/* each entry of p: 't' tunable, 'f' fixed, 'i' an input, 'c' no variable "
        "(infinite, or following another entry) */",
        c_array("char", "P_KIND", kinds, fmt=lambda k: f"'{k}'" if k else "'c'"),
        "/* the entry of p that follows each one (-1: none) */",
        c_array("int", "P_LINK", link, fmt=str),
        "/* the time events: entries of p, and instants that are no entry */",
        c_array("int", "EVENT_P", event_entries, fmt=str),
        c_array("double", "EVENT_FIXED", event_fixed)])
    fields = ["double x[N_X > 0 ? N_X : 1];", "double p[N_P > 0 ? N_P : 1];",
              "double dx[N_X > 0 ? N_X : 1];", "double y[N_Y > 0 ? N_Y : 1];",
              "int valid;"]
    body = source.replace('#include <math.h>\n', "")
    text = "\n".join([banner, "#include <math.h>", "#include <string.h>", "",
                      '#include "fmi2Functions.h"', "", tables, "",
                      "/* the loop's equations, printed by hysteresis_ftc.codegen */",
                      body, common_source(kind="model-exchange", fields=fields),
                      model_exchange_source()])
    events = tuple(sorted({values[k] for k in event_entries} | set(event_fixed)))
    return ModelExchange(variables=variables, outputs=list(loop.output_labels), source=text,
                         events=events,
                         description=f"{loop.name}: {n_x} states, {n_y} outputs, "
                                     f"{len(events)} time events")

