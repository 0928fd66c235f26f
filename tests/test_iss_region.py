"""Layer 4: contraction by interval arithmetic, against hand-derived bounds."""

import math

import numpy as np
import pytest
import sympy as sp
from mpmath import iv

from hysteresis_ftc.iss import check_iss, region_check
from hysteresis_ftc.iss._region import interval_eval

xi, x, y1, y2, u, a = sp.symbols("xi x y1 y2 u a")


@pytest.mark.parametrize("expr", [
    xi**2 * x - sp.sin(xi) * sp.exp(x),
    sp.tanh(xi) / (1 + x**2) + sp.atan(x * xi),
    sp.cosh(xi) - sp.sqrt(1 + x**2) + sp.Abs(xi - x),
    sp.Rational(1, 3) * xi**3 - sp.log(2 + sp.cos(x)),
])
def test_interval_enclosure_contains_sampled_values(expr):
    box = {xi: (-1.5, 0.5), x: (-0.5, 2.0)}
    enclosure = interval_eval(expr, {s: iv.mpf(list(b)) for s, b in box.items()})
    lo, hi = float(enclosure.a), float(enclosure.b)
    fun = sp.lambdify([xi, x], expr)
    rng = np.random.default_rng(1)
    for p in rng.uniform([-1.5, -0.5], [0.5, 2.0], size=(500, 2)):
        assert lo <= fun(*p) <= hi


def test_global_contraction_with_the_hand_rate_and_gain():
    # J = -2 + cos(xi) in [-3, -1]; df/dx = 1 - tanh(x)^2 in [0, 1].
    ev = region_check(-2 * xi + sp.sin(xi) + sp.tanh(x), [xi], [x])
    assert (ev.result, ev.kind) == ("ISS", "proof")
    assert ev.rate == pytest.approx(1.0, rel=1e-12)
    assert ev.gain == pytest.approx(1.0, rel=1e-12)
    assert math.isinf(ev.state_radius)
    report = check_iss(-2 * xi + sp.sin(xi) + sp.tanh(x), [xi], [x])
    assert report.verdict == "ISS"
    assert report.guarantee.startswith("ISS, proved (region)")
    assert "linear gain 1" in report.guarantee


def test_weights_of_a_two_dimensional_metzler_majorant():
    # J = [[-2, a cos(y2)], [0.5 cos(y1) - 0.5 y1 sin(y1) ..]] is not needed:
    # take a triangular field whose majorant is M = [[-2, 1], [0, -1]].
    f = [-2 * y1 + sp.sin(y2), -y2 + u]
    ev = region_check(f, [y1, y2], [u])
    assert ev.result == "ISS"
    M = np.array([[-2.0, 1.0], [0.0, -1.0]])
    d = -np.linalg.solve(M, np.ones(2))
    d /= d.max()
    assert ev.weights == pytest.approx(d)
    assert ev.rate == pytest.approx(min(-(M @ d) / d))
    # |df/du|: only the second row, 1 / d_2.
    assert ev.gain == pytest.approx((1.0 / d[1]) / ev.rate)


def test_regional_contraction_for_quadratic_coupling():
    # J = -1 + 2 xi x; on |xi|, |x| <= 0.1 it lies in [-1.02, -0.98].
    ev = region_check(-xi + xi**2 * x, [xi], [x])
    assert (ev.result, ev.kind) == ("locally ISS", "proof")
    assert ev.state_radius == 0.1
    assert ev.rate == pytest.approx(0.98, rel=1e-12)
    assert ev.gain == 0.0          # df/dx = xi^2 vanishes at the equilibrium


def test_arctangent_is_only_regionally_contracting():
    # J = -1 / (1 + xi^2) -> 0 at infinity; on |xi| <= 1 it is <= -1/2.
    ev = region_check(-sp.atan(xi) + x, [xi], [x])
    assert ev.result == "locally ISS"
    assert ev.rate == pytest.approx(0.5)
    assert ev.gain == pytest.approx(2.0)
    assert ev.input_radius == pytest.approx(0.5)   # min(1, c R / L)


def test_cubic_has_no_uniform_contraction():
    ev = region_check(-xi**3 + x, [xi], [x])
    assert (ev.result, ev.kind) == ("inconclusive", "proof")


def test_bad_radii_are_rejected():
    with pytest.raises(ValueError, match="'radii' parameter of region_check"):
        region_check(-xi + x, [xi], [x], radii=(-1.0,))
