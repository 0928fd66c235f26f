"""
The paper's controller against baselines, and a controller of your own
======================================================================

The paper claims its compensation needs neither the sign function nor known
bounds of the control gains, and that it handles failures nobody announces.
Its evidence is three simulations of its own controller. Here the same
plant, actuators and failures run under controllers that lack one
ingredient each (:mod:`hysteresis_ftc.blocks`), and then under a controller
written from scratch with :func:`~hysteresis_ftc.blocks.equations_block`.
The built-in study ``controller_comparison`` runs the full grid (see the
Claims page).
"""

# %%
# The baselines
# -------------
#
# Each baseline is a block named ``controller``; ``closed_loop`` (here through
# :func:`~hysteresis_ftc.systems.paper.closed_loop_case`) wires the update
# laws only for those that give their inputs. All loops get a 1 ms actuator
# lag: the pure sign needs one (its command jumps, and the Bouc-Wen law
# reads the command's rate), and the others are compared on the same plant.

import matplotlib.pyplot as plt
import numpy as np
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.studies.metrics import chattering
from hysteresis_ftc.systems import paper

model = paper.model()
p = paper.PARAMETERS
robust = dict(c=p["c"], Gamma=p["Gamma"], K0=50.0, hysteresis_bound=1.0)
controllers = {
    "paper": None,
    "nominal (no adaptation)": blocks.nominal_controller(
        model, c=p["c"], a_hat0=p["a_hat0"], k_hat0=p["k_hat0"]),
    "no high gain": blocks.no_high_gain_controller(model, c=p["c"], Gamma=p["Gamma"]),
    "sign, boundary layer 0.01": blocks.sign_robust_controller(
        model, boundary_layer=0.01, **robust),
    "pure sign": blocks.sign_robust_controller(model, **robust),
}

T = 2.5
results = {}
for label, ctrl in controllers.items():
    loop = paper.closed_loop_case(1, lag=1e-3, iss="off",
                                  **({} if ctrl is None else {"controller": ctrl}))
    # the pure sign slides on z_rho = 0 from t = 0.06 s on, where every
    # variable-step method stalls: it runs on the fixed-step RK4
    solver = (dict(method="RK4", max_step=1e-5, max_steps=400_000)
              if label == "pure sign" else {})
    results[label] = hf.simulate(loop, T, n_points=25001, **solver)

fig, (ax_e, ax_u) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
for label, r in results.items():
    ax_e.semilogy(r.time, np.abs(r.outputs["e"]) + 1e-6, lw=0.8, label=label)
    zoom = (r.time >= 2.0) & (r.time <= 2.02)
    ax_u.plot(r.time[zoom], r.outputs["u[0]"][zoom], lw=0.9, label=label)
    print(f"{label:28s} max|e| over [1.5, 2.5] s = "
          f"{np.max(np.abs(r.outputs['e'][r.time > 1.5])):.2e}, chattering of u_1 = "
          f"{chattering(r.outputs['u[0]'], r.time):7.1f} reversals/s")
ax_e.set_xlabel("time (s)")
ax_e.set_ylabel("tracking error $|e|$")
ax_e.set_title("Case 1, 1 ms actuator lag")
ax_e.legend(fontsize=8)
ax_u.set_xlabel("time (s)")
ax_u.set_ylabel("actuator output $u_1$")
ax_u.set_title("20 ms of $u_1$: the pure sign chatters")

# %%
# The error floors are within a factor of two of each other in Case 1
# (2.2e-2 for the paper's, 1.7e-2 for the sign, 2.8e-2 without the high
# gain): what separates the controllers is how they get there. The pure
# sign reaches its surface only because its constant ``K0 = 50`` is far
# above what the known bounds give (``K0 = 1`` never reaches it), and then
# its actuator output reverses about 4 800 times a second; its boundary
# layer removes the switching and keeps the floor. Over all failures and
# hysteresis models, the built-in study ``controller_comparison`` (the
# docs' Studies page) shows the paper's controller with the lowest floors.
#
# A controller of your own
# ------------------------
#
# A block named ``controller`` that reads any of the signals the paper's
# controller reads and gives ``uc[j]`` and ``uc_dot[j]`` can replace it.
# Here: feedback linearisation of (25) with a nominal ``theta_0 = 1.5`` for
# the unknown ``theta``, the command split equally between the two
# actuators, and no failure compensation. Its rate is the derivative of its
# command along the loop, formed by sympy from the rates the block reads.

x = sp.symbols("x[0] x[1]")
x_dot = sp.symbols("x_dot[0] x_dot[1]")
yr = sp.symbols("yr[0:4]")
kp, kd, theta0 = sp.symbols("k_p k_d theta_0")

beta = [b.subs(dict(zip(model.x, x))) for b in model.beta]
x1_dot = x[1] + theta0 * (1 + x[0] ** 2)
e, e_dot = x[0] - yr[0], x1_dot - yr[1]
v = (yr[2] - kp * e - kd * e_dot - theta0 * (1 + sp.sin(x[0]))
     - 2 * theta0 * x[0] * x1_dot)                  # = sum_j beta_j u_j wanted
uc = [v / (2 * beta[j]) for j in range(2)]
rates = {**dict(zip(x, x_dot)), **{yr[k]: yr[k + 1] for k in range(3)}}


def along_the_loop(expr):
    return sum(sp.diff(expr, s) * rate for s, rate in rates.items())


mine = blocks.equations_block(
    name="controller", inputs=[*x, *yr, *x_dot],
    outputs={**{f"uc[{j}]": uc[j] for j in range(2)},
             **{f"uc_dot[{j}]": along_the_loop(uc[j]) for j in range(2)}},
    params={kp: 900.0, kd: 60.0, theta0: 1.5}, domains={kp: "> 0", kd: "> 0"})

# %%
# Run in the paper's three cases below, it tracks the healthy plant to about
# 0.08 (Case 1), to about 0.3 with actuator 1 stuck at 45 from 3 s on
# (Case 2), and diverges 0.7 s after the partial loss of Case 3 at 6 s: the
# state leaves ``state_bound`` and
# :class:`~hysteresis_ftc.SimulationError` stops the run with the response
# up to there. The paper's controller holds all three cases below 0.03.

fig, ax = plt.subplots(figsize=(7, 3.6), layout="constrained")
for case in (1, 2, 3):
    loop = paper.closed_loop_case(case, controller=mine, iss="off")
    try:
        r = hf.simulate(loop, 10.0, n_points=2001)
        label = f"Case {case}"
    except hf.SimulationError as exc:     # the response up to the stop is kept
        r, label = exc.response, f"Case {case} (stopped at {exc.t_reached:.2f} s)"
        print(exc)
    ax.semilogy(r.time, np.abs(r.outputs["e"]) + 1e-6, lw=0.8, label=label)
ax.set_xlabel("time (s)")
ax.set_ylabel("tracking error $|e|$")
ax.set_title("feedback linearisation, no failure compensation")
ax.legend(fontsize=8)

plt.show()
