r"""
The paper's loop compiled into one function
===========================================

A parameter study, or a controller moved to a target, needs the loop as
code, not as a diagram that python-control evaluates block by block.
:func:`~hysteresis_ftc.compile_loop` orders the stages of every block once
and, with the ``fast`` extra, prints the whole loop (plant, actuators,
failure switches, controller, update laws, reference) as the
straight-line source of one Python module that numba compiles; without
numba it generates glue code over each block's compiled equations.
:func:`~hysteresis_ftc.simulate` does this by default. Here the paper's
Case 3 is compiled by hand, its generated code looked at, and its
trajectory compared with python-control's own evaluation of the same loop.
"""

# %%
# The evaluation order
# --------------------
# Each block states which of its outputs need which of its inputs, so the
# loop is evaluated in one pass; the order is computed once, here.
import time

import matplotlib.pyplot as plt
import numpy as np

import hysteresis_ftc as hf
from hysteresis_ftc.systems import paper

loop = paper.closed_loop_case(3)
fast = hf.compile_loop(loop)
plan = fast.compiled
print("back end:", plan.backend)
print("order:", " -> ".join(f"{block}[{stage}]" for block, stage in plan.order))

# %%
# The generated module
# --------------------
# With the ``"numba"`` back end the source depends on the loop's structure
# only: the parameters (gains, the true plant, the failure instants) are
# read from a vector, so every run of a study shares one compiled module.
if plan.source is not None:
    lines = plan.source.splitlines()
    print(f"{len(lines)} generated lines, {plan.params.size} parameters; the first 12:")
    print("\n".join(line[:88] for line in lines[:12]))

# %%
# One right-hand side, two ways
# -----------------------------
# The compiled right-hand side agrees with the diagram's at any state to
# round-off, and costs a fraction of it: both are timed here, side by side.
rng = np.random.default_rng(0)
x = np.asarray(hf.initial_state(loop)) + 0.1 * rng.standard_normal(loop.nstates)
slow_value = loop.updfcn(0.5, x, np.zeros(0), {})
fast_value = plan.rhs(0.5, x)
print(f"largest difference: {np.max(np.abs(slow_value - fast_value)):.1e}")


def per_call(f, n):
    start = time.perf_counter()
    for _ in range(n):
        f(0.5, x)
    return (time.perf_counter() - start) / n


slow_cost = per_call(lambda t, s: loop.updfcn(t, s, np.zeros(0), {}), 200)
fast_cost = per_call(plan.rhs, 2000)
print(f"one right-hand side: diagram {slow_cost * 1e6:.0f} us, compiled "
      f"{fast_cost * 1e6:.1f} us ({slow_cost / fast_cost:.0f}x)")

# %%
# The same trajectory
# -------------------
# Over the first second of Case 3 the compiled loop and python-control's
# evaluation of the diagram, both on python-control's driver over
# ``solve_ivp``, give one trajectory to within the solver's tolerance.
t_final = 1.0
options = dict(n_points=401, driver="input_output_response", rtol=1e-8, atol=1e-10)
compiled = hf.simulate(loop, t_final, **options)
diagram = hf.simulate(loop, t_final, compiled=False, **options)
print(f"largest |y| difference: "
      f"{np.max(np.abs(compiled.outputs['y'] - diagram.outputs['y'])):.1e}")

fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 5), sharex=True,
                                  layout="constrained")
top.plot(compiled.time, compiled.outputs["y"], label="compiled")
top.plot(diagram.time, diagram.outputs["y"], "--", label="diagram")
top.set_ylabel("$y$")
top.legend(loc="upper right")
bottom.semilogy(compiled.time,
                np.abs(compiled.outputs["y"] - diagram.outputs["y"]) + 1e-16)
bottom.set_ylabel(r"$|y_{\rm compiled} - y_{\rm diagram}|$")
bottom.set_xlabel("t [s]")
plt.show()
