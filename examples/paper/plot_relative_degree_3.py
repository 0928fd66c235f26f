r"""
A relative-degree-3 plant with zero dynamics
============================================

The design applies to any relative degree :math:`\rho` and to plants whose
zero dynamics :math:`\dot\xi = \psi(x, \xi) + \Phi(x, \xi) a` are
input-to-state stable with respect to :math:`x` (Assumption 4). This plant
has :math:`\rho = 3`, one zero-dynamics state and two actuators:

.. math::

    \dot x_1 &= x_2 + a\, x_1, \qquad
    \dot x_2 = x_3, \\
    \dot x_3 &= \xi + a\, x_2 + b_1 u_1 + b_2 (2 + \sin x_1)\, u_2, \\
    \dot \xi &= -\xi + x_1, \qquad y = x_1.

The zero dynamics :math:`\dot\xi = -\xi + x_1` are ISS (a stable linear
filter of :math:`x_1`). For :math:`\rho \ge 3` the last step of the design
carries the term that the paper's (8) omits (:ref:`notes-rho3`); the toolbox
derives it symbolically.
"""

# %%
# Declare the model
# -----------------
# What the controller knows: the regressors (row :math:`i` may depend on
# :math:`x_1 .. x_i` only), the input gains :math:`\beta_j`, the signs of
# :math:`b_j`, the drift :math:`\varphi_0` and the zero dynamics.
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc.failures import Stuck

x1, x2, x3, xi = sp.symbols("x1 x2 x3 xi")
model = hf.StrictFeedbackModel(
    x=[x1, x2, x3], phi=[x1, 0, x2], beta=[1, 2 + sp.sin(x1)], b_sign=[1, 1],
    phi0=xi, xi=[xi], psi=[-xi + x1], name="rho = 3")
print(model)
f, *_ = model.zero_dynamics()
print("zero dynamics: xi' =", f[0])

# %%
# The derived design
# ------------------
# :func:`~hysteresis_ftc.design_backstepping` derives the error coordinates
# (5), the stabilising functions (6), (8) and the tuning functions (9). The
# last one, :math:`\tau_3 = \sum_i \omega_i z_i`, drives the update law (12).
design = hf.design_backstepping(model)
for i, z in enumerate(design.z, start=1):
    print(f"z_{i} has {sp.count_ops(z)} operations")
print("tau_3 =", sp.count_ops(design.tau[-1][0]), "operations")

# %%
# Track a reference while the second actuator sticks
# --------------------------------------------------
# True values only the plant knows: :math:`a = 1`, :math:`b = (1, 1)`. The
# estimate starts at :math:`\hat a = 0.5`; the second actuator sticks at
# 0.5 from :math:`t = 3` s (one of two may: Assumption 2).
loop = hf.systems.closed_loop(
    model, a=[1.0], a_hat0=[0.5], c=[2, 2, 2], Gamma=1.0, Gamma_k=1.0,
    reference=0.5 * sp.sin(model.t), x0=[0.2, 0.0, 0.0], xi0=[1.0],
    failures=[None, Stuck(at=3.0, value=0.5)])
resp = hf.simulate(loop, 6.0, n_points=601)

fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), layout="constrained", sharex=True)
t, out = resp.time, resp.outputs
axes[0].plot(t, out["y"], label="$y$")
axes[0].plot(t, out["y_r"], "--", label="$y_r$")
axes[0].plot(t, out["e"], label="$e$")
axes[0].set(ylabel="$y$, $y_r$, $e$", title="output, reference and error")
axes[1].plot(t, out["xi[0]"], label=r"$\xi$ (zero dynamics)")
axes[1].plot(t, out["a_hat[0]"], label=r"$\hat a$")
axes[1].set(ylabel=r"$\xi$, $\hat a$", title="zero-dynamics state and estimate")
axes[2].plot(t, out["u[0]"], label="$u_1$")
axes[2].plot(t, out["u[1]"], label="$u_2$ (stuck from 3 s)")
axes[2].set(ylabel="$u_j$", title="actuator outputs", xlabel="t [s]")
for ax in axes:
    ax.axvline(3.0, color="k", lw=0.8, ls=":")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, alpha=0.3)

e = np.abs(np.asarray(out["e"]))
print(f"max |e| over the last second: {e[t >= 5.0].max():.2e}")
print(f"|xi| at the end: {abs(out['xi[0]'][-1]):.3f} (bounded, as the ISS zero "
      "dynamics promise)")

plt.show()
