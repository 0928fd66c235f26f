"""A block of a design's program: the paper's controller, a baseline, another design.

Every controller derived from :func:`~hysteresis_ftc.design_backstepping`
(the paper's, and the baselines that lack one of its ingredients) is this
one block with some inputs frozen, some outputs dropped, or another last
step; the designs of the field beside the paper's (dynamic surface,
command filtered, prescribed performance, Nussbaum) are this block of
their own program, with the filters' states when they have them. A
controller module declares its parameters and calls
:func:`controller_block`.
"""

from __future__ import annotations

import functools

import control as ct
import numpy as np
import sympy as sp

from ...declare import (
    Kernel,
    Param,
    Stage,
    Symbolic,
    T,
    attach,
    fail,
    input_symbols,
    param_symbols,
    state_symbols,
)
from ...design import StrictFeedbackModel, design_backstepping, equation_of, require_known_signs

__all__ = ["controller_block", "output_labels", "PARAMS", "MODEL", "NAME", "JACOBIAN",
           "check_model"]

def _symbolic_form(design, gain_expr, fixed, keep):
    """The design's equations and its exact command rate, for code generation.

    The design's straight-line program in canonical symbols: its named
    quantities become the temporaries ``_C<k>`` (the first two are the
    gain ``g`` and its rate ``g'``, as expressions of time), its states
    ``_X<k>``, the block's inputs ``_U<k>``, the parameters ``c``, ``Gamma``
    (row-major), the design's extra ones, then the values of the fixed
    inputs ``_P<k>`` (a fixed rate is zero). Returns ``(outputs, update,
    assignments)``, ``update`` being ``None`` without states.
    """
    model = design.model
    free = [k for k in range(len(design.input_symbols)) if k not in fixed]
    held = [k for k in sorted(fixed) if fixed[k] is not None]
    U = input_symbols(len(free))
    n_p = len(design.c) + len(design.Gamma) + len(design.extra)
    P = param_symbols(n_p + len(held))
    rates = design.state_rate_names
    lines = design.program.lines(design.output_names + rates)
    C = [sp.Symbol(f"_C{k}", real=True) for k in range(len(lines) + 2)]
    g = gain_expr.xreplace({sp.Symbol("t"): T})
    inputs = design.input_symbols
    canon = dict(zip(design.states, state_symbols(len(design.states))))
    canon.update({inputs[k]: u for k, u in zip(free, U)})
    canon.update({inputs[k]: P[n_p + i] for i, k in enumerate(held)})
    canon.update({inputs[k]: sp.Integer(0) for k in fixed if fixed[k] is None})
    canon.update(zip([*design.c, *design.Gamma, *design.extra], P))
    canon.update({model.t: T, design.g: C[0], design.g_dot: C[1]})
    assignments = [(C[0], g), (C[1], sp.diff(g, T))]
    for k, (name, expr) in enumerate(lines, start=2):
        assignments.append((C[k], expr.xreplace(canon)))
        canon[name] = C[k]
    outputs = [sp.sympify(design.output_names[k]).xreplace(canon) for k in keep]
    update = [sp.sympify(r).xreplace(canon) for r in rates] if rates else None
    return outputs, update, assignments


def _labels(design, fixed):
    """The names of the symbolic form's parameters and temporaries, with the
    paper's equation of each (see :class:`~hysteresis_ftc.declare.Symbolic`).

    The quantities of the field's other designs are named after their
    family: their equations are not the paper's."""
    model = design.model
    held = [k for k in sorted(fixed) if fixed[k] is not None]
    consts = [*design.c, *design.Gamma, *design.extra]
    names = {f"_P{k}": (s.name, "design constant") for k, s in enumerate(consts)}
    names.update({f"_P{len(consts) + i}": (design.input_symbols[k].name, "frozen")
                  for i, k in enumerate(held)})
    names["_C0"], names["_C1"] = ("g", equation_of("g", model.rho)), ("g_dot", "(8)")
    lines = design.program.lines(design.output_names + design.state_rate_names)
    family = design.family.replace("_", " ") + " design"
    for k, (sym, _) in enumerate(lines, start=2):
        name = sym.name.lstrip("_")
        names[f"_C{k}"] = (name, equation_of(name, model.rho)
                           if design.family == "backstepping" else family)
    return names


def _vec(base, n):
    return [f"{base}[{i}]" for i in range(n)]


def output_labels(design):
    """The signal names of the design's outputs, in the order of its ``output_names``."""
    model = design.model
    rho, q, m = model.rho, model.q, model.m
    return (_vec("uc", m) + _vec("uc_dot", m) + _vec("z", rho) + ["alpha_rho"]
            + _vec("tau", q) + _vec("omega", m + 1) + list(design.named.get("outputs", {})))


