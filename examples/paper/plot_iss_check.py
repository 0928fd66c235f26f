r"""
Checking that zero dynamics are input-to-state stable
=====================================================

The design rests on Assumption 4: the zero dynamics
:math:`\dot\xi = \psi(x, \xi) + \Phi(x, \xi) a` are input-to-state stable
(ISS) with respect to the chain states :math:`x`.
:func:`~hysteresis_ftc.iss.check_iss` answers that question for any sympy
field in layers (linearisation, robust LMI, SOS certificate, interval
region check, falsification by simulation) and says what its verdict is
worth: a proof, a verified certificate, a numerical certificate, or
evidence only.

Two scalar fields show the two ends:

* :math:`\dot\xi = -\xi^3 + x` is ISS, but its linearisation
  :math:`\dot\xi = 0` decides nothing; an SOS ISS-Lyapunov function does;
* :math:`\dot\xi = -\xi + \xi^2 x` is locally ISS (its linearisation is
  Hurwitz) but not ISS: a bounded input drives it to infinity in finite
  time from a large enough initial state.
"""

# %%
# ISS, where the linearisation is inconclusive
# --------------------------------------------
# The Jacobian at :math:`\xi = 0` is zero, so the linearisation layer is
# inconclusive (a proof that it decides nothing); the SOS layer then finds
# a degree-4 :math:`V` with :math:`\dot V \le -l(\xi) + \sigma(x)` and
# checks its Gram matrices a posteriori.
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from hysteresis_ftc.iss import check_iss
from hysteresis_ftc.systems import zero_dynamics_example

xi, x = sp.symbols("xi x")
cubic = check_iss(-xi**3 + x, [xi], [x])
print("verdict:  ", cubic.verdict)
print("guarantee:", cubic.guarantee)
print("linearisation:", cubic.layer("linearization").result)
print("SOS certificate V =", cubic.layer("sos").V)

# %%
# Locally ISS, not ISS
# --------------------
# The linearisation :math:`\dot\xi = -\xi` is Hurwitz: locally ISS, a
# proof. No SOS certificate exists (none can: the field is not ISS), and
# the falsification layer finds a bounded input that makes the state
# escape. That refutation is evidence (a simulation), and the report says
# so.
quadratic = check_iss(-xi + xi**2 * x, [xi], [x])
print("verdict:  ", quadratic.verdict)
print("guarantee:", quadratic.guarantee)
print("locally ISS established:", quadratic.locally_iss)
print()
print(quadratic)

falsification = quadratic.layer("falsification")
cex = falsification.counterexample
print()
print("counterexample: xi(0) =", cex.xi0, "| input:", cex.input)
print(f"sup |x| = {cex.input_bound}, escape past {cex.escape_radius:g} "
      f"at t = {cex.escape_time:.4f} s (reproduced: {cex.reproduced})")

# %%
# The counterexample trajectory
# -----------------------------
# The report keeps the counterexample's trajectory, from a rerun at
# ``rtol = 1e-10``: ``cex.time``, the state ``cex.xi`` and the input ``cex.x``
# the adversary played. It picks the input vertex :math:`v \in \{-1, 1\}`
# that maximises :math:`\xi \, f(\xi, v)`, which for :math:`\xi > 0` is
# :math:`x = 1`. Then :math:`\dot\xi = -\xi + \xi^2` has the exact solution
# :math:`\xi(t) = 1 / (1 - (1 - 1/\xi_0) e^t)`, which escapes at
# :math:`t^* = \ln(\xi_0 / (\xi_0 - 1)) = \ln 2` for :math:`\xi_0 = 2`.
# Below the threshold :math:`\xi_0 < 1` the same input is harmless (a run of
# our own, with :math:`x = 1`): the field is locally ISS.
xi0 = float(cex.xi0[0])
t_exact = np.log(xi0 / (xi0 - 1.0))
print(f"input played: {np.unique(cex.x).tolist()}; stored run reaches "
      f"|xi| = {abs(cex.xi[0, -1]):.3g} at t = {cex.time[-1]:.6f} s; "
      f"exact escape time ln 2 = {t_exact:.6f} s")

fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
ax.semilogy(cex.time, cex.xi[0], lw=2,
            label=f"counterexample, $\\xi_0 = {xi0:g}$")
t_ex = np.linspace(0.0, 0.999 * t_exact, 400)
ax.semilogy(t_ex, 1.0 / (1.0 - (1.0 - 1.0 / xi0) * np.exp(t_ex)), "k--", lw=1,
            label="exact solution with $x = 1$")
f = sp.lambdify((xi, x), -xi + xi**2 * x)
small = solve_ivp(lambda t, s: [f(s[0], 1.0)], (0.0, 1.0), [0.5], rtol=1e-10,
                  atol=1e-12, dense_output=True)
t_small = np.linspace(0.0, 1.0, 200)
ax.semilogy(t_small, small.sol(t_small)[0], label=r"same input, $\xi_0 = 0.5$")
ax.axvline(t_exact, color="r", lw=0.8, ls=":", label=r"$t^* = \ln 2$")
ax.set(xlabel="t [s]", ylabel=r"$\xi(t)$",
       title=r"$\dot\xi = -\xi + \xi^2 x$, $|x| \leq 1$: finite escape time")
ax.grid(True, which="both", alpha=0.3)
ax.legend(loc="upper left", fontsize=8)

# %%
# The worked system's zero dynamics
# ---------------------------------
# :mod:`hysteresis_ftc.systems.zero_dynamics_example` has the zero dynamics
# :math:`\dot\xi = -\xi - a_2 \xi^3 + x_1 x_2` with the unknown
# :math:`a_2 \in [0.5, 2]`; its
# :func:`~hysteresis_ftc.systems.zero_dynamics_example.check` covers the whole
# parameter box (the condition is affine in :math:`a`, so its vertices suffice).
example = zero_dynamics_example.check()
print("verdict:  ", example.verdict)
print("guarantee:", example.guarantee)

plt.show()
