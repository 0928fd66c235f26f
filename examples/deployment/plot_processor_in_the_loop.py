r"""
The exported C controller in the loop: Case 3
=============================================

:func:`~hysteresis_ftc.codegen.export_c` prints the designed controller as
portable C99 for a real-time target: the command (5)-(11) at each sampling
instant, then the update laws (12)-(13) advanced one period by forward
Euler. Here that code, built by this machine's C compiler, runs the
paper's Case 3 (actuator 2 stuck at 40 from :math:`t = 3` s, actuator 1 at
40 % effectiveness from :math:`t = 6` s) *processor in the loop*:
:func:`~hysteresis_ftc.sensing.simulate_sampled` integrates the plant, the
actuator lags, the Bouc-Wen hysteresis and the failures between sampling
instants, and at each instant calls the compiled step through ctypes in
place of its Python computer. The Deployment page of the user guide says
how to build the same files for a target.
"""

# %%
# Export, and run the C step in the loop
# --------------------------------------
# The same closed loop serves the continuous simulation, the Python
# computer and the exported one; the export is checked against it
# (``computer=`` refuses code exported from another loop or period).
import tempfile
import time

import matplotlib.pyplot as plt
import numpy as np

import hysteresis_ftc as hf
from hysteresis_ftc.codegen import export_c
from hysteresis_ftc.sensing import simulate_sampled
from hysteresis_ftc.systems import paper

T_FINAL, TS, LAG = 7.0, 1e-3, 1e-3
loop = paper.closed_loop_case(3, lag=LAG)
export = export_c(loop, tempfile.mkdtemp(), Ts=TS)
print("wrote", ", ".join(p.name for p in (export.header, export.source, export.cmake,
                                           export.readme)))
print("x[] holds", list(export.inputs), "and u[] gets", list(export.outputs))

start = time.perf_counter()
pil = simulate_sampled(loop, T_FINAL, Ts=TS, computer=export)
print(f"processor in the loop, {T_FINAL:g} s: {time.perf_counter() - start:.1f} s of "
      "computing")
continuous = hf.simulate(loop, T_FINAL, n_points=1401)

# %%
# The C step is the Python computer
# ---------------------------------
# In double precision the exported step and the Python computer make one
# trajectory: over the first second (the tests run the whole of Cases 1-3)
# their largest difference, relative to each signal's range, is at
# round-off.
python = simulate_sampled(loop, 1.0, Ts=TS)
n = len(python.time)
for signal in ("y", "uc[0]", "uc[1]", "a_hat[0]", "k_hat[0]"):
    diff = np.max(np.abs(pil.outputs[signal][:n] - python.outputs[signal]))
    print(f"{signal:9s} max |C - Python| / max |Python| = "
          f"{diff / np.max(np.abs(python.outputs[signal])):.1e}")
print("every step returned", sorted({int(v) for v in pil.outputs["status"]}), "(0: ok)")

# %%
# Against the continuous loop
# ---------------------------
# Sampling at 1 ms with a zero-order hold and forward-Euler adaptation
# leaves the tracking error at the continuous loop's floor through both
# failures; the held commands follow the continuous ones as staircases.
fig, axes = plt.subplots(3, 1, figsize=(7, 8), layout="constrained", sharex=True)
axes[0].plot(continuous.time, continuous.outputs["e"], "k", lw=1.5, label="continuous")
axes[0].step(pil.time, pil.outputs["e"], where="post", lw=0.8, label="exported C, Ts = 1 ms")
axes[0].set(ylabel="$e = y - y_r$", ylim=(-0.06, 0.06), title="Case 3, processor in the loop")
axes[0].legend(loc="lower right", fontsize=8)
for j, ax in enumerate(axes[1:]):
    ax.plot(continuous.time, continuous.outputs[f"uc[{j}]"], "k", lw=1.5)
    ax.step(pil.time, pil.outputs[f"uc[{j}]"], where="post", lw=0.8)
    ax.set(ylabel=f"$u_{{c{j + 1}}}$")
for ax in axes:
    for t_fail in (3.0, 6.0):
        ax.axvline(t_fail, color="k", lw=0.8, ls=":")
    ax.grid(True, alpha=0.3)
axes[-1].set(xlabel="t [s]")

late = continuous.time >= 0.5
late_pil = pil.time >= 0.5
print(f"max |e| after 0.5 s: continuous {np.max(np.abs(continuous.outputs['e'][late])):.4f}, "
      f"exported C {np.max(np.abs(pil.outputs['e'][late_pil])):.4f}")

plt.show()
