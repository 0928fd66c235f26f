r"""
The Bouc-Wen actuator and its limit cycle
=========================================

Each actuator of the paper is a Bouc-Wen hysteresis (2) between the command
:math:`u_c` and the actuator output :math:`v`:

.. math::

    v = \mu_1 u_c + \mu_2 \zeta, \qquad
    \dot\zeta = \dot u_c - \chi_1 |\dot u_c| |\zeta|^{L-1} \zeta
                - \chi_2 \dot u_c |\zeta|^{L},

in the standard form (the paper prints the second term without the factor
:math:`\zeta`: see :ref:`notes-bouc-wen`). Here the block
:func:`~hysteresis_ftc.blocks.bouc_wen_actuator` is driven on its own by
:math:`u_c = a \sin \omega t`, and its loop is compared with the closed
forms of the model for the paper's :math:`L = 1`, :math:`\chi_2 = 0`: the
periodic :math:`\zeta` peaks at :math:`\tanh(\chi_1 a) / \chi_1` and its loop
encloses the area :math:`4 (a - \tanh(\chi_1 a)/\chi_1) / \chi_1` in the
:math:`(u_c, \zeta)` plane.
"""

# %%
# One actuator, driven by a sine
# ------------------------------
# The block has two inputs, the command ``uc`` and its rate ``uc_dot``
# (the closed loop computes that rate exactly; here it is the derivative
# of the sine), one state ``zeta`` and one output ``v``.
import control as ct
import matplotlib.pyplot as plt
import numpy as np

from hysteresis_ftc.blocks import bouc_wen_actuator

chi1, a = 1.0, 2.0
actuator = bouc_wen_actuator(name="actuator", mu1=1.0, mu2=1.0, chi1=chi1,
                             chi2=0.0, L=1.0)
print(actuator.input_labels, actuator.state_labels, actuator.output_labels)


def drive(omega, periods=3, n=1500):
    """Response to uc = a sin(omega t) over a few periods."""
    t = np.linspace(0.0, periods * 2 * np.pi / omega, n)
    uc = a * np.sin(omega * t)
    uc_dot = a * omega * np.cos(omega * t)
    resp = ct.input_output_response(actuator, t, [uc, uc_dot], X0=[0.0],
                                    solve_ivp_kwargs=dict(rtol=1e-9, atol=1e-12,
                                                          max_step=t[1]))
    return t, uc, np.asarray(resp.states[0]), np.asarray(resp.outputs).reshape(-1)


# %%
# The loop is rate independent
# ----------------------------
# A Bouc-Wen hysteresis depends on the path of its input, not on its speed:
# the same loop comes out at two frequencies a decade apart.
fig, axes = plt.subplots(1, 2, figsize=(9, 3.8), layout="constrained")
for omega, style in [(1.0, "-"), (10.0, "--")]:
    t, uc, zeta, v = drive(omega)
    axes[0].plot(uc, zeta, style, label=rf"$\omega = {omega:g}$ rad/s")
    axes[1].plot(uc, v, style, label=rf"$\omega = {omega:g}$ rad/s")
peak = np.tanh(chi1 * a) / chi1
axes[0].axhline(peak, color="k", lw=0.8, ls=":", label=r"$\tanh(\chi_1 a)/\chi_1$")
axes[0].axhline(-peak, color="k", lw=0.8, ls=":")
axes[0].set(xlabel="$u_c$", ylabel=r"$\zeta$", title="hysteretic state")
axes[1].set(xlabel="$u_c$", ylabel="$v$", title=r"actuator output $v = u_c + \zeta$")
for ax in axes:
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)

# %%
# The limit cycle against its closed form
# ---------------------------------------
# After the first quarter period the response is periodic. Over the last
# period, the peak of ``zeta`` and the area of the loop (the shoelace
# formula on the sampled curve) agree with the closed forms.
t, uc, zeta, v = drive(1.0, periods=3)
last = t >= t[-1] - 2 * np.pi
x, y = uc[last], zeta[last]
area = 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
area_exact = 4 * (a - np.tanh(chi1 * a) / chi1) / chi1
print(f"peak of zeta: {y.max():.5f}   closed form: {peak:.5f}")
print(f"loop area:    {area:.5f}   closed form: {area_exact:.5f}")

# %%
# The bound on zeta holds for any input
# -------------------------------------
# With :math:`\chi_1 > 0` and :math:`\chi_1 \ge |\chi_2|`,
# :math:`|\zeta(t)| \le \max(|\zeta(0)|, (\chi_1 + \chi_2)^{-1/L})`. A
# large, irregular command does not push :math:`\zeta` past 1 here.
rng = np.random.default_rng(0)
t = np.linspace(0.0, 20.0, 2001)
freqs, amps = rng.uniform(0.2, 3.0, 6), rng.uniform(1.0, 6.0, 6)
uc = sum(A * np.sin(w * t) for A, w in zip(amps, freqs))
uc_dot = sum(A * w * np.cos(w * t) for A, w in zip(amps, freqs))
resp = ct.input_output_response(actuator, t, [uc, uc_dot], X0=[0.0],
                                solve_ivp_kwargs=dict(rtol=1e-8, atol=1e-10,
                                                      max_step=t[1]))
fig, ax = plt.subplots(figsize=(7, 3.2), layout="constrained")
ax.plot(t, resp.states[0], label=r"$\zeta(t)$")
ax.axhline(1.0, color="k", lw=0.8, ls=":", label="bound $1/\\chi_1$")
ax.axhline(-1.0, color="k", lw=0.8, ls=":")
ax.set(xlabel="t [s]", ylabel=r"$\zeta$", title="hysteretic state under an irregular command")
ax.legend(loc="lower right", fontsize=8)
ax.grid(True, alpha=0.3)
print(f"max |zeta| = {np.max(np.abs(resp.states[0])):.6f}")

plt.show()