def controller_block(model, *, name, factory, consts, gain, jacobian, variant="paper",
                     fixed=None, keep=None, info=None, design=None, check_start=None):
    """A block of a design of ``model``: the paper's controller, a baseline or another design.

    Parameters
    ----------
    model : StrictFeedbackModel
    name, factory : str
        The block's name, and the public factory's for its record.
    consts : sequence of float
        ``c``, ``Gamma`` (row-major) and the design's extra parameters.
    gain : HighGain
    jacobian : {"auto", "symbolic", "differences"}
    variant : str, default="paper"
        The paper's design's last step (see
        :func:`~hysteresis_ftc.design_backstepping`), when ``design`` is not
        given.
    fixed : dict, optional
        Inputs of the paper's controller that the block does not read, by
        name (``"a_hat[0]"``): a value (a frozen estimate, passed to the code
        as a parameter) or ``None`` (a rate that is zero).
    keep : sequence of int, optional
        The design's outputs (``uc, uc_dot, z, alpha_rho, tau, omega`` and
        the design's own) the block gives; all by default.
    info : dict, optional
        More entries of the block's record.
    design : BacksteppingDesign, optional
        The design; the paper's (with ``variant``) by default. A design
        with states (filters) makes a block with those states, which start
        at the values the design's ``named["start"]`` gives at the loop's
        initial point (see ``_start`` below).
    check_start : callable, optional
        ``check_start(values)`` on the block's inputs at ``t = 0``, by name:
        raises the house error when the loop cannot start there (a funnel
        that does not hold the initial error).

    Returns
    -------
    control.NonlinearIOSystem
        Its record's ``params["_start"]`` is ``start(values) -> x0``: the
        block's initial state from the initial values of its inputs (by
        name; the rates are not read), which
        :func:`~hysteresis_ftc.systems.closed_loop` calls.
    """
    rho, q, m, nz = model.rho, model.q, model.m, model.nz
    design = design_backstepping(model, variant=variant) if design is None else design
    all_inputs = (_vec("x", rho) + _vec("xi", nz) + _vec("a_hat", q) + _vec("k_hat", m + 1)
                  + _vec("yr", rho + 2) + _vec("x_dot", rho) + _vec("xi_dot", nz)
                  + _vec("a_hat_dot", q) + _vec("k_hat_dot", m + 1))
    fixed = {all_inputs.index(k): v for k, v in (fixed or {}).items()}
    n_all = len(design.input_symbols)
    n_s = len(design.states)
    all_outputs = output_labels(design)
    n_out_all = len(all_outputs)
    keep = list(range(n_out_all)) if keep is None else list(keep)
    free = [k for k in range(n_all) if k not in fixed]
    held = [k for k in sorted(fixed) if fixed[k] is not None]
    full = [0.0] * n_all
    for k, value in fixed.items():
        full[k] = 0.0 if value is None else float(value)
    consts = [float(v) for v in consts]
    n_first_all = rho + nz + q + (m + 1) + (rho + 2)
    first = [i for i, k in enumerate(free) if k < n_first_all]
    g_value, g_rate = gain.value, gain.rate

    def expand(us):
        args = list(full)
        for k, u in zip(free, us):
            args[k] = u
        return args

    # the design's order of outputs: command outputs (all but uc_dot), then uc_dot
    command_out = list(range(m)) + list(range(2 * m, n_out_all))
    pick_command = [command_out.index(k) for k in keep if k in command_out]
    rate_keep = [k for k in keep if m <= k < 2 * m]

    def command_stage(t, xs, us):
        values = design.command_function(*xs, *expand(us), t, g_value(t), g_rate(t),
                                         *consts)
        return [values[i] for i in pick_command]

    def rate_stage(t, xs, us):
        values = design.rate_function(*xs, *expand(us), t, g_value(t), g_rate(t), *consts)
        return [values[k - m] for k in rate_keep]

    def update_stage(t, xs, us):
        return design.update_function(*xs, *expand(us), t, g_value(t), g_rate(t), *consts)

    def vexpand(t, us):
        args = [np.full(np.shape(t), v) for v in full]
        for k, u in zip(free, us):
            args[k] = u
        return args

    def v_command_stage(t, xs, us):
        values = design.vectorized_functions[0](*xs, *vexpand(t, us), t, gain.values(t),
                                                gain.rates(t), *consts)
        return [values[i] for i in pick_command]

    def v_rate_stage(t, xs, us):
        values = design.vectorized_functions[1](*xs, *vexpand(t, us), t, gain.values(t),
                                                gain.rates(t), *consts)
        return [values[k - m] for k in rate_keep]

    position = {k: i for i, k in enumerate(keep)}
    command_pos = [position[k] for k in keep if k in command_out]
    rate_pos = [position[k] for k in rate_keep]
    n_out, n_in = len(keep), len(free)

    def output(t, x, u, params):
        xl, ul = np.asarray(x, float).tolist(), u.tolist()
        y = np.empty(n_out)
        y[command_pos] = command_stage(t, xl, ul)
        y[rate_pos] = rate_stage(t, xl, ul)
        return y

    def update(t, x, u, params):
        return np.array(update_stage(t, np.asarray(x, float).tolist(),
                                     np.asarray(u, float).tolist()), dtype=float)

    if jacobian not in ("auto", "symbolic", "differences"):
        fail(factory, "jacobian", "one of 'auto', 'symbolic', 'differences'", jacobian)
    symbolic = jacobian == "symbolic" or (jacobian == "auto" and rho <= 4)
    design_rows = [command_out.index(k) if k in command_out else len(command_out) + k - m
                   for k in keep]
    columns = list(range(n_s)) + [n_s + k for k in free]

    def jacobian_symbolic(t, xs, us):
        J = np.array(design.jacobian_function(*xs, *expand(us), t, g_value(t), g_rate(t),
                                              *consts),
                     dtype=float).reshape(n_out_all + n_s, n_s + n_all)
        J = J[:, columns]
        H, F = J[keep], J[n_out_all:]
        return F[:, :n_s], F[:, n_s:], H[:, :n_s], H[:, n_s:]

    def jacobian_differences(t, xs, us):
        g, gd = g_value(t), g_rate(t)

        def every(xv, uv):
            args = (*xv, *expand(uv), t, g, gd, *consts)
            y = np.r_[design.command_function(*args), design.rate_function(*args)]
            f = design.update_function(*args) if n_s else []
            return np.r_[y[design_rows], f]

        point = [*xs, *us]
        J = np.empty((n_out + n_s, n_s + n_in))
        for i in range(n_s + n_in):
            h = 1e-6 * (1.0 + abs(point[i]))
            up, down = list(point), list(point)
            up[i] += h
            down[i] -= h
            J[:, i] = (every(up[:n_s], up[n_s:]) - every(down[:n_s], down[n_s:])) / (2 * h)
        H, F = J[:n_out], J[n_out:]
        return F[:, :n_s], F[:, n_s:], H[:, :n_s], H[:, n_s:]

    fixed_key = tuple(sorted((k, v is None) for k, v in fixed.items()))
    symbolic_form = Symbolic(
        key=("backstepping_controller", design.key, gain.expr, fixed_key, tuple(keep)),
        params=(*consts, *(full[k] for k in held)),
        build=functools.partial(_symbolic_form, design, gain.expr, fixed, tuple(keep)),
        labels=functools.partial(_labels, design, fixed))
    stages = [Stage(tuple(command_pos), tuple(first), command_stage, v_command_stage)]
    if rate_pos:
        stages.append(Stage(tuple(rate_pos), tuple(range(n_in)), rate_stage, v_rate_stage))
    kernel = Kernel(stages=tuple(stages), update=update_stage if n_s else None,
                    jacobian=jacobian_symbolic if symbolic else jacobian_differences,
                    name=name, symbolic=symbolic_form)
    free_labels = [all_inputs[k] for k in free]

    def start(values):
        """The block's initial state from its inputs' initial values, by name."""
        if check_start is not None:
            check_start(values)
        if not n_s:
            return np.zeros(0)
        us = [float(values.get(label, 0.0)) for label in free_labels]
        args = [0.0] * n_s + expand(us) + [0.0, g_value(0.0), g_rate(0.0), *consts]
        return np.array(design.initial_states(args), dtype=float)

    sys = ct.nlsys(update if n_s else None, output, name=name, inputs=free_labels,
                   outputs=[all_outputs[k] for k in keep],
                   states=list(design.state_labels) if n_s else None)
    return attach(sys, factory=factory, kernel=kernel, x0=np.zeros(n_s),
                  params=dict(model=model, gain=gain, jacobian=jacobian, _start=start,
                              **(info or {})))


