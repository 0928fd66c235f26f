r"""
Each type of actuator failure on a small loop
=============================================

After an unknown instant :math:`t_{jF}` actuator :math:`j` delivers
:math:`u_j = \rho_j v_j + u_{kj}` with :math:`\rho_j u_{kj} = 0` (the failure
model (3) in its corrected form, :ref:`notes-smaller-slips`):

* healthy, :math:`\rho_j = 1`;
* partial loss of effectiveness (PLOE), :math:`0 < \rho_j < 1`:
  :class:`~hysteresis_ftc.failures.PartialLoss`;
* total loss of effectiveness (TLOE), stuck at :math:`u_{kj}`:
  :class:`~hysteresis_ftc.failures.Stuck`, and the floating actuator,
  stuck at :math:`u_{kj} = 0`.

The same two-input plant of relative degree 2 runs under each, with the
first actuator failing at :math:`t = 1.5` s; the controller is not told.
"""

# %%
# The plant and the loop
# ----------------------
# :math:`\dot x_1 = x_2 + a x_1^2`, :math:`\dot x_2 = b_1 u_1 + b_2 (1 +
# x_1^2) u_2`, with the true :math:`a = 0.5` and :math:`b = (1, 1)` known
# only to the plant block.
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc.failures import PartialLoss, Stuck

x1, x2 = sp.symbols("x1 x2")
model = hf.StrictFeedbackModel(x=[x1, x2], phi=[x1**2, 0],
                               beta=[1, 1 + x1**2], b_sign=[1, 1])

scenarios = {
    "healthy": None,
    "PLOE, 30 % left": PartialLoss(at=1.5, rho=0.3),
    "TLOE, stuck at 1": Stuck(at=1.5, value=1.0),
    "floating (stuck at 0)": Stuck(at=1.5, value=0.0),
}

responses = {}
for label, failure in scenarios.items():
    loop = hf.systems.closed_loop(model, a=[0.5], c=[5, 5], Gamma=1.0,
                                  Gamma_k=1.0, failures=[failure, None])
    responses[label] = hf.simulate(loop, 4.0, n_points=401)

# %%
# Tracking error and actuator outputs
# -----------------------------------
# The error shows a short transient at the failure and returns to the
# floor the bounded high gain leaves. The first actuator's output ``u[0]``
# shows the failure itself; the second actuator takes over the load
# (``u[1]``), which is what Assumption 2 asks for: at most :math:`m - 1`
# actuators may be stuck at once.
fig, axes = plt.subplots(3, 1, figsize=(7, 7.5), layout="constrained", sharex=True)
for label, resp in responses.items():
    t, out = resp.time, resp.outputs
    axes[0].plot(t, out["e"], label=label)
    axes[1].plot(t, out["u[0]"], label=label)
    axes[2].plot(t, out["u[1]"], label=label)
axes[0].set(ylabel="$e = y - y_r$", title="tracking error")
axes[1].set(ylabel="$u_1$", title="first actuator (fails at t = 1.5 s)")
axes[2].set(ylabel="$u_2$", title="second actuator (healthy)", xlabel="t [s]")
for ax in axes:
    ax.axvline(1.5, color="k", lw=0.8, ls=":")
    ax.grid(True, alpha=0.3)
axes[0].legend(loc="upper right", fontsize=8)

# %%
# The error after the failure
# ---------------------------
# The largest error over the last second, for each scenario:
for label, resp in responses.items():
    e = np.asarray(resp.outputs["e"])
    late = resp.time >= resp.time[-1] - 1.0
    print(f"{label:24s} max |e| over the last second = {np.max(np.abs(e[late])):.4f}")

# %%
# Two stuck actuators out of two are refused
# ------------------------------------------
# Assumption 2 allows at most :math:`m - 1` total losses of effectiveness;
# :func:`~hysteresis_ftc.systems.closed_loop` says so instead of simulating
# a loop that cannot be controlled.
try:
    hf.systems.closed_loop(model, failures=[Stuck(at=1.0), Stuck(at=2.0)])
except ValueError as exc:
    print(exc)

plt.show()
