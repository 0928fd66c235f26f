"""Dynamic surface control against an implementation written here from its equations.

The reference is Swaroop, Hedrick, Yip and Gerdes' (2000) dynamic surface
control for the paper's plant (25) (rho = 2), with the paper's adaptation
and failure compensation, written out by hand in sympy below: one filter
``tau s1' + s1 = alpha1`` started at ``alpha1(0)``, the surfaces
``z1 = x1 - y_r``, ``z2 = x2 - s1``, the tuning function ``phi1 z1 + phi2 z2``
and the high-gain terms of (8). The package's block is compared with it at
random points (its command, its command rate, its filter's rate), and the
closed loop of Case 3 with the single-ODE loop of ``_reference_loop``.
"""

import _reference_loop as ref
import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import blocks
from hysteresis_ftc.systems import paper

TAU = 0.005
s1 = sp.Symbol("s1", real=True)


def dsc_controller(tau=TAU, c1=ref.C1, c2=ref.C2):
    """DSC (Swaroop et al., 2000) for (25), from its equations."""
    x1, x2, ah, t = ref.x1, ref.x2, ref.a_hat, ref.t
    yr, yr1 = ref.YR, sp.diff(ref.YR, t)
    z1 = x1 - yr
    alpha1 = -c1 * z1 - ref.PHI1 * ah + yr1          # the first virtual control
    s1_dot = (alpha1 - s1) / tau                       # its filter
    z2 = x2 - s1                                       # the second surface
    alpha2 = -z1 - c2 * z2 - ref.PHI2 * ah + s1_dot + ref.high_gain_terms(z2)
    omega = [alpha2, ref.BETA1, ref.BETA2]
    k_omega = ref.k1 * omega[0] + ref.k2 * omega[1] + ref.k3 * omega[2]
    return ref.Controller(uc=[k_omega / ref.BETA1, k_omega / ref.BETA2], z_rho=z2,
                          tau=ref.PHI1 * z1 + ref.PHI2 * z2, omega=omega, states=(s1,),
                          rates=[s1_dot], start=[alpha1.subs(s1, 0)])


def _block(**kw):
    p = paper.PARAMETERS
    return blocks.dynamic_surface_controller(paper.model(), c=p["c"], Gamma=p["Gamma"],
                                             tau=TAU, **kw)


def test_command_rate_and_filter_equal_the_reference_at_random_points():
    ref.compare_at_random_points(_block(), dsc_controller())


def test_the_filter_starts_at_the_virtual_control_it_filters():
    loop = paper.closed_loop_case(1, controller=_block())
    x0 = hf.initial_state(loop)
    p = paper.PARAMETERS
    x1, yr1 = p["x0"][0], 3.0                              # y_r(0) = 0, y_r'(0) = 3
    alpha1 = -p["c"][0] * x1 - (1 + x1**2) * p["a_hat0"][0] + yr1
    assert x0[loop.state_labels.index("controller_s[0]")] == pytest.approx(alpha1, rel=1e-14)


@pytest.mark.slow
def test_case3_trajectory_equals_the_reference_within_1e_6():
    truth, response = ref.trajectory(dsc_controller(),
                                     paper.closed_loop_case(3, controller=_block()))
    gaps = ref.largest_gaps(truth, response)
    assert max(gaps.values()) < 1e-6, gaps
    s = response.states[response.state_labels.index("controller_s[0]")]
    assert np.max(np.abs(s - truth["c[0]"])) / np.max(np.abs(truth["c[0]"])) < 1e-6
