r"""
A small sensitivity study: the adaptation gain
==============================================

:mod:`hysteresis_ftc.studies.sweep` runs parameter studies on a closed
loop: a :class:`~hysteresis_ftc.studies.sweep.Loop` (here the paper's Case
1), a design (one-at-a-time sweeps, grids, local sensitivity, Morris,
Sobol, FAST), the simulation options and the metrics. Every parameter name
and value is checked before the first run starts; the result is a tidy
table with one row per run.

This study varies the adaptation gain :math:`\Gamma` of the update law
(12) over four decades around the paper's :math:`\Gamma = 5 \cdot 10^{-4}`,
on a 2 s horizon, one run after another (the serial engine; ``"joblib"``
and ``"dask"`` run the same study in parallel).
"""

# %%
# The study
# ---------
# Parameters are named by block and parameter, as in the loop's block
# records: ``"adaptation.Gamma"``, ``"controller.c[0]"``, ``"plant.a[0]"``.
# The default metrics are the integral of the squared tracking error
# (``ise``) and the largest :math:`|e|` over the last ``window`` seconds
# (``max_abs_e_final``); the table also carries the peak and total
# variation of each command and the final estimates.
import matplotlib.pyplot as plt

from hysteresis_ftc.studies.sweep import Loop, OneAtATime, Study, plot_sweep

gammas = [5e-4, 5e-3, 5e-2, 5e-1, 5.0]
study = Study(Loop.paper(1), OneAtATime({"adaptation.Gamma": gammas}),
              t_final=2.0, n_points=201, window=1.0, name="gamma_sweep")
result = study.run(engine="serial", progress=False)

columns = ["adaptation.Gamma", "status", "ise", "max_abs_e_final",
           "a_hat_final[0]", "wall_s"]
print(result.table[columns].to_string(index=False, float_format="%.3g"))

# %%
# The sweep plot
# --------------
# :func:`~hysteresis_ftc.studies.sweep.plot_sweep` draws a metric against
# the swept parameter and marks failed runs (none here). A larger
# :math:`\Gamma` lets :math:`\hat a` move faster from :math:`\hat a(0) = 1.5`
# towards the true value :math:`a = 2`, which shrinks the tracking error
# left at the end of the horizon by more than an order of magnitude (25
# times); the integral of the squared error, dominated by the initial
# transient, changes by a factor of 2 only.
fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), layout="constrained")
plot_sweep(result, "ise", "adaptation.Gamma", ax=axes[0])
plot_sweep(result, "max_abs_e_final", "adaptation.Gamma", ax=axes[1])
plot_sweep(result, "a_hat_final[0]", "adaptation.Gamma", ax=axes[2])
axes[0].set_title("integral of $e^2$ over 2 s")
axes[1].set_title("max $|e|$ over the last second")
axes[2].set_title(r"$\hat a$ at $t = 2$ s")
for ax in axes:
    ax.set_xscale("log")
    ax.set_xlabel(r"$\Gamma$")
    ax.grid(True, which="both", alpha=0.3)

plt.show()
