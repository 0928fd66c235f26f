r"""
The field's designs beside the paper's
======================================

Papers on adaptive compensation of hysteretic actuator failures compare
against, and build on, four families of designs besides tuning-function
backstepping: dynamic surface control and command-filtered backstepping
(filters instead of the virtual controls' derivatives), prescribed
performance (a funnel stated in advance) and Nussbaum gains (unknown control
directions). Each is here with the paper's failure compensation kept (the
:math:`\hat k` laws and the high-gain terms of (8)), so that the comparison
measures what each family changes. This example runs them in Case 3 of the
paper (:math:`u_2` stuck at 40 from 3 s, :math:`u_1` at 40 % from 6 s) and
then tracks the plant with :math:`b = [1, 1]` and with :math:`b = [-1, -1]`
with one Nussbaum controller that is not told which.
"""

# %%
# Five controllers on Case 3
# --------------------------
# The filter constants are fast against the loop's :math:`c_i = 60`
# (5 ms, 500 rad/s); the funnel starts at 1 (the initial error is 0.3) and
# narrows as :math:`e^{-t}` to 0.01, below the paper's error floors.
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.systems import closed_loop, paper

model, p = paper.model(), paper.PARAMETERS
common = dict(c=p["c"], Gamma=p["Gamma"])
controllers = {
    "paper (tuning functions)": None,
    "dynamic surface": blocks.dynamic_surface_controller(model, tau=0.005, **common),
    "command filtered": blocks.command_filtered_controller(model, omega=500.0, zeta=1.0,
                                                           **common),
    "prescribed performance": blocks.prescribed_performance_controller(
        model, rho0=1.0, rho_inf=0.01, l=1.0, **common),
    "Nussbaum": blocks.nussbaum_controller(model, **common),
}
T = 8.0
runs = {}
for label, ctrl in controllers.items():
    loop = paper.closed_loop_case(3, **({} if ctrl is None else {"controller": ctrl}))
    runs[label] = hf.simulate(loop, T, n_points=8001)

fig, ax = plt.subplots(figsize=(8, 4.2), layout="constrained")
for label, r in runs.items():
    ax.semilogy(r.time, np.abs(r.outputs["e"]) + 1e-9, lw=0.9, label=label)
    e = np.abs(r.outputs["e"])
    print(f"{label:26s} max |e| over the last second {e[r.time >= T - 1].max():.1e}, "
          f"after the start-up {e[r.time >= 1.0].max():.1e}")
funnel = runs["prescribed performance"].outputs["funnel"]
ax.semilogy(runs["prescribed performance"].time, funnel, "k--", lw=1.0,
            label=r"funnel $\varrho(t)$")
for at in (3.0, 6.0):
    ax.axvline(at, color="k", lw=0.6, ls=":")
ax.set(xlabel="t [s]", ylabel="$|e| = |y - y_r|$", ylim=(1e-8, 1.0),
       title="Case 3: $u_2$ stuck from 3 s, $u_1$ at 40 % from 6 s")
ax.legend(fontsize=8, ncol=2, loc="lower left")
ax.grid(True, alpha=0.3)

# %%
# The funnel holds because the design works on the transformed error
# :math:`\varepsilon = \operatorname{artanh}(e / \varrho)`, finite only
# inside it: the error is pressed far below the paper's floor, at the price
# of a gain of about :math:`c_1 / \varrho_\infty` near the end. The filtered
# designs track like the paper's (their floors differ by the filtering
# error), the Nussbaum gain like the paper's :math:`\hat k_1`.
#
# One controller, either direction
# --------------------------------
# Declared with ``b_sign=None``, the model no longer tells the controller the
# signs of :math:`b_j`. Every controller that multiplies by
# :math:`\mathrm{sign}(b_j)` refuses it; the Nussbaum controller replaces the
# sign and :math:`\hat k_1` by :math:`N(\hat k_1) = \hat k_1^2 \cos \hat k_1`,
# whose argument follows the paper's law (13), here at the rate
# :math:`\Gamma_{k,11} = 0.01`.
x1, x2 = sp.symbols("x1 x2")
unsigned = hf.StrictFeedbackModel(
    x=[x1, x2], phi=[1 + x1**2, 1 + sp.sin(x1)],
    beta=[sp.Float(1.9) + sp.Float(0.1) * sp.sin(x1), sp.exp(x1)], b_sign=None,
    delta=sp.Float(0.4) * x1**2, name="(25), unknown directions")
nussbaum = blocks.nussbaum_controller(unsigned, **common)

fig, (ax_e, ax_n) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, layout="constrained")
for b in ([1.0, 1.0], [-1.0, -1.0]):
    loop = closed_loop(unsigned, a=[2.0], b=b, eta=paper.TRUTH["eta"], x0=p["x0"],
                       a_hat0=p["a_hat0"], k_hat0=p["k_hat0"],
                       Gamma_k=[0.01, p["Gamma_k"], p["Gamma_k"]], controller=nussbaum,
                       iss="off")
    r = hf.simulate(loop, 2.0, n_points=2001)
    kappa = np.asarray(r.outputs["k_hat[0]"])
    e = np.abs(r.outputs["e"])
    print(f"b = {b}: N(k_1) ends at {kappa[-1]**2 * np.cos(kappa[-1]):+.2f}, "
          f"max |e| after 0.5 s {e[r.time >= 0.5].max():.1e}")
    ax_e.semilogy(r.time, e, label=f"$b = {b}$")
    ax_n.plot(r.time, kappa**2 * np.cos(kappa), label=f"$b = {b}$")
ax_e.set(ylabel="$|e|$", title="the same Nussbaum controller, either sign of $b$")
ax_n.set(xlabel="t [s]", ylabel=r"$N(\hat k_1)$")
for a in (ax_e, ax_n):
    a.legend(fontsize=8)
    a.grid(True, alpha=0.3)

plt.show()