#: The controller's numeric parameters; its derivation is its own (``_design``).
PARAMS = (
    Param("c", "Design gains ``c_1 .. c_rho`` of (6) and (8); one float is "
          "broadcast to every step.", low=0.0, closed="neither", kind="vector",
          size=lambda model: model.rho, scalar_ok=True,
          fill=lambda model: np.ones(model.rho), default_doc="all 1.0"),
    Param("Gamma", "The adaptation gain of (12), which the tuning functions of "
          "(6)-(8) contain; it must equal the one of :func:`adaptive_laws`.",
          kind="spd", size=lambda model: model.q),
)

_MODEL = ("model", "StrictFeedbackModel", "The declared plant class.")
_NAME = ("name", "str", "Block name used in the interconnection.")
_JACOBIAN = ("jacobian", '{"auto", "symbolic", "differences"}',
             "How the block's Jacobian is formed; see "
             ":func:`~hysteresis_ftc.blocks.backstepping_controller`.")
#: The ``(name, type, doc)`` entries of the arguments every design controller
#: takes besides its numeric parameters (see :func:`hysteresis_ftc.declare.factory`).
MODEL, NAME, JACOBIAN = _MODEL, _NAME, _JACOBIAN


def check_model(caller, model, *, signs=True):
    """``model``, checked to be a :class:`~hysteresis_ftc.StrictFeedbackModel`
    (with known control directions, unless ``signs`` is false)."""
    if not isinstance(model, StrictFeedbackModel):
        fail(caller, "model", "a StrictFeedbackModel", model, TypeError)
    return require_known_signs(caller, model) if signs else model
