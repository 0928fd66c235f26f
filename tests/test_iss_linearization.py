"""Layer 1: exact Hurwitz decisions and the linearisation verdicts."""

import numpy as np
import pytest
import sympy as sp

from hysteresis_ftc.iss import check_iss, linearization
from hysteresis_ftc.iss._linearization import classify_matrix, hurwitz

xi, x, y1, y2, u, a = sp.symbols("xi x y1 y2 u a")


def _numpy_class(A):
    top = np.linalg.eigvals(np.array(A, dtype=float)).real.max()
    return "stable" if top < -1e-9 else "unstable" if top > 1e-9 else "critical"


@pytest.mark.parametrize("seed", range(4))
def test_exact_classification_agrees_with_numpy_eigenvalues(seed):
    # Small integer matrices hit repeated and imaginary-axis eigenvalues often.
    rng = np.random.default_rng(seed)
    for _ in range(40):
        n = int(rng.integers(1, 5))
        A = sp.Matrix(n, n, lambda i, j: int(rng.integers(-2, 3)))
        stability, exact, _ = classify_matrix(A)
        assert exact
        assert stability == _numpy_class(A), A


@pytest.mark.parametrize("roots, expected", [
    ([-1, -2, -3], True),
    ([-1, complex(-0.5, 2), complex(-0.5, -2)], True),
    ([-1, 2j, -2j], False),            # on the axis
    ([-1, complex(0.1, 1), complex(0.1, -1)], False),
    ([0, -1], False),
])
def test_routh_against_polynomials_with_known_roots(roots, expected):
    coeffs = np.real(np.poly(roots))
    from fractions import Fraction
    assert hurwitz([Fraction(c).limit_denominator(10**6) for c in coeffs]) is expected


def test_imaginary_axis_roots_are_critical_not_unstable():
    # p(s) = (s^2 + 1)(s + 1): companion matrix.
    A = sp.Matrix([[0, 1, 0], [0, 0, 1], [-1, -1, -1]])
    assert classify_matrix(A)[:2] == ("critical", True)
    # (s^2 + 1)(s - 1): one root on the right as well.
    B = sp.Matrix([[0, 1, 0], [0, 0, 1], [1, -1, 1]])
    assert classify_matrix(B)[:2] == ("unstable", True)


def test_linear_hurwitz_field_is_iss_by_proof():
    report = check_iss(-2 * xi + x, [xi], [x])
    assert report.verdict == "ISS"
    assert report.guarantee.startswith("ISS, proved (linearization)")
    ev = report.layer("linearization")
    assert (ev.result, ev.kind) == ("ISS", "proof")
    assert ev.points[0].jacobian == sp.Matrix([[-2]])


def test_linear_unstable_field_is_not_iss_by_proof():
    report = check_iss([y1 + y2, -y2 + u], [y1, y2], [u])
    assert report.verdict == "not ISS"
    assert report.locally_iss is False
    assert report.guarantee.startswith("Not ISS, proved (linearization)")
    assert "positive real part (max Re = 1)" in report.guarantee
    assert [ev.layer for ev in report.layers] == ["linearization"]


def test_linear_field_with_eigenvalues_on_the_axis_is_not_iss():
    report = check_iss([y2, -y1 + u], [y1, y2], [u])
    assert report.verdict == "not ISS"
    assert "imaginary axis" in report.guarantee


def test_cubic_linearisation_is_inconclusive():
    ev = linearization(-xi**3 + x, [xi], [x])
    assert (ev.result, ev.kind) == ("inconclusive", "proof")
    assert ev.points[0].stability == "critical"


def test_quadratic_input_coupling_is_locally_iss_by_linearisation():
    ev = linearization(-xi + xi**2 * x, [xi], [x])
    assert (ev.result, ev.kind) == ("locally ISS", "proof")


def test_shifted_equilibrium():
    # xi' = -(xi - 1) + x has its equilibrium at xi* = 1.
    ev = linearization(-(xi - 1) + x, [xi], [x], equilibrium=[1.0])
    assert ev.result == "ISS"


def test_non_rational_jacobian_falls_back_to_a_numerical_certificate():
    ev = linearization(-sp.sqrt(2) * xi + x, [xi], [x])
    assert (ev.result, ev.kind) == ("ISS", "numerical certificate")


def test_box_samples_are_only_evidence():
    ev = linearization([-y1 + a * y2, -a * y1 - y2 + u], [y1, y2], [u], [a],
                       [(-1.0, 1.0)])
    assert (ev.result, ev.kind) == ("locally ISS", "evidence")
    assert not ev.covers_box
    assert sorted(float(p.parameters[a]) for p in ev.points) == [-1.0, 0.0, 1.0]
