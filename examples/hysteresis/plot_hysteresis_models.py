"""
Three hysteresis models under the paper's controller
====================================================

The paper proves its design for Bouc-Wen actuators. Does it hold for the
backlash-like model of Su et al., outside (2)'s domain, or for a
Prandtl-Ishlinskii model, which is not a differential equation at all? Here
the three models of :mod:`hysteresis_ftc.blocks` are first driven alone, to
see their loops, and then put in the paper's Case 3 with its design values
(26). The built-in study ``hysteresis_models`` runs the full grid (see the
user guide's Hysteresis models page).
"""

# %%
# The loops, open loop
# --------------------
#
# Each model is driven by a slowly decaying sine through a source block. The
# Bouc-Wen actuator of Section 5 leads its input (its ``mu2 > 0``); the
# backlash-like model and the plays lag it.

import control as ct
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.systems import paper

t = sp.Symbol("t")


def models(j):
    """The three actuator models, named ``actuator<j>``."""
    return {
        "Bouc-Wen (Section 5)": blocks.bouc_wen_actuator(name=f"actuator{j}"),
        "backlash-like (Su et al.)": blocks.backlash_like_actuator(
            name=f"actuator{j}", alpha=1.0, c=3.1635, B1=0.345),
        "Prandtl-Ishlinskii (4 plays)": blocks.prandtl_ishlinskii_actuator(
            name=f"actuator{j}", p0=0.5, thresholds=[0.5, 1.5, 2.5, 3.5],
            weights=[0.125] * 4),
    }


u_expr = 6 * sp.exp(-t / 20) * sp.sin(t)
source = blocks.equations_block(name="source", t=t,
                                outputs={"uc": u_expr, "uc_dot": sp.diff(u_expr, t)})
fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), layout="constrained")
for ax, (label, act) in zip(axes, models(1).items()):
    wiring = [["actuator1.uc", "source.uc"]]
    if "uc_dot" in act.input_labels:
        wiring.append(["actuator1.uc_dot", "source.uc_dot"])
    driven = ct.interconnect([source, act], connections=wiring, inplist=[],
                             outlist=["source.uc", "actuator1.v"], outputs=["uc", "v"],
                             check_unused=False)
    r = hf.simulate(driven, 30.0, n_points=3001, max_step=0.5)
    ax.plot(r.outputs["uc"], r.outputs["v"], lw=1)
    ax.set_title(label, fontsize=10)
    ax.set_xlabel("command $u_c$")
    ax.set_ylabel("actuator output $v$")
    ax.grid(True, alpha=0.3)

# %%
# Case 3 under each model
# -----------------------
#
# ``u2`` stuck at 40 from 3 s, ``u1`` at 40 % from 6 s. The loop is the
# paper's in every respect but the actuators, which ``closed_loop`` takes as
# blocks; each runs as one generated function.

fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, layout="constrained")
for label in models(1):
    acts = [models(1)[label], models(2)[label]]
    r = hf.simulate(paper.closed_loop_case(3, actuators=acts), 8.0, n_points=1601)
    floor = np.max(np.abs(r.outputs["e"][r.time > 7.0]))
    ax1.plot(r.time, r.outputs["e"], lw=1, label=f"{label}: max |e| = {floor:.3f}")
    late = r.time > 0.5
    ax2.plot(r.time[late], r.outputs["u[0]"][late], lw=1, label=label)
ax1.set_ylim(-0.01, 0.06)
ax1.set_ylabel("tracking error $e$")
ax1.legend(fontsize=8, loc="upper right")
ax2.set_ylabel("actuator output $u_1$ (after 0.5 s)")
ax2.set_xlabel("t [s]")
for ax in (ax1, ax2):
    for at in (3.0, 6.0):
        ax.axvline(at, color="grey", ls=":", lw=1)
    ax.grid(True, alpha=0.3)

plt.show()
