r"""
FMUs both ways: Case 3 in fmpy, and a plant brought back
========================================================

:func:`~hysteresis_ftc.fmi.export_fmu` writes the paper's Case 3 loop
(actuator 2 stuck at 40 from :math:`t = 3` s, actuator 1 at 40 %
effectiveness from :math:`t = 6` s) as an FMI 2.0 Model Exchange FMU, the
format Simulink, OpenModelica and every FMI tool import; fmpy, with its own
CVODE, integrates it here. Then the paper's plant alone goes out as an FMU
and comes back with :func:`~hysteresis_ftc.blocks.fmu_block` as the plant
of the paper's loop, with its true parameter changed through the FMU: the
controller, designed from the toolbox's own model, meets a plant it does
not know. The FMI page of the user guide says what each FMU holds.
"""

# %%
# Export the loop, simulate it in fmpy
# ------------------------------------
# The FMU holds the loop's equations in C (printed by the C export's
# printer), its variables named as the loop's states, outputs and the
# blocks' parameters, and time events at the failure instants.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import hysteresis_ftc as hf
from hysteresis_ftc.blocks import fmu_block, plant
from hysteresis_ftc.fmi import export_fmu
from hysteresis_ftc.systems import paper

directory = Path(tempfile.mkdtemp())
loop = paper.closed_loop_case(3)
fmu = export_fmu(loop, directory / "case3.fmu")
print("time events at", fmu.events, "; validator's problems:", validate_fmu(str(fmu.path)))
print("tunable:", [v.name for v in fmu.variables if v.variability == "tunable"][:6], "...")

result = simulate_fmu(str(fmu.path), stop_time=10.0, output_interval=0.01,
                      relative_tolerance=1e-8, output=["y", "e"])
reference = hf.simulate(loop, 10.0, n_points=1001, rtol=1e-10, atol=1e-12,
                        max_steps=500_000)
keep = np.r_[True, np.diff(result["time"]) > 0]  # an event's instant is recorded twice
gap = np.max(np.abs(result["y"][keep] - reference.outputs["y"]))
print(f"fmpy's CVODE against hf.simulate over 10 s: max |dy| = {gap:.1e}")

# %%
# The plant as an FMU, back as the plant of the loop
# --------------------------------------------------
# The plant's FMU has the plant's ports (inputs ``u[j]``; outputs ``x[i]``,
# ``y``, ``x_dot[i]``) and says which outputs read the inputs, so the loop
# evaluates it in order. Its true ``a`` is a parameter: 2 as in the paper,
# then 3.5, which the controller's estimate must find.
truth = plant(paper.model(), **paper.TRUTH, x0=paper.PARAMETERS["x0"])
plant_fmu = export_fmu(truth, directory / "paper_plant.fmu")
T, tight = 4.0, dict(rtol=1e-8, atol=1e-10)
runs = {a: hf.simulate(paper.closed_loop_case(3, plant=fmu_block(
    plant_fmu.path, parameters={"plant.a[0]": a})), T, n_points=401, **tight)
    for a in (2.0, 3.5)}
original = hf.simulate(loop, T, n_points=401, **tight)
print("round trip, a = 2: max |y_fmu - y| =",
      f"{np.max(np.abs(runs[2.0].outputs['y'] - original.outputs['y'])):.1e}")

# %%
# The figures
# -----------
fig, axes = plt.subplots(3, 1, figsize=(7, 8), layout="constrained")
axes[0].plot(reference.time, reference.outputs["e"], "k", lw=1.5, label="hf.simulate")
axes[0].plot(result["time"][keep], result["e"][keep], "C1--", lw=1.0,
             label="the FMU in fmpy")
axes[0].set(ylabel="$e = y - y_r$", ylim=(-0.06, 0.06), xlabel="t (s)",
            title="Case 3, exported")
axes[0].legend(loc="lower right", fontsize=8)
for a, resp in runs.items():
    axes[1].plot(resp.time, resp.outputs["e"], lw=1.0, label=f"plant FMU, a = {a:g}")
    axes[2].plot(resp.time, resp.outputs["a_hat[0]"], lw=1.0, label=f"a = {a:g}")
axes[1].set(ylabel="$e = y - y_r$", ylim=(-0.02, 0.1), xlabel="t (s)",
            title="The paper's loop around the plant's FMU")
axes[1].legend(loc="upper right", fontsize=8)
axes[2].set(ylabel=r"$\hat a$", xlabel="t (s)")
axes[2].legend(loc="lower right", fontsize=8)
for ax in axes:
    ax.axvline(3.0, color="k", lw=0.8, ls=":")
plt.show()
