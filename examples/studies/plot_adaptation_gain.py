r"""
The adaptation gain and the error floor
=======================================

The paper says the tracking error "ultimately vanishes" in its 10 s runs. It
does not (:ref:`notes-error-floor`): with :math:`\hat a(0) = 1.5` against
the true :math:`\theta = 2` and :math:`\Gamma = 0.0005`, the estimate barely
moves, and the first backstepping step leaves an error of about

.. math::

    |z_1| \approx \frac{|\theta - \hat a|\, \varphi_1(x_1)}{c_1}
           \le \frac{0.5 \cdot 2}{60} \approx 1.7 \cdot 10^{-2}.

This is a property of the design and of its parameters, not a bug: a larger
:math:`\Gamma` in the update law (12) lowers the floor. Here Case 1 runs for
4 s under three values of :math:`\Gamma`.
"""

# %%
# Case 1 under three adaptation gains
# -----------------------------------
import matplotlib.pyplot as plt
import numpy as np

from hysteresis_ftc.studies.paper import run_case
from hysteresis_ftc.systems import paper

theta = paper.TRUTH["a"][0]
c1 = paper.PARAMETERS["c"][0]
Gammas = [5e-4, 5e-3, 5e-2]
runs = {G: run_case(1, t_final=4.0, n_points=801, Gamma=G) for G in Gammas}

fig, axes = plt.subplots(2, 1, figsize=(7, 6), layout="constrained", sharex=True)
for G, resp in runs.items():
    axes[0].semilogy(resp.time, np.abs(resp.outputs["e"]) + 1e-12, lw=0.8,
                     label=rf"$\Gamma = {G:g}$")
    axes[1].plot(resp.time, resp.outputs["a_hat[0]"], label=rf"$\Gamma = {G:g}$")
axes[1].axhline(theta, color="k", ls=":", lw=0.8, label=r"true $\theta$")
axes[0].set(ylabel="$|e|$", ylim=(1e-6, 1), title="tracking error")
axes[1].set(ylabel=r"$\hat a$", xlabel="t [s]", title="parameter estimate")
for ax in axes:
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(True, alpha=0.3)

# %%
# The floor against the estimation error
# --------------------------------------
# Over the last second, the largest error next to the first-step residual
# :math:`|\theta - \hat a(T)| \max \varphi_1 / c_1` with
# :math:`\max \varphi_1 = 1 + \max y_r^2 = 2`. For the paper's
# :math:`\Gamma` the two agree in size: the floor is the estimation error.
# Once :math:`\hat a` has converged, what is left is the residual of the
# bounded high gain against the hysteresis and the modelling error.
floors, predicted = [], []
for G, resp in runs.items():
    e = np.abs(np.asarray(resp.outputs["e"]))
    floor = e[resp.time >= 3.0].max()
    a_hat = resp.outputs["a_hat[0]"][-1]
    floors.append(floor)
    predicted.append(abs(theta - a_hat) * 2.0 / c1)
    print(f"Gamma = {G:<7g} max |e| on [3, 4] s = {floor:.2e}   "
          f"a_hat(4) = {a_hat:.4f}   first-step residual = {predicted[-1]:.2e}")

fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
ax.loglog(Gammas, floors, "o-", label="max $|e|$ over the last second")
ax.loglog(Gammas, predicted, "s--", label=r"$|\theta - \hat a(T)| \cdot 2 / c_1$")
ax.set(xlabel=r"adaptation gain $\Gamma$", ylabel="error floor",
       title="error floor against the adaptation gain")
ax.legend(fontsize=8)
ax.grid(True, which="both", alpha=0.3)

plt.show()
