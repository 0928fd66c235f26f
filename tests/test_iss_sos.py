"""Layer 3: SOS ISS-Lyapunov certificates, checked independently on a grid."""

import numpy as np
import pytest
import sympy as sp

from hysteresis_ftc.iss import check_iss, sos_certificate

xi, x, x2, y1, y2, u, a = sp.symbols("xi x x2 y1 y2 u a")


def _dissipation_holds(ev, f, states, inputs, params=None, samples=None):
    """Check V > 0, l > 0 and dV/dxi . f <= -l + sigma at sample points.

    Independent of the Gram machinery: plain float evaluation of the
    returned polynomials.
    """
    V, sigma, l = ev.V, ev.sigma, ev.l  # noqa: E741 - the SOS multiplier's name
    grad = [sp.diff(V, s) for s in states]
    f = list(f) if isinstance(f, (list, tuple)) else [f]
    args = list(states) + list(inputs) + list(params or [])
    Vdot = sp.lambdify(args, sum(g * fi for g, fi in zip(grad, f)))
    Vf = sp.lambdify(args, V)
    sf = sp.lambdify(args, sigma)
    lf = sp.lambdify(args, l)
    for point in samples:
        vd, vv, ss, ll = (float(fn(*point)) for fn in (Vdot, Vf, sf, lf))
        norm = sum(p * p for p in point[:len(states)])
        scale = 1.0 + abs(vd) + abs(ss) + abs(ll)
        if norm > 0:
            assert vv > 0 and ll > 0, point
        assert vd <= -ll + ss + 1e-9 * scale, point


def _grid(n_state, n_input, n_param=0, lo=-3, hi=3, k=7, param_box=None, seed=0):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(lo, hi, size=(400, n_state + n_input))
    pts = np.vstack([pts, rng.uniform(-0.1, 0.1, size=(100, n_state + n_input))])
    if n_param:
        lo_a, hi_a = param_box
        pa = rng.uniform(lo_a, hi_a, size=(len(pts), n_param))
        pts = np.hstack([pts, pa])
    return [tuple(p) for p in pts]


def test_cubic_needs_degree_four_and_gets_a_verified_certificate():
    ev = sos_certificate(-xi**3 + x, [xi], [x], degrees=(2, 4))
    assert (ev.result, ev.kind, ev.degree) == ("ISS", "verified certificate", 4)
    assert [att.outcome for att in ev.attempts] == [
        "no certificate at this degree", "verified certificate"]
    assert ev.attempts[1].margin > ev.attempts[1].residual
    _dissipation_holds(ev, -xi**3 + x, [xi], [x], samples=_grid(1, 1))


def test_cubic_field_is_iss_with_the_certificate_in_the_guarantee():
    report = check_iss(-xi**3 + x, [xi], [x])
    assert report.verdict == "ISS"
    assert report.locally_iss is True
    assert report.layer("linearization").result == "inconclusive"
    assert report.layer("sos").kind == "verified certificate"
    assert report.guarantee.startswith("ISS, by a verified certificate")
    assert "degree-4 SOS ISS-Lyapunov function" in report.guarantee
    # Settled: no simulation was needed.
    with pytest.raises(KeyError, match="'falsification' did not run"):
        report.layer("falsification")


def test_no_certificate_is_never_not_iss():
    ev = sos_certificate(-xi + xi**2 * x, [xi], [x], degrees=(2, 4))
    assert ev.result == "inconclusive"
    assert all(att.outcome == "no certificate at this degree" for att in ev.attempts)
    assert "says nothing against ISS" in ev.summary
    assert ev.V is None


def test_box_certificate_holds_inside_the_box():
    f = [-y1 + a * y2, -a * y1 - y2 - y2**3 + u]
    ev = sos_certificate(f, [y1, y2], [u], [a], [(-2.0, 2.0)], degrees=(2,))
    assert (ev.result, ev.kind) == ("ISS", "verified certificate")
    _dissipation_holds(ev, f, [y1, y2], [u], [a],
                       samples=_grid(2, 1, 1, param_box=(-2.0, 2.0)))


def test_two_dimensional_cubic_field():
    f = [-y1**3 + y2, -y1 - y2**3 + u]
    ev = sos_certificate(f, [y1, y2], [u], degrees=(2, 4))
    assert (ev.result, ev.kind, ev.degree) == ("ISS", "verified certificate", 4)
    _dissipation_holds(ev, f, [y1, y2], [u], samples=_grid(2, 1))


def test_product_input_with_parameter_box():
    f = -xi - a * xi**3 + x * x2
    ev = sos_certificate(f, [xi], [x, x2], [a], [(0.5, 2.0)], degrees=(2,))
    assert (ev.result, ev.kind) == ("ISS", "verified certificate")
    _dissipation_holds(ev, f, [xi], [x, x2], [a],
                       samples=_grid(1, 2, 1, param_box=(0.5, 2.0)))


def test_non_polynomial_field_is_not_for_this_layer():
    ev = sos_certificate(-xi + sp.sin(x), [xi], [x])
    assert ev.result == "inconclusive"
    assert "not polynomial" in ev.summary


def test_bad_degrees_are_rejected():
    with pytest.raises(ValueError, match="'degrees' parameter of sos_certificate"):
        sos_certificate(-xi + x, [xi], [x], degrees=(3,))
