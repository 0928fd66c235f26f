"""Command-filtered backstepping against an implementation written here from its equations.

The reference is Farrell, Polycarpou, Sharma and Dong's (2009) command
filtered backstepping for the paper's plant (25) (rho = 2), with the
paper's adaptation and failure compensation, written out by hand below:
the second-order filter ``x2c'' = -2 zeta omega x2c' - omega^2 (x2c -
alpha1)`` started at rest at ``alpha1(0)``, the tracking errors ``e1 = x1 -
y_r``, ``e2 = x2 - x2c``, the compensating signal ``xi1' = -c1 xi1 + (x2c -
alpha1)``, the compensated errors ``v1 = e1 - xi1``, ``v2 = e2`` (on which
the update laws act) and the high-gain terms of (8). Besides the random
points and the trajectory, the compensated errors are checked to obey the
ideal error equation ``v1' = -c1 v1 + v2 + a~ phi1`` whatever the filter
does, the property that defines the method.
"""

import _reference_loop as ref
import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.systems import paper

OMEGA, ZETA = 500.0, 1.0
xc, rc, xi1 = sp.symbols("x2c r2c xi1", real=True)


def cfb_controller(omega=OMEGA, zeta=ZETA, c1=ref.C1, c2=ref.C2):
    """Command-filtered backstepping (Farrell et al., 2009) for (25), from its equations."""
    x1, x2, ah, t = ref.x1, ref.x2, ref.a_hat, ref.t
    yr, yr1 = ref.YR, sp.diff(ref.YR, t)
    e1 = x1 - yr
    v1 = e1 - xi1
    alpha1 = -c1 * e1 - ref.PHI1 * ah + yr1
    e2 = x2 - xc
    alpha2 = -v1 - c2 * e2 - ref.PHI2 * ah + rc + ref.high_gain_terms(e2)
    omega_ = [alpha2, ref.BETA1, ref.BETA2]
    k_omega = ref.k1 * omega_[0] + ref.k2 * omega_[1] + ref.k3 * omega_[2]
    rates = [rc, -2 * zeta * omega * rc - omega**2 * (xc - alpha1),
             -c1 * xi1 + (xc - alpha1)]
    return ref.Controller(uc=[k_omega / ref.BETA1, k_omega / ref.BETA2], z_rho=e2,
                          tau=ref.PHI1 * v1 + ref.PHI2 * e2, omega=omega_,
                          states=(xc, rc, xi1), rates=rates,
                          start=[alpha1, sp.Integer(0), sp.Integer(0)])


def _block(**kw):
    p = paper.PARAMETERS
    return blocks.command_filtered_controller(paper.model(), c=p["c"], Gamma=p["Gamma"],
                                              omega=OMEGA, zeta=ZETA, **kw)


def test_command_rate_and_filter_equal_the_reference_at_random_points():
    ref.compare_at_random_points(_block(), cfb_controller())


def test_the_outputs_z_are_the_compensated_errors():
    block = _block()
    rng = np.random.default_rng(11)
    values = ref.block_inputs(block, rng, 0.7)
    xs = rng.uniform(-1.0, 1.0, size=3)
    got = dict(zip(block.output_labels,
                   block.output(0.7, xs, np.array([values[n] for n in block.input_labels]))))
    e1 = values["x[0]"] - values["yr[0]"]
    assert got["z[0]"] == pytest.approx(e1 - xs[2], rel=1e-14)
    assert got["z[1]"] == pytest.approx(values["x[1]"] - xs[0], rel=1e-14)


def test_the_filter_starts_at_rest_at_the_virtual_control():
    loop = paper.closed_loop_case(1, controller=_block())
    x0 = dict(zip(loop.state_labels, hf.initial_state(loop)))
    p = paper.PARAMETERS
    alpha1 = -p["c"][0] * p["x0"][0] - (1 + p["x0"][0] ** 2) * p["a_hat0"][0] + 3.0
    assert x0["controller_x_c[0]"] == pytest.approx(alpha1, rel=1e-14)
    assert x0["controller_x_c_dot[0]"] == 0.0 and x0["controller_xi_c[0]"] == 0.0


@pytest.mark.slow
def test_case3_trajectory_equals_the_reference_within_1e_6():
    truth, response = ref.trajectory(cfb_controller(),
                                     paper.closed_loop_case(3, controller=_block()))
    gaps = ref.largest_gaps(truth, response)
    assert max(gaps.values()) < 1e-6, gaps


def test_compensated_errors_obey_the_ideal_error_equation_whatever_the_filter():
    # v1' = -c1 v1 + v2 + (a - a_hat) phi1 holds exactly along the loop (the
    # filter's lag is removed by xi1), with a slow filter as with a fast one
    for omega in (100.0, 500.0):
        loop = paper.closed_loop_case(1, controller=blocks.command_filtered_controller(
            paper.model(), c=[60.0, 60.0], Gamma=0.0005, omega=omega, zeta=0.7))
        r = hf.simulate(loop, 0.5, n_points=5001, rtol=1e-10, atol=1e-12,
                        max_steps=200_000)
        tt, out = r.time, r.outputs
        v1, v2 = np.asarray(out["z[0]"]), np.asarray(out["z[1]"])
        x1, a_hat = np.asarray(out["x[0]"]), np.asarray(out["a_hat[0]"])
        predicted = -60.0 * v1 + v2 + (2.0 - a_hat) * (1 + x1**2)
        measured = np.gradient(v1, tt)
        inner = slice(10, -10)
        scale = np.max(np.abs(predicted[inner]))
        assert np.max(np.abs(measured - predicted)[inner]) < 1e-3 * scale, omega
