"""A block of the backstepping design's program: the paper's controller or a baseline.

Every controller derived from :func:`~hysteresis_ftc.design_backstepping`
(the paper's, and the baselines that lack one of its ingredients) is this
one block with some inputs frozen, some outputs dropped, or another last
step; a controller module declares its parameters and calls
:func:`controller_block`.
"""

from __future__ import annotations

import functools

import numpy as np
import sympy as sp

from ...declare import (
    DeclaredSystem,
    Kernel,
    Param,
    Stage,
    Symbolic,
    T,
    attach,
    fail,
    input_symbols,
    param_symbols,
)
from ...design import StrictFeedbackModel, design_backstepping, equation_of

__all__ = ["controller_block", "PARAMS", "MODEL", "NAME", "JACOBIAN", "check_model"]

def _symbolic_form(model, gain_expr, variant, fixed, keep):
    """(5)-(11) and the exact command rate for code generation.

    The design's straight-line program in canonical symbols: its named
    quantities become the temporaries ``_C<k>`` (the first two are the
    gain ``g`` and its rate ``g'``, as expressions of time), the block's
    inputs ``_U<k>``, the parameters ``c``, ``Gamma`` (row-major), the
    variant's extra ones, then the values of the fixed inputs ``_P<k>``
    (a fixed rate is zero). Returns ``(outputs, None, assignments)``.
    """
    design = design_backstepping(model, variant=variant)
    free = [k for k in range(len(design.input_symbols)) if k not in fixed]
    held = [k for k in sorted(fixed) if fixed[k] is not None]
    U = input_symbols(len(free))
    n_p = len(design.c) + len(design.Gamma) + len(design.extra)
    P = param_symbols(n_p + len(held))
    lines = design.program.lines(design.output_names)
    C = [sp.Symbol(f"_C{k}", real=True) for k in range(len(lines) + 2)]
    g = gain_expr.xreplace({sp.Symbol("t"): T})
    inputs = design.input_symbols
    canon = {inputs[k]: u for k, u in zip(free, U)}
    canon.update({inputs[k]: P[n_p + i] for i, k in enumerate(held)})
    canon.update({inputs[k]: sp.Integer(0) for k in fixed if fixed[k] is None})
    canon.update(zip([*design.c, *design.Gamma, *design.extra], P))
    canon.update({model.t: T, design.g: C[0], design.g_dot: C[1]})
    assignments = [(C[0], g), (C[1], sp.diff(g, T))]
    for k, (name, expr) in enumerate(lines, start=2):
        assignments.append((C[k], expr.xreplace(canon)))
        canon[name] = C[k]
    outputs = [sp.sympify(design.output_names[k]).xreplace(canon) for k in keep]
    return outputs, None, assignments


def _labels(model, variant, fixed):
    """The names of the symbolic form's parameters and temporaries, with the
    paper's equation of each (see :class:`~hysteresis_ftc.declare.Symbolic`)."""
    design = design_backstepping(model, variant=variant)
    held = [k for k in sorted(fixed) if fixed[k] is not None]
    consts = [*design.c, *design.Gamma, *design.extra]
    names = {f"_P{k}": (s.name, "design constant") for k, s in enumerate(consts)}
    names.update({f"_P{len(consts) + i}": (design.input_symbols[k].name, "frozen")
                  for i, k in enumerate(held)})
    names["_C0"], names["_C1"] = ("g", equation_of("g", model.rho)), ("g_dot", "(8)")
    for k, (sym, _) in enumerate(design.program.lines(design.output_names), start=2):
        name = sym.name.lstrip("_")
        names[f"_C{k}"] = (name, equation_of(name, model.rho))
    return names


def _vec(base, n):
    return [f"{base}[{i}]" for i in range(n)]


