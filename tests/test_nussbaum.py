"""The Nussbaum controller against an implementation written here from its equations.

The reference is the paper's design for (25) (rho = 2) with Ye and Jiang's
(1998) Nussbaum gain in place of the known signs, written out by hand
below: ``alpha2`` of (8), ``alpha_bar = alpha2 + k2 beta1 + k3 beta2``,
``uc_j = N(k1) alpha_bar / beta_j`` with ``N(k) = k^2 cos k``, and
``omega = [alpha_bar, beta1, beta2]`` for the update law (13). Beside the
random points and the trajectory: one controller, declared for unknown
control directions, tracks the plant with ``b = [1, 1]`` and with ``b =
[-1, -1]``.
"""

import _reference_loop as ref
import numpy as np
import pytest
import sympy as sp

import hysteresis_ftc as hf
from hysteresis_ftc import StrictFeedbackModel, blocks
from hysteresis_ftc.systems import closed_loop, paper


def nussbaum_controller(c1=ref.C1, c2=ref.C2):
    """The paper's (5)-(10) with the Nussbaum command, for (25)."""
    x1, x2, ah, t = ref.x1, ref.x2, ref.a_hat, ref.t
    yr, yr1, yr2 = ref.YR, sp.diff(ref.YR, t), sp.diff(ref.YR, t, 2)
    z1 = x1 - yr
    alpha1 = -c1 * z1 - ref.PHI1 * ah
    da1_dx1, da1_dah = -c1 - 2 * x1 * ah, -ref.PHI1
    z2 = x2 - yr1 - alpha1
    omega2 = ref.PHI2 - da1_dx1 * ref.PHI1
    tau2 = ref.PHI1 * z1 + omega2 * z2
    alpha2 = (-omega2 * ah - z1 - c2 * z2 + yr2 + da1_dx1 * x2 + c1 * yr1
              + da1_dah * ref.GAMMA * tau2 + ref.high_gain_terms(z2))
    alpha_bar = alpha2 + ref.k2 * ref.BETA1 + ref.k3 * ref.BETA2
    gain = ref.k1**2 * sp.cos(ref.k1)
    return ref.Controller(uc=[gain * alpha_bar / ref.BETA1, gain * alpha_bar / ref.BETA2],
                          z_rho=z2, tau=tau2, omega=[alpha_bar, ref.BETA1, ref.BETA2])


x1, x2 = sp.symbols("x1 x2")
#: The plant (25) declared with unknown control directions.
UNSIGNED = StrictFeedbackModel(
    x=[x1, x2], phi=[1 + x1**2, 1 + sp.sin(x1)],
    beta=[sp.Float(1.9) + sp.Float(0.1) * sp.sin(x1), sp.exp(x1)], b_sign=None,
    delta=sp.Float(0.4) * x1**2, name="(25), unknown directions")


def _block(model=None):
    p = paper.PARAMETERS
    return blocks.nussbaum_controller(paper.model() if model is None else model,
                                      c=p["c"], Gamma=p["Gamma"])


def test_command_and_its_rate_equal_the_reference_at_random_points():
    ref.compare_at_random_points(_block(UNSIGNED), nussbaum_controller())


def test_the_declared_signs_are_not_read():
    rng = np.random.default_rng(2)
    a, b = _block(), _block(UNSIGNED)
    for _ in range(3):
        values = ref.block_inputs(a, rng, 1.3)
        u = np.array([values[n] for n in a.input_labels])
        np.testing.assert_array_equal(a.output(1.3, [], u), b.output(1.3, [], u))


@pytest.mark.slow
def test_case3_trajectory_equals_the_reference_within_1e_6():
    truth, response = ref.trajectory(nussbaum_controller(),
                                     paper.closed_loop_case(3, controller=_block()))
    gaps = ref.largest_gaps(truth, response)
    assert max(gaps.values()) < 1e-6, gaps


#: The Nussbaum argument's adaptation rate ``Gamma_k[0, 0]`` of the runs below.
GAMMA_KAPPA = 0.01


def unknown_direction_loop(b, case):
    """The paper's loop of ``case`` for the plant with gains ``b``, one controller for all."""
    p = paper.PARAMETERS
    return closed_loop(UNSIGNED, a=[2.0], b=b, eta=paper.TRUTH["eta"], x0=p["x0"],
                       a_hat0=p["a_hat0"], k_hat0=p["k_hat0"],
                       Gamma_k=[GAMMA_KAPPA, p["Gamma_k"], p["Gamma_k"]],
                       controller=_block(UNSIGNED), failures=paper.failures(case),
                       iss="off")


@pytest.mark.parametrize("b", [[1.0, 1.0], [-1.0, -1.0]])
def test_one_controller_tracks_either_direction_with_its_transient(b):
    r = hf.simulate(unknown_direction_loop(b, 1), 10.0, n_points=2001)
    tt, e = r.time, np.abs(np.asarray(r.outputs["e"]))
    kappa = np.asarray(r.outputs["k_hat[0]"])
    gain = kappa**2 * np.cos(kappa)
    assert np.sign(gain[-1]) == np.sign(b[0])          # N(kappa) found the direction
    assert np.max(e[tt >= 9.0]) < 2e-2                 # the paper's floor (1.6e-2)
    assert np.max(e[tt >= 0.5]) < 3e-2                 # transient over in 0.5 s
    assert np.max(e) < 0.5                             # from e(0) = 0.3
