"""
Limit cycles of a PID loop with a hysteretic actuator
=====================================================

A position servo (a double integrator behind a first-order lag) under a PID
controller hunts when its actuator has hysteresis: the integral action and
the loss of gain at small amplitudes sustain an oscillation. python-control's
describing function analysis predicts its amplitude and frequency where the
Nyquist curve of the linear part meets the curve :math:`-1/N(A)` of the
nonlinearity; :func:`hysteresis_ftc.blocks.describing_function` gives
:math:`N(A)` for the toolbox's blocks. Here the prediction is compared with
the simulated cycle, for a backlash-like and a Prandtl-Ishlinskii actuator.
"""

# %%
# The linear part
# ---------------
#
# The plant :math:`G(s) = 1 / (s^2 (s + 1))` has relative degree 3, so the
# command and its rate, which the actuators read, are functions of its states:
# :math:`u_c = -(K_p y + K_i \int y + K_d \dot y)` and
# :math:`\dot u_c = -(K_p \dot y + K_i y + K_d \ddot y)`. The loop seen by
# the actuator is :math:`u_c = -H(s) v` with :math:`H = C G`,
# :math:`C(s) = K_p + K_i / s + K_d s`. It is conditionally stable: stable for
# a loop gain above about 0.8, unstable below, so an actuator whose gain is
# low for small swings and high for large ones settles on a cycle between.

import control as ct
import matplotlib.pyplot as plt
import numpy as np

import hysteresis_ftc as hf
from hysteresis_ftc import blocks

Kp, Ki, Kd = 0.5, 0.2, 1.0
s = ct.tf("s")
H = (Kp + Ki / s + Kd * s) / (s**2 * (s + 1))

plant = ct.ss([[0, 1, 0], [0, 0, 1], [0, 0, -1]], [[0], [0], [1]], np.eye(3), 0,
              inputs=["v"], outputs=["y", "y_dot", "y_ddot"],
              states=["y", "y_dot", "y_ddot"], name="plant")
pid = ct.ss([[0]], [[1, 0, 0]], [[-Ki], [0]], [[-Kp, -Kd, 0], [-Ki, -Kp, -Kd]],
            inputs=["y", "y_dot", "y_ddot"], outputs=["uc", "uc_dot"],
            states=["integral"], name="pid")

actuators = {
    "backlash-like": blocks.backlash_like_actuator(name="actuator", alpha=2.0, c=1.0,
                                                   B1=0.5),
    "Prandtl-Ishlinskii": blocks.prandtl_ishlinskii_actuator(
        name="actuator", p0=0.4, thresholds=[0.0, 0.2, 0.5], weights=[0.1, 0.3, 0.2]),
}

# %%
# The prediction
# --------------
#
# ``describing_function_response`` finds where :math:`H(j\omega) N(A) = -1`.
# The plays' :math:`N` is exact (a weighted sum of backlash describing
# functions); the backlash-like model's is the first harmonic of its steady
# cycle. Both models' gain grows from :math:`B_1` or :math:`p_0 + p_1` at
# small amplitudes to :math:`c` or :math:`p_0 + \sum p_i` at large ones, so
# :math:`-1/N(A)` runs from left to right across the Nyquist curve: the
# oscillation grows below the crossing and decays above it, a stable cycle.

amplitudes = np.geomspace(0.05, 20.0, 60)
predicted = {}
fig, ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
w = np.geomspace(0.3, 3.0, 400)
Hw = H(1j * w)
ax.plot(Hw.real, Hw.imag, color="k", lw=1.2, label=r"$H(j\omega)$")
for (label, act), color in zip(actuators.items(), ("C0", "C3")):
    F = blocks.describing_function(act)
    response = ct.describing_function_response(H, F, amplitudes, refine=True)
    predicted[label] = response.intersections[-1]  # (amplitude, frequency)
    curve = -1.0 / np.array([F.describing_function(a) for a in amplitudes])
    ax.plot(curve.real, curve.imag, color=color, lw=1.2, label=rf"$-1/N(A)$, {label}")
    a0, w0 = predicted[label]
    cross = -1.0 / F.describing_function(a0)
    ax.plot(cross.real, cross.imag, "o", color=color)
    ax.annotate(f"A = {a0:.2f}, w = {w0:.3f}", (cross.real, cross.imag),
                textcoords="offset points", xytext=(10, -16) if color == "C0" else (-130, 8),
                fontsize=8, color=color)
ax.set_xlim(-2.2, -0.7)
ax.set_ylim(-0.5, 0.3)
ax.set_xlabel("real part")
ax.set_ylabel("imaginary part")
ax.set_title("Nyquist curve of the PID loop against -1/N(A)", fontsize=10)
ax.legend(fontsize=8, loc="upper left")
ax.grid(alpha=0.3)
plt.show()

# %%
# The simulated cycles
# --------------------
#
# The loop is simulated from a small initial offset for 200 s, and the
# amplitude and frequency of the command are read off its second half
# (half its peak-to-peak swing, and the mean spacing of its upward zero
# crossings). :func:`hysteresis_ftc.simulate` keeps the plays' memories
# exact (``control.input_output_response`` would integrate them in their
# rate form, to its tolerance).
#
# The prediction comes within 1 % of the simulated amplitude and frequency
# for both models (the script checks 10 %): the plant's triple lag filters
# the harmonics the hysteresis makes, which is what describing function
# analysis assumes.

t_final = 200.0
fig, axes = plt.subplots(2, 2, figsize=(10, 6), layout="constrained",
                         gridspec_kw=dict(width_ratios=[2, 1]))
print(f"{'model':20s} {'A predicted':>12s} {'A simulated':>12s} {'w predicted':>12s} "
      f"{'w simulated':>12s}")
for row, (label, act) in zip(axes, actuators.items()):
    loop = ct.interconnect([plant, pid, act], inplist=[], name="servo",
                           outlist=["pid.uc", "plant.y", "actuator.v"],
                           outputs=["uc", "y", "v"])
    r = hf.simulate(loop, t_final, initial={"plant_y": 1.0}, n_points=20001,
                    rtol=1e-8, atol=1e-10)
    late = r.time > t_final / 2
    uc = r.outputs["uc"][late]
    amplitude = 0.5 * (uc.max() - uc.min())
    up = np.flatnonzero((uc[:-1] < 0) & (uc[1:] >= 0))
    frequency = 2 * np.pi / np.mean(np.diff(r.time[late][up]))
    a0, w0 = predicted[label]
    print(f"{label:20s} {a0:12.3f} {amplitude:12.3f} {w0:12.4f} {frequency:12.4f}")
    assert abs(amplitude - a0) < 0.1 * a0 and abs(frequency - w0) < 0.1 * w0
    row[0].plot(r.time, r.outputs["uc"], lw=0.8, label="command $u_c$")
    row[0].axhline(a0, color="k", ls="--", lw=0.8, label="predicted amplitude")
    row[0].axhline(-a0, color="k", ls="--", lw=0.8)
    row[0].set_ylabel("$u_c$")
    row[0].set_title(f"{label}: the command settles on the predicted cycle", fontsize=10)
    row[0].set_ylim(-1.7 * a0, 1.7 * a0)
    row[0].legend(fontsize=8, loc="upper right", ncols=2)
    row[1].plot(uc, r.outputs["v"][late], lw=0.8)
    row[1].set_xlabel("$u_c$")
    row[1].set_ylabel("actuator output $v$")
    row[1].set_title("its steady loop", fontsize=10)
axes[1][0].set_xlabel("time [s]")
plt.show()
