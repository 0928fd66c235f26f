"""Layer 2: one Lyapunov matrix for the box, where vertex eigenvalues mislead."""

import numpy as np
import pytest
import sympy as sp

from hysteresis_ftc.iss import check_iss, linearization, robust_lmi
from hysteresis_ftc.iss._robust_lmi import exact_positive_definite

y1, y2, u, a = sp.symbols("y1 y2 u a")

# Both vertex matrices are triangular with eigenvalues -1, -1; at a = 1/2
# the matrix [[-1, 5], [5, -1]] has the eigenvalue 4.
MISLEAD = ([-y1 + 10 * a * y2, 10 * (1 - a) * y1 - y2 + u], [y1, y2], [u], [a],
           [(0.0, 1.0)])
# Skew coupling: V = |y|^2 decreases for every a; nonlinear damping in y2.
ROBUST = ([-y1 + a * y2, -a * y1 - y2 - y2**3 + u], [y1, y2], [u], [a],
          [(-2.0, 2.0)])


def _A(a_value):
    return np.array([[-1.0, 10 * a_value], [10 * (1 - a_value), -1.0]])


def test_vertex_eigenvalues_alone_would_say_stable():
    for a_value in (0.0, 1.0):
        assert np.linalg.eigvals(_A(a_value)).real.max() < 0
    assert np.linalg.eigvals(_A(0.5)).real.max() == pytest.approx(4.0)


def test_lmi_finds_no_common_lyapunov_matrix():
    ev = robust_lmi(*MISLEAD)
    assert ev.result == "inconclusive"
    assert ev.status == "infeasible"
    assert "does not mean instability" in ev.summary


def test_linearisation_inside_the_box_proves_not_iss():
    ev = linearization(*MISLEAD)
    by_a = {float(p.parameters[a]): p.stability for p in ev.points}
    assert by_a == {0.0: "stable", 0.5: "unstable", 1.0: "stable"}
    report = check_iss(*MISLEAD)
    assert report.verdict == "not ISS"
    assert report.locally_iss is False
    assert "at a = 0.5" in report.guarantee
    assert "proved" in report.guarantee


def test_robust_field_gets_a_verified_common_lyapunov_matrix():
    ev = robust_lmi(*ROBUST)
    assert (ev.result, ev.kind) == ("locally ISS", "verified certificate")
    P = ev.P
    assert np.linalg.eigvalsh(P).min() > 0
    # Independent check inside the box (not only at the vertices the LMI saw).
    for a_value in np.linspace(-2.0, 2.0, 41):
        A = np.array([[-1.0, a_value], [-a_value, -1.0]])
        assert np.linalg.eigvalsh(A.T @ P + P @ A).max() < 0
    # margin/2 bounds the decay rate of |e|; here A + A^T = -2 I for P = I.
    assert ev.margin > 0


def test_linear_field_over_a_box_is_iss_by_the_lmi():
    f = [-y1 + a * y2, -a * y1 - y2 + u]
    ev = robust_lmi(f, [y1, y2], [u], [a], [(-2.0, 2.0)])
    assert (ev.result, ev.kind) == ("ISS", "verified certificate")
    report = check_iss(f, [y1, y2], [u], [a], [(-2.0, 2.0)])
    assert report.verdict == "ISS"
    assert report.guarantee.startswith("ISS for every parameter in the box, by a "
                                       "verified certificate")


def test_exact_positive_definite():
    from fractions import Fraction as F
    assert exact_positive_definite([[F(2), F(1)], [F(1), F(2)]])
    assert not exact_positive_definite([[F(1), F(1)], [F(1), F(1)]])
    assert not exact_positive_definite([[F(1), F(2)], [F(2), F(1)]])
