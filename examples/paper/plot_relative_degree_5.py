r"""
A relative-degree-5 chain: what high-order loops need
=====================================================

Backstepping is known for its "explosion of complexity": each step
differentiates the previous stabilising function, so the expressions of a
tree-based derivation multiply with the relative degree :math:`\rho`. The
toolbox keeps the design as a straight-line program of named quantities
and differentiates by the chain rule over it, so a :math:`\rho = 5` loop
is derived in well under a second (the Performance page has the figures).

A design that is right at every relative degree does not run at every
tuning, though. This chain has :math:`\rho = 5`, one unknown parameter and
two actuators:

.. math::

    \dot x_1 &= x_2 + a \frac{x_1^2}{1 + x_1^2}, \qquad
    \dot x_i = x_{i+1} + a \frac{\sin(x_{i-1})\, x_i}{3}, \quad i = 2 .. 4, \\
    \dot x_5 &= a \frac{\sin(x_4)\, x_5}{3}
        + b_1 \left(1 + \frac{x_1^2}{2}\right) u_1 + b_2 (2 + \cos x_1)\, u_2 .
"""

# %%
# Declare the chain and derive its design
# ---------------------------------------
# The design is a program: each :math:`z_i`, :math:`\alpha_i`,
# :math:`\omega_i`, :math:`\tau_i` and each partial derivative of
# :math:`\alpha_{i-1}` that step :math:`i` needs is a named quantity
# defined by a few earlier ones.
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc.failures import Stuck
from hysteresis_ftc.systems import closed_loop

x = sp.symbols("x1:6")
model = hf.StrictFeedbackModel(
    x=list(x), phi=[x[0]**2 / (1 + x[0]**2)] + [sp.sin(x[i - 1]) * x[i] / 3
                                               for i in range(1, 5)],
    beta=[1 + x[0]**2 / 2, 2 + sp.cos(x[0])], b_sign=[1, 1], name="rho = 5 chain")
design = hf.design_backstepping(model)
print(f"{len(design.program)} assignments, among them", design.named["z"],
      design.named["alpha"])
print("the partial derivatives of alpha_4 that step 5 uses:",
      sorted(str(s) for s in design.program.lines(design.named["alpha"])[-1][1].free_symbols
             if str(s).startswith("_dalpha4")))

# %%
# The adaptation gain decides whether the loop runs
# -------------------------------------------------
# The tuning functions put :math:`\frac{\partial \alpha_{i-1}}{\partial \hat a}
# \Gamma \tau_i` and :math:`z_k \frac{\partial \alpha_{k-1}}{\partial \hat a}
# \Gamma \omega_i` into every step: products of two quantities that each grow
# with the state, so the degree of :math:`\alpha_i` in the errors roughly
# doubles per step, with a weight that grows with :math:`\Gamma`. At
# :math:`\rho = 5` and :math:`\Gamma = 1` these terms make the loop so stiff
# that the solver runs out of steps; :math:`\Gamma = 0.1` runs.
#
# The loop also starts on the error coordinates' zero, :math:`z(0) = 0`:
# with :math:`x(0) = 0` the errors start at multiples of the reference's
# derivatives, :math:`z_i(0) \sim y_r^{(i-1)}(0)`, which the nested terms
# amplify. Each :math:`z_i` is :math:`x_i` minus a function of
# :math:`x_1 .. x_{i-1}`, so the initial :math:`x_i` follow one by one.
t = model.t


def run(Gamma, t_final=8.0):
    loop = closed_loop(model, a=[0.5], b=[1.0, 0.8], c=[2.0] * 5, Gamma=Gamma,
                       Gamma_k=0.1, reference=sp.sin(t) / 2, iss="off",
                       failures=[None, Stuck(at=4.0, value=0.2)])
    x0 = hf.initial_state(loop)
    out, states = loop.output_labels, loop.state_labels
    for i in range(5):
        x0[states.index(f"plant_x[{i}]")] -= loop.output(0.0, x0, [])[out.index(f"z[{i}]")]
    return hf.simulate(loop, t_final, initial=x0, n_points=801)


for Gamma in (1.0, 0.1):
    try:
        resp = run(Gamma)
        print(f"Gamma = {Gamma}: ran to t = {resp.time[-1]:.1f} s")
    except hf.SimulationError as exc:
        print(f"Gamma = {Gamma}: stopped at t = {exc.t_reached:.2f} s ({exc.solver_message})")

# %%
# The loop that runs
# ------------------
# Tracking through the failure of the second actuator (stuck at 0.2 from
# t = 4 s), and the five error coordinates.
fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), layout="constrained", sharex=True)
tt, out = resp.time, resp.outputs
axes[0].plot(tt, out["y"], label="$y$")
axes[0].plot(tt, out["y_r"], "--", label="$y_r$")
axes[0].plot(tt, out["e"], label="$e$")
axes[0].set(ylabel="$y$, $y_r$, $e$",
            title=r"$\rho = 5$, $c_i = 2$, $\Gamma = \Gamma_k = 0.1$")
for i in range(5):
    axes[1].plot(tt, out[f"z[{i}]"], label=f"$z_{i + 1}$")
axes[1].set(ylabel="$z_i$", title="error coordinates (5)")
axes[2].plot(tt, out["u[0]"], label="$u_1$")
axes[2].plot(tt, out["u[1]"], label="$u_2$ (stuck from 4 s)")
axes[2].set(ylabel="$u_j$", title="actuator outputs", xlabel="t [s]")
for ax in axes:
    ax.axvline(4.0, color="k", lw=0.8, ls=":")
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    ax.grid(True, alpha=0.3)

e = np.abs(np.asarray(out["e"]))
print(f"max |e| over the last 2 s: {e[tt >= 6.0].max():.1e}")

plt.show()
