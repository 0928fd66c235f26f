"""Adaptive backstepping controller with three high-gain terms, (5)-(11)."""

from __future__ import annotations

from typing import Any

import control as ct

from ... import gains as _gains
from ...declare import check_name, check_values, factory
from ...design import StrictFeedbackModel
from ._design_block import MODEL, NAME, PARAMS, check_model, controller_block

__all__ = ["backstepping_controller"]

_CALLER = "backstepping_controller"


@factory(PARAMS, before=[MODEL, NAME], after=[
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
def backstepping_controller(model: StrictFeedbackModel, *, name: str = "controller",
                            c: Any = None, Gamma: Any = 1.0, gain: Any = "bounded",
                            jacobian: str = "auto") -> ct.NonlinearIOSystem:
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
    model = check_model(_CALLER, model)
    name = check_name(_CALLER, name)
    checked = check_values(_CALLER, PARAMS, dict(c=c, Gamma=Gamma), model)
    c, Gamma = checked["c"], checked["Gamma"]
    gain = _gains.by_name(gain, caller=_CALLER)

    return controller_block(model, name=name, factory=_CALLER,
                            consts=[*c.tolist(), *Gamma.reshape(-1).tolist()], gain=gain,
                            jacobian=jacobian, info=dict(c=c, Gamma=Gamma))
