"""Adaptive backstepping controller with three high-gain terms, (5)-(11)."""

from __future__ import annotations

import functools

import control as ct
import numpy as np
import sympy as sp

from .. import gains as _gains
from .._design import design_backstepping
from .. import _kernel as cg
from .._kernel import Kernel, Stage
from .._meta import attach
from .._model import StrictFeedbackModel
from .._law import factory
from .._params import Param, check_values
from .._validation import check_name, fail

__all__ = ["backstepping_controller"]

_CALLER = "backstepping_controller"


def _symbolic_form(model, gain_expr):
    """(5)-(11) and the exact command rate for code generation.

    The design's straight-line program in canonical symbols: its named
    quantities become the temporaries ``_C<k>`` (the first two are the
    gain ``g`` and its rate ``g'``, as expressions of time), the inputs
    ``_U<k>``, the parameters ``c`` then ``Gamma`` (row-major) ``_P<k>``.
    Returns ``(outputs, None, assignments)``.
    """
    design = design_backstepping(model)
    U = cg.input_symbols(len(design.input_symbols))
    P = cg.param_symbols(len(design.c) + len(design.Gamma))
    lines = design.program.lines(design.output_names)
    C = [sp.Symbol(f"_C{k}", real=True) for k in range(len(lines) + 2)]
    g = gain_expr.xreplace({sp.Symbol("t"): cg.T})
    canon = dict(zip(design.input_symbols, U))
    canon.update(zip([*design.c, *design.Gamma], P))
    canon.update({model.t: cg.T, design.g: C[0], design.g_dot: C[1]})
    assignments = [(C[0], g), (C[1], sp.diff(g, cg.T))]
    for k, (name, expr) in enumerate(lines, start=2):
        assignments.append((C[k], expr.xreplace(canon)))
        canon[name] = C[k]
    outputs = [sp.sympify(e).xreplace(canon) for e in design.output_names]
    return outputs, None, assignments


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


@factory(PARAMS, before=[
    ("model", "StrictFeedbackModel", "The declared plant class."),
    ("name", "str", "Block name used in the interconnection.")], after=[
    ("gain", "HighGain or str", "The high-gain function ``exp(f(t))`` of (8); see "
     ":mod:`hysteresis_ftc.gains`."),
    ("jacobian", '{"auto", "symbolic", "differences"}',
     "How the block's Jacobian (for the stiff solvers of "
     ":func:`hysteresis_ftc.simulate` on the ``\"python\"`` back end) is formed: "
     "``\"symbolic\"`` derives it exactly from the design's program (one reverse "
     "sweep per output) and compiles it, once per model, on its first use, at a "
     "cost that grows with ``rho`` (measured: under 0.2 s up to ``rho = 3``, "
     "0.4-0.9 s at ``rho = 4``, 3-6 s at ``rho = 6``); ``\"differences\"`` takes "
     "central differences of the compiled command and rate functions (no set-up, "
     "about 2 n_inputs evaluations each time). ``\"auto\"`` is symbolic for "
     "``rho <= 4``.")])
