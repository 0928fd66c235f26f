"""Layer 5: escapes against the exact blow-up time, gains against exact limits."""

import math

import numpy as np
import pytest
import sympy as sp

from hysteresis_ftc.iss import check_iss, falsify

xi, x, y1, y2, u, a = sp.symbols("xi x y1 y2 u a")


def test_escape_time_matches_the_exact_blow_up():
    ev = falsify(-xi + xi**2 * x, [xi], [x], input_bound=1.0, state_radius=2.0)
    assert (ev.result, ev.kind) == ("not ISS", "evidence")
    cex = ev.counterexample
    assert cex.reproduced
    xi0 = float(cex.xi0[0])
    assert xi0 > 1.0
    # With x = 1 (what the adversary plays for xi > 0), 1/xi = 1 + (1/xi0 - 1) e^t,
    # so |xi| reaches R at t = ln((1 - 1/R) / (1 - 1/xi0)).
    R = cex.escape_radius
    exact = math.log((1 - 1 / R) / (1 - 1 / xi0))
    assert cex.escape_time == pytest.approx(exact, rel=1e-5)
    assert cex.input_bound == 1.0
    # The stored trajectory is the exact solution, under the input x = 1.
    assert cex.xi.shape == (1, cex.time.size) and cex.x.shape == (1, cex.time.size)
    assert cex.time[0] == 0.0 and cex.xi[0, 0] == xi0
    assert cex.time[-1] == pytest.approx(exact, rel=1e-5)
    np.testing.assert_array_equal(cex.x, 1.0)
    # compared as 1/xi, which stays well conditioned up to the escape
    np.testing.assert_allclose(1.0 / cex.xi[0], 1.0 + (1.0 / xi0 - 1.0)
                               * np.exp(cex.time), rtol=0, atol=1e-8)
    assert abs(cex.xi[0, -1]) == pytest.approx(R, rel=1e-6)


def test_quadratic_coupling_is_locally_but_not_globally_iss():
    report = check_iss(-xi + xi**2 * x, [xi], [x])
    assert report.verdict == "not ISS"
    assert report.locally_iss is True
    assert report.guarantee.startswith("Not ISS, by simulation (evidence, not a proof)")
    assert "locally ISS is proved (region)" in report.guarantee
    assert report.layer("sos").result == "inconclusive"
    cex = report.layer("falsification").counterexample
    assert f"t = {cex.escape_time:.4g}" in report.guarantee


def test_gain_estimate_of_a_linear_field_is_its_dc_gain():
    # xi' = -2 xi + x: the constant input 1 settles at 1/2, the largest
    # asymptotic value any |x| <= 1 can reach.
    ev = falsify(-2 * xi + x, [xi], [x], t_final=20.0)
    assert (ev.result, ev.kind) == ("inconclusive", "evidence")
    assert ev.counterexample is None
    assert ev.gain_estimate == pytest.approx(0.5, rel=1e-4)
    assert "evidence only" in ev.summary


def test_unstable_parameter_inside_the_box_is_found_by_simulation():
    f = [-y1 + 10 * a * y2, 10 * (1 - a) * y1 - y2 + u]
    ev = falsify(f, [y1, y2], [u], [a], [(0.0, 1.0)])
    assert ev.result == "not ISS"
    assert ev.counterexample.parameters == {a: 0.5}


def test_bad_options_are_rejected():
    with pytest.raises(ValueError, match="'escape_radius' parameter of falsify"):
        falsify(-xi + x, [xi], [x], state_radius=2.0, escape_radius=1.0)
    with pytest.raises(TypeError, match="'input_bound' parameter of falsify"):
        falsify(-xi + x, [xi], [x], input_bound="big")
