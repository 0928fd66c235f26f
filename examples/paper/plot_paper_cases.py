r"""
The paper's Cases 1-3
=====================

The simulation example of Section 5: the plant (25) with two Bouc-Wen
actuators, the design values (26) and three failure scenarios,

1. no failure;
2. :math:`u_1` stuck at 45 from :math:`t = 3` s;
3. :math:`u_2` stuck at 40 from :math:`t = 3` s and :math:`u_1` at 40 %
   effectiveness from :math:`t = 6` s.

The paper runs 10 s; these runs stop at 8 s, after the last failure, so the
gallery builds quickly (``hysteresis-ftc reproduce`` runs the full horizon).
The gain is the bounded reading :math:`e^{f(t)} = e^{2.5 \arctan t}` (see
:ref:`notes-which-gain`).
"""

# %%
# Simulate the three cases
# ------------------------
# :func:`~hysteresis_ftc.studies.paper.run_case` builds the loop of
# :func:`~hysteresis_ftc.systems.paper.closed_loop_case` and simulates it.
import matplotlib.pyplot as plt
import numpy as np

from hysteresis_ftc.studies.paper import plot_case, run_case
from hysteresis_ftc.systems import paper

print(paper.CASES)
responses = {case: run_case(case, t_final=8.0, n_points=801) for case in (1, 2, 3)}

# %%
# Case 1: no failure (the paper's Figures 1 and 2)
# ------------------------------------------------
# Output, reference and error above, the actuator outputs below,
# zoomed after the start-up so that their steady values read at
# their own scale (the start-up swing, to about -300, is off that scale;
# called with three axes, :func:`~hysteresis_ftc.studies.paper.plot_case`
# also draws the whole run).
fig, axes = plt.subplots(2, 1, figsize=(8, 6.4), layout="constrained")
plot_case(responses[1], axes=axes)
plt.show()

# %%
# Case 2: the first actuator sticks (Figures 3 and 4)
# ---------------------------------------------------
# A dotted line marks the failure instant with what failed: :math:`u_1`
# holds 45 from 3 s, and :math:`u_2` takes over; the error stays small.
fig, axes = plt.subplots(2, 1, figsize=(8, 6.4), layout="constrained")
plot_case(responses[2], axes=axes)
plt.show()

# %%
# Case 3: a stuck actuator, then a partial loss (Figures 5 and 6)
# ---------------------------------------------------------------
# :math:`u_2` holds 40 from 3 s; from 6 s :math:`u_1` keeps 40 % of its
# effectiveness, and the controller raises its command to make up for it.
fig, axes = plt.subplots(2, 1, figsize=(8, 6.4), layout="constrained")
plot_case(responses[3], axes=axes)
plt.show()

# %%
# The error floor
# ---------------
# The error does not vanish: it settles near :math:`10^{-2}`, the floor
# that the slow adaptation of the paper's :math:`\Gamma = 0.0005` leaves
# (:ref:`notes-error-floor`, and the example on the adaptation gain).
fig, ax = plt.subplots(figsize=(7, 3.2), layout="constrained")
for case, resp in responses.items():
    ax.semilogy(resp.time, np.abs(resp.outputs["e"]) + 1e-12, lw=0.8,
                label=f"Case {case}")
ax.set(xlabel="t [s]", ylabel="$|e|$", ylim=(1e-5, 1), title="tracking error")
ax.legend(loc="upper right")
ax.grid(True, alpha=0.3)
for case, resp in responses.items():
    e = np.asarray(resp.outputs["e"])
    print(f"Case {case}: max |e| over the last second = "
          f"{np.max(np.abs(e[resp.time >= 7.0])):.4f}")

plt.show()
