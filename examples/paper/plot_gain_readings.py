r"""
Three readings of the high-gain function
========================================

The stabilising function (8) carries three high-gain terms
:math:`-e^{f(t)} z_\rho`, :math:`-e^{f(t)} \delta^2 z_\rho` and
:math:`-e^{f(t)} \sum_j \beta_j^2 z_\rho`. Section 5 says "the high-gain
function is chosen as :math:`f(t) = e^{2.5 \arctan t}`", which reads three
ways (:ref:`notes-which-gain`), all offered by :mod:`hysteresis_ftc.gains`:

* ``bounded``: the gain :math:`e^{f(t)} = e^{2.5 \arctan t} \le 50.8`, the
  likely intent and the default;
* ``literal``: :math:`e^{f(t)} = \exp(e^{2.5 \arctan t})`, the text read
  literally, which reaches :math:`3 \cdot 10^{8}` at 2.5 s;
* ``polynomial``: :math:`e^{f(t)} = (1 + t)^2`, unbounded, the kind of gain
  that the integral condition of the proof needs (:ref:`notes-gain-condition`).
"""

# %%
# The three gains
# ---------------
# Each :class:`~hysteresis_ftc.gains.HighGain` says whether it is bounded
# and whether :math:`\int_0^\infty e^{-f}` is finite.
import matplotlib.pyplot as plt
import numpy as np

import hysteresis_ftc as hf
from hysteresis_ftc import gains
from hysteresis_ftc.studies.paper import run_case
from hysteresis_ftc.systems import paper

readings = {"bounded": gains.bounded(), "literal": gains.literal(),
            "polynomial": gains.polynomial(2)}
for name, g in readings.items():
    print(f"{name:10s} bounded={g.bounded!s:5s} integral condition="
          f"{g.integral_condition!s:5s} {g.description}")

t = np.linspace(0.0, 10.0, 501)
fig, ax = plt.subplots(figsize=(7, 3.4), layout="constrained")
for name, g in readings.items():
    ax.semilogy(t, [g.value(s) for s in t], label=name)
ax.set(xlabel="t [s]", ylabel=r"$e^{f(t)}$", title="the gain of (8)")
ax.legend()
ax.grid(True, alpha=0.3)

# %%
# Case 1 under each reading
# -------------------------
# The bounded and polynomial readings run through. The literal one makes
# the loop so stiff that the solver crawls once the gain passes about
# :math:`10^3` (near :math:`t = 1` s); with a wall-clock limit,
# :func:`~hysteresis_ftc.simulate` stops with a
# :class:`~hysteresis_ftc.SimulationError` that says where, and carries the
# response up to there.
runs = {name: run_case(1, gain=name, t_final=4.0, n_points=401)
        for name in ("bounded", "polynomial")}

loop = paper.closed_loop_case(1, gain="literal")
try:
    hf.simulate(loop, 4.0, n_points=401, timeout=3.0)
except hf.SimulationError as exc:
    print(exc)
    stop = exc.t_reached
    runs["literal"] = exc.response
    g = readings["literal"]
    print(f"the literal gain at t = {stop:.3f} s is {g.value(stop):.3g}; "
          f"at 2.5 s it would be {g.value(2.5):.3g}")

fig, axes = plt.subplots(2, 1, figsize=(7, 6), layout="constrained", sharex=True)
for name, resp in runs.items():
    axes[0].semilogy(resp.time, np.abs(resp.outputs["e"]) + 1e-12, lw=0.8,
                     label=name)
    axes[1].plot(resp.time, resp.outputs["u[0]"], lw=0.8, label=name)
axes[0].axvline(stop, color="C1", ls=":", lw=1)
axes[0].annotate("literal: stopped", xy=(stop, 1e-1), xytext=(stop + 0.3, 1e-1),
                 color="C1", arrowprops=dict(arrowstyle="->", color="C1"))
axes[0].set(ylabel="$|e|$", ylim=(1e-6, 1), title="Case 1: tracking error")
axes[1].set(ylabel="$u_1$", xlabel="t [s]", title="first actuator output")
for ax in axes:
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, alpha=0.3)

# %%
# What each reading gives
# -----------------------
# With a bounded gain the proof gives practical (uniformly ultimately
# bounded) tracking: the error settles at a floor. The unbounded gain keeps
# pushing the error down, at the price of a gain that grows without bound.
for name in ("bounded", "polynomial"):
    resp = runs[name]
    e = np.abs(np.asarray(resp.outputs["e"]))
    for t0, t1 in ((1.0, 2.0), (3.0, 4.0)):
        sel = (resp.time >= t0) & (resp.time <= t1)
        print(f"{name:10s} max |e| on [{t0:g}, {t1:g}] s = {e[sel].max():.2e}")

plt.show()