def backstepping_controller(model, *, name="controller", c=None, Gamma=1.0,
                            gain="bounded", jacobian="auto"):
    """Adaptive backstepping controller of the paper, (5)-(11).

    The stabilising functions, regressors and tuning functions are derived
    for ``model`` as a straight-line program (once per structure, cached on
    disk; see :func:`~hysteresis_ftc.design_backstepping`), from which the
    loop's generated code and, on first use, scalar Python code are made.
    The final stabilising function (8) carries the three high-gain terms
    ``-exp(f) z_rho``, ``-exp(f) delta^2 z_rho`` and
    ``-exp(f) sum beta_j^2 z_rho`` against the disturbance, the modelling
    error and the hysteresis; the command is the law (11),
    ``uc_j = sign(b_j) / beta_j(x) * k_hat^T omega``.

    Parameters
    ----------
    {parameters}

    Returns
    -------
    control.NonlinearIOSystem
        No state. Inputs, in order: ``x[i]``, ``xi[i]``, ``a_hat[i]``,
        ``k_hat[i]``, ``yr[k]`` (``k = 0 .. rho + 1``), then the rates
        ``x_dot[i]``, ``xi_dot[i]``, ``a_hat_dot[i]``, ``k_hat_dot[i]``.
        Outputs: the commands ``uc[j]`` (11) and their exact derivatives
        ``uc_dot[j]`` (Theory, item 5), and the diagnostics ``z[i]`` (5),
        ``alpha_rho`` (8), ``tau[i]`` (``tau_rho``, (9)) and ``omega[i]`` (10).
    """
    if not isinstance(model, StrictFeedbackModel):
        fail(_CALLER, "model", "a StrictFeedbackModel", model, TypeError)
    name = check_name(_CALLER, name)
    rho, q, m, nz = model.rho, model.q, model.m, model.nz
    checked = check_values(_CALLER, PARAMS, dict(c=c, Gamma=Gamma), model)
    c, Gamma = checked["c"], checked["Gamma"]
    gain = _gains.by_name(gain, caller=_CALLER)

    design = design_backstepping(model)

    # Python functions of the program, made on first use only (the "numba"
    # back end generates its own code from the same program).
    def command(*args):
        return design.command_function(*args)

    def rate(*args):
        return design.rate_function(*args)

    consts = [*c.tolist(), *Gamma.reshape(-1).tolist()]
    n_first = rho + nz + q + (m + 1) + (rho + 2)
    g_value, g_rate = gain.value, gain.rate

    def command_stage(t, xs, us):
        return command(*us, t, g_value(t), g_rate(t), *consts)

    def rate_stage(t, xs, us):
        return rate(*us, t, g_value(t), g_rate(t), *consts)

    def vargs(t, us):
        return [*us, t, gain.values(t), gain.rates(t), *consts]

    def v_command_stage(t, xs, us):
        return design.vectorized_functions[0](*vargs(t, us))

    def v_rate_stage(t, xs, us):
        return design.vectorized_functions[1](*vargs(t, us))

    n_out = 3 * m + rho + 2 + q
    n_in = n_first + rho + nz + q + m + 1
    order = list(range(m)) + list(range(2 * m, n_out)) + list(range(m, 2 * m))

    def output(t, x, u, params):
        ul = u.tolist()
        y = np.empty(n_out)
        y[order] = command_stage(t, (), ul) + rate_stage(t, (), ul)
        return y

    if jacobian not in ("auto", "symbolic", "differences"):
        fail(_CALLER, "jacobian", "one of 'auto', 'symbolic', 'differences'", jacobian)
    symbolic = jacobian == "symbolic" or (jacobian == "auto" and rho <= 4)
    no_x, no_xu, no_y = np.zeros((0, 0)), np.zeros((0, n_in)), np.zeros((n_out, 0))

    def jacobian_symbolic(t, xs, us):
        Hu = np.array(design.jacobian_function(*us, t, g_value(t), g_rate(t), *consts),
                      dtype=float).reshape(n_out, n_in)
        return no_x, no_xu, no_y, Hu

    def jacobian_differences(t, xs, us):
        g, gd = g_value(t), g_rate(t)
        Hu = np.empty((n_out, n_in))
        for k in range(n_in):
            h = 1e-6 * (1.0 + abs(us[k]))
            up, down = list(us), list(us)
            up[k] += h
            down[k] -= h
            Hu[order, k] = (np.subtract(command(*up, t, g, gd, *consts)
                                        + rate(*up, t, g, gd, *consts),
                                        command(*down, t, g, gd, *consts)
                                        + rate(*down, t, g, gd, *consts)) / (2 * h))
        return no_x, no_xu, no_y, Hu

    kernel = Kernel(
        stages=(Stage(tuple(order[: n_out - m]), tuple(range(n_first)),
                      command_stage, v_command_stage),
                Stage(tuple(range(m, 2 * m)), tuple(range(n_in)), rate_stage,
                      v_rate_stage)),
        jacobian=jacobian_symbolic if symbolic else jacobian_differences, name=name,
        symbolic=cg.Symbolic(key=("backstepping_controller", design.key, gain.expr),
                             params=tuple(consts),
                             build=functools.partial(_symbolic_form, model, gain.expr)))

    def vec(base, n):
        return [f"{base}[{i}]" for i in range(n)]

    inputs = (vec("x", rho) + vec("xi", nz) + vec("a_hat", q) + vec("k_hat", m + 1)
              + vec("yr", rho + 2) + vec("x_dot", rho) + vec("xi_dot", nz)
              + vec("a_hat_dot", q) + vec("k_hat_dot", m + 1))
    outputs = (vec("uc", m) + vec("uc_dot", m) + vec("z", rho) + ["alpha_rho"]
               + vec("tau", q) + vec("omega", m + 1))
    sys = ct.nlsys(None, output, name=name, inputs=inputs, outputs=outputs,
                   )
    return attach(sys, factory="backstepping_controller", kernel=kernel,
                  params=dict(model=model, c=c, Gamma=Gamma, gain=gain,
                              jacobian=jacobian))
