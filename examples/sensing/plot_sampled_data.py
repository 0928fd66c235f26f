r"""
The paper's controller on a computer: sampling and sensor noise
===============================================================

The paper's controller sees the exact state in continuous time.
:func:`~hysteresis_ftc.sensing.simulate_sampled` runs it digitally instead:
the continuous plant, Bouc-Wen actuators and failures are integrated
between sampling instants :math:`t_k = k T_s`; at each instant the computer
reads the (noisy, optionally quantised) sensors, evaluates the controller
(5)-(11), integrates the update laws (12)-(13) over one period by forward
Euler, and holds the command until the next instant (zero-order hold).
An actuator lag (here 1 ms) is the physical bandwidth that turns the held
staircase into a signal the hysteresis can follow.

This is the paper's Case 2 (the first actuator sticks at 45 from
:math:`t = 3` s) on a 3.5 s horizon, with sample periods of 1 ms and 4 ms
and Gaussian sensor noise on every fed-back state, against the continuous
loop.
"""

# %%
# The loop and the runs
# ---------------------
# The same closed loop serves the continuous simulation and the sampled
# ones: ``simulate_sampled`` reads its plant, lag, actuator, failure and
# controller blocks. Without an estimator every plant state is measured
# and fed back as read, noise included. The noise is seeded.
import time

import matplotlib.pyplot as plt
import numpy as np

import hysteresis_ftc as hf
from hysteresis_ftc.sensing import simulate_sampled
from hysteresis_ftc.systems import paper

T_FINAL, LAG, NOISE = 3.5, 1e-3, 1e-3
loop = paper.closed_loop_case(2, lag=LAG)

start = time.perf_counter()
continuous = hf.simulate(loop, T_FINAL, n_points=801)
print(f"continuous loop: {time.perf_counter() - start:.1f} s of computing")

runs = {}
for Ts, noise in [(1e-3, 0.0), (4e-3, 0.0), (4e-3, NOISE)]:
    label = f"Ts = {Ts * 1e3:g} ms" + (f", noise {noise:g}" if noise else "")
    start = time.perf_counter()
    runs[label] = simulate_sampled(loop, T_FINAL, Ts=Ts, noise_std=noise, seed=1)
    print(f"{label:24s}: {time.perf_counter() - start:.1f} s of computing")

# %%
# Tracking error
# --------------
# After the initial transient every run stays at the floor the bounded
# high gain leaves (Theory, item 4), through the failure at 3 s: a 4 ms
# hold and noise of 1e-3 on the fed-back state change the largest error
# by less than 1 %. The command is another matter (below).


def max_abs(resp, signal, after):
    late = resp.time >= after
    return float(np.max(np.abs(np.asarray(resp.outputs[signal])[late])))


print(f"{'':24s} max|e|, t >= 0.5 s   max|e|, t >= 3 s")
for label, resp in [("continuous", continuous), *runs.items()]:
    print(f"{label:24s} {max_abs(resp, 'e', 0.5):.5f}             "
          f"{max_abs(resp, 'e', 3.0):.5f}")


def draw(signal, **labels):
    """One figure: ``signal`` of the continuous loop and of every sampled run."""
    fig, ax = plt.subplots(figsize=(7, 3.4), layout="constrained")
    ax.plot(continuous.time, continuous.outputs[signal], "k", lw=1.5, label="continuous")
    for label, resp in runs.items():
        ax.step(resp.time, resp.outputs[signal], where="post", lw=0.9, label=label)
    ax.set(xlabel="t [s]", **labels)
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)
    return ax


draw("e", ylabel="$e = y - y_r$", title="tracking error, Case 2", ylim=(-0.06, 0.06))

# %%
# The command
# -----------
# Feeding back noisy states multiplies the noise by the controller's high
# gain: the held command of the first actuator chatters. Its total
# variation per second (the ``chattering`` of
# :mod:`hysteresis_ftc.studies.builtin.sampled_data`) before the failure:


def chattering(resp, signal, t0=0.5, t1=3.0):
    t = np.asarray(resp.time)
    sel = (t >= t0) & (t < t1)
    jumps = np.abs(np.diff(np.asarray(resp.outputs[signal])[sel]))
    return float(np.sum(jumps) / (t1 - t0))


for label, resp in runs.items():
    print(f"{label:24s} total variation of uc[0] = "
          f"{chattering(resp, 'uc[0]'):8.1f} per s")

ax = draw("uc[0]", ylabel="$u_{c1}$", title="command of actuator 1 (stuck at 45 from t = 3 s)")
ax.axvline(3.0, color="k", lw=0.8, ls=":")

plt.show()