def controller_block(model, *, name, factory, consts, gain, jacobian, variant="paper",
                     fixed=None, keep=None, info=None):
    """A block of the design of ``model``: the paper's controller or a baseline.

    Parameters
    ----------
    model : StrictFeedbackModel
    name, factory : str
        The block's name, and the public factory's for its record.
    consts : sequence of float
        ``c``, ``Gamma`` (row-major) and the variant's extra parameters.
    gain : HighGain
    jacobian : {"auto", "symbolic", "differences"}
    variant : str, default="paper"
        The design's last step (see :func:`~hysteresis_ftc.design_backstepping`).
    fixed : dict, optional
        Inputs of the paper's controller that the block does not read, by
        name (``"a_hat[0]"``): a value (a frozen estimate, passed to the code
        as a parameter) or ``None`` (a rate that is zero).
    keep : sequence of int, optional
        The design's outputs (``uc, uc_dot, z, alpha_rho, tau, omega``) the
        block gives; all by default.
    info : dict, optional
        More entries of the block's record.

    Returns
    -------
    control.NonlinearIOSystem
    """
    rho, q, m, nz = model.rho, model.q, model.m, model.nz
    design = design_backstepping(model, variant=variant)
    all_inputs = (_vec("x", rho) + _vec("xi", nz) + _vec("a_hat", q) + _vec("k_hat", m + 1)
                  + _vec("yr", rho + 2) + _vec("x_dot", rho) + _vec("xi_dot", nz)
                  + _vec("a_hat_dot", q) + _vec("k_hat_dot", m + 1))
    fixed = {all_inputs.index(k): v for k, v in (fixed or {}).items()}
    n_all = len(design.input_symbols)
    n_out_all = 3 * m + rho + 2 + q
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
        values = design.command_function(*expand(us), t, g_value(t), g_rate(t), *consts)
        return [values[i] for i in pick_command]

    def rate_stage(t, xs, us):
        values = design.rate_function(*expand(us), t, g_value(t), g_rate(t), *consts)
        return [values[k - m] for k in rate_keep]

    def vexpand(t, us):
        args = [np.full(np.shape(t), v) for v in full]
        for k, u in zip(free, us):
            args[k] = u
        return args

    def v_command_stage(t, xs, us):
        values = design.vectorized_functions[0](*vexpand(t, us), t, gain.values(t),
                                                gain.rates(t), *consts)
        return [values[i] for i in pick_command]

    def v_rate_stage(t, xs, us):
        values = design.vectorized_functions[1](*vexpand(t, us), t, gain.values(t),
                                                gain.rates(t), *consts)
        return [values[k - m] for k in rate_keep]

    position = {k: i for i, k in enumerate(keep)}
    command_pos = [position[k] for k in keep if k in command_out]
    rate_pos = [position[k] for k in rate_keep]
    n_out, n_in = len(keep), len(free)

    if jacobian not in ("auto", "symbolic", "differences"):
        fail(factory, "jacobian", "one of 'auto', 'symbolic', 'differences'", jacobian)
    symbolic = jacobian == "symbolic" or (jacobian == "auto" and rho <= 4)
    no_x, no_xu, no_y = np.zeros((0, 0)), np.zeros((0, n_in)), np.zeros((n_out, 0))
    design_rows = [command_out.index(k) if k in command_out else len(command_out) + k - m
                   for k in keep]

    def jacobian_symbolic(t, xs, us):
        J = np.array(design.jacobian_function(*expand(us), t, g_value(t), g_rate(t),
                                              *consts),
                     dtype=float).reshape(n_out_all, n_all)
        return no_x, no_xu, no_y, J[np.ix_(keep, free)]

    def jacobian_differences(t, xs, us):
        g, gd = g_value(t), g_rate(t)
        Hu = np.empty((n_out, n_in))
        for i in range(n_in):
            h = 1e-6 * (1.0 + abs(us[i]))
            up, down = list(us), list(us)
            up[i] += h
            down[i] -= h
            hi = (design.command_function(*expand(up), t, g, gd, *consts)
                  + design.rate_function(*expand(up), t, g, gd, *consts))
            lo = (design.command_function(*expand(down), t, g, gd, *consts)
                  + design.rate_function(*expand(down), t, g, gd, *consts))
            Hu[:, i] = (np.asarray(hi)[design_rows] - np.asarray(lo)[design_rows]) / (2 * h)
        return no_x, no_xu, no_y, Hu

    fixed_key = tuple(sorted((k, v is None) for k, v in fixed.items()))
    symbolic_form = Symbolic(
        key=("backstepping_controller", design.key, gain.expr, fixed_key, tuple(keep)),
        params=(*consts, *(full[k] for k in held)),
        build=functools.partial(_symbolic_form, model, gain.expr, variant, fixed,
                                tuple(keep)),
        labels=functools.partial(_labels, model, variant, fixed))
    stages = [Stage(tuple(command_pos), tuple(first), command_stage, v_command_stage)]
    if rate_pos:
        stages.append(Stage(tuple(rate_pos), tuple(range(n_in)), rate_stage, v_rate_stage))
    kernel = Kernel(stages=tuple(stages),
                    jacobian=jacobian_symbolic if symbolic else jacobian_differences,
                    name=name, symbolic=symbolic_form)
    all_outputs = (_vec("uc", m) + _vec("uc_dot", m) + _vec("z", rho) + ["alpha_rho"]
                   + _vec("tau", q) + _vec("omega", m + 1))
    sys = DeclaredSystem(kernel, name=name, inputs=[all_inputs[k] for k in free],
                         outputs=[all_outputs[k] for k in keep])
    return attach(sys, factory=factory, kernel=kernel,
                  params=dict(model=model, gain=gain, jacobian=jacobian, **(info or {})))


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


def check_model(caller, model):
    """``model``, checked to be a :class:`~hysteresis_ftc.StrictFeedbackModel`."""
    if not isinstance(model, StrictFeedbackModel):
        fail(caller, "model", "a StrictFeedbackModel", model, TypeError)
    return model
