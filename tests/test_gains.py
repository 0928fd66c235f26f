"""High-gain functions: values, rates, and the flags their docstrings claim.

``bounded`` says whether ``g = exp(f)`` is bounded on ``[0, oo)``;
``integral_condition`` whether ``int_0^oo 1/g`` is finite (Theory, items 2
and 3). Both are checked here against numbers: the growth of ``g`` and the
integral of ``1/g`` over dyadic intervals far out, by quadrature.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from hysteresis_ftc import gains

T_POINTS = [0.0, 0.1, 0.5, 1.0, 2.5, 10.0, 1e3]

# independent hand formulas: (factory, kwargs, value(t), rate(t))
HAND = {
    "bounded": (gains.bounded, {},
                lambda t: math.exp(2.5 * math.atan(t)),
                lambda t: 2.5 / (1 + t * t) * math.exp(2.5 * math.atan(t))),
    "bounded_k1": (gains.bounded, dict(k=1.0),
                   lambda t: math.exp(math.atan(t)),
                   lambda t: math.exp(math.atan(t)) / (1 + t * t)),
    "literal": (gains.literal, {},
                lambda t: math.exp(math.exp(2.5 * math.atan(t))),
                lambda t: (math.exp(math.exp(2.5 * math.atan(t)))
                           * math.exp(2.5 * math.atan(t)) * 2.5 / (1 + t * t))),
    "polynomial": (gains.polynomial, {},
                   lambda t: (1 + t) ** 2, lambda t: 2 * (1 + t)),
    "polynomial_1.5": (gains.polynomial, dict(p=1.5),
                       lambda t: (1 + t) ** 1.5, lambda t: 1.5 * (1 + t) ** 0.5),
    "constant": (gains.constant, {}, lambda t: 10.0, lambda t: 0.0),
    "constant_3": (gains.constant, dict(g=3.0), lambda t: 3.0, lambda t: 0.0),
}


@pytest.mark.parametrize("t", T_POINTS)
@pytest.mark.parametrize("case", sorted(HAND))
def test_value_and_rate_against_hand_formulas(case, t):
    factory, kw, value, rate = HAND[case]
    g = factory(**kw)
    assert g.value(t) == pytest.approx(value(t), rel=1e-13)
    assert g(t) == pytest.approx(value(t), rel=1e-13)
    assert g.rate(t) == pytest.approx(rate(t), rel=1e-13, abs=1e-300)


@pytest.mark.parametrize("t", [0.1, 0.5, 1.0, 2.5, 10.0])
@pytest.mark.parametrize("case", sorted(HAND))
def test_rate_against_finite_difference(case, t):
    factory, kw, _, _ = HAND[case]
    g = factory(**kw)
    h = 1e-5 * (1 + t)
    fd = (g.value(t + h) - g.value(t - h)) / (2 * h)
    # central difference error ~ h^2 g'''/6, far below this tolerance
    assert g.rate(t) == pytest.approx(fd, rel=1e-7, abs=1e-9 * g.value(t))


def test_bounded_limit():
    g = gains.bounded()
    limit = math.exp(2.5 * math.pi / 2)
    assert limit == pytest.approx(50.75, abs=0.01)
    assert g.value(1e12) == pytest.approx(limit, rel=1e-10)
    ts = np.linspace(0.0, 1e3, 2001)
    assert max(g.value(t) for t in ts) < limit
    assert g.value(0.0) == 1.0


def test_literal_magnitudes_quoted_in_the_docs():
    g = gains.literal()
    assert 1e8 < g.value(2.5) < 1e9                          # "about 3e8 at 2.5 s"
    assert g.value(2.5) == pytest.approx(3.27e8, rel=0.01)
    assert g.value(1e12) == pytest.approx(math.exp(math.exp(2.5 * math.pi / 2)),
                                          rel=1e-9)          # about 1e22
    assert 1e21 < g.value(1e12) < 1e23


def test_overflow_gives_inf_not_an_exception():
    g = gains.literal(k=10.0)           # exp(exp(10 pi / 2)) overflows a float
    assert g.value(1e6) == math.inf
    assert g.rate(1e6) == math.inf


# --------------------------------------------------------------------------
# The flags against numbers.
# --------------------------------------------------------------------------

ALL_GAINS = {
    "bounded": gains.bounded(),
    "bounded_k1": gains.bounded(k=1.0),
    "literal": gains.literal(),
    "polynomial": gains.polynomial(),
    "polynomial_1.5": gains.polynomial(p=1.5),
    "polynomial_1.1": gains.polynomial(p=1.1),
    "constant": gains.constant(),
}


def inverse_integral(g, a, b):
    """int_a^b 1/g(t) dt by adaptive quadrature, to a tight relative tolerance."""
    val, err = quad(lambda t: 1.0 / g.value(t), a, b, epsrel=1e-10, epsabs=0.0,
                    limit=200)
    assert err <= 1e-8 * abs(val) + 1e-300
    return val


@pytest.mark.parametrize("name", sorted(ALL_GAINS))
def test_integral_condition_flag_matches_quadrature(name):
    g = ALL_GAINS[name]
    # J_k = int over [2^k, 2^(k+1)] of 1/g. The integral to infinity is the
    # sum of the J_k; far out their ratio tends to 2^(1-p) < 1 for (1+t)^p
    # (a convergent, geometric tail) and to 2 for a bounded gain (1/g tends
    # to a positive constant: J_k grows like 2^k and the sum diverges).
    ks = range(30, 36)
    J = [inverse_integral(g, 2.0 ** k, 2.0 ** (k + 1)) for k in ks]
    ratio = J[-1] / J[-2]
    converges = ratio < 1.0
    assert converges == g.integral_condition
    # the ratio has settled, so the geometric extrapolation of the tail holds
    ratios = np.array(J[1:]) / np.array(J[:-1])
    assert np.ptp(ratios) < 1e-6
    if g.integral_condition:
        assert ratio < 1.0 - 1e-3
    else:
        assert ratio == pytest.approx(2.0, rel=1e-6)
        # the integral over [0, T] grows without bound, at least like T / sup g
        assert sum(J) > 2.0 ** 35 / g.value(2.0 ** 36) * 0.99


def test_polynomial_integral_value():
    # int_0^oo (1 + t)^-p dt = 1 / (p - 1)
    for p in (1.5, 2.0, 3.0):
        g = gains.polynomial(p=p)
        total = inverse_integral(g, 0.0, 1.0) + sum(
            inverse_integral(g, 2.0 ** k, 2.0 ** (k + 1)) for k in range(0, 80))
        assert total == pytest.approx(1.0 / (p - 1.0), rel=1e-8)


@pytest.mark.parametrize("name", sorted(ALL_GAINS))
def test_bounded_flag_matches_growth(name):
    g = ALL_GAINS[name]
    # Bounded gains level off: g(2^(k+1)) / g(2^k) -> 1; (1 + t)^p does not
    # (the ratio tends to 2^p).
    g40, g41 = g.value(2.0 ** 40), g.value(2.0 ** 41)
    levels_off = g41 / g40 < 1.0 + 1e-9
    assert levels_off == g.bounded
    if g.bounded:
        # and never exceed their supremum, reached as t -> oo
        sup = g.value(1e300)
        assert sup < math.inf
        ts = np.r_[np.linspace(0.0, 10.0, 101), 2.0 ** np.arange(4, 60)]
        assert max(g.value(t) for t in ts) <= sup * (1 + 1e-12)


def test_by_name():
    for name in ("bounded", "literal", "polynomial", "constant"):
        g = gains.by_name(name)
        assert isinstance(g, gains.HighGain)
        assert g.name == name
    g = gains.polynomial(p=3.0)
    assert gains.by_name(g) is g
    assert gains.by_name("bounded").value(1.0) == pytest.approx(
        HAND["bounded"][2](1.0), rel=1e-14)


def test_by_name_rejects_unknown_name():
    with pytest.raises(ValueError, match=r"The 'gain' parameter.*one of "
                       r"\['bounded', 'constant', 'literal', 'polynomial'\]"):
        gains.by_name("fast")


def test_by_name_rejects_wrong_type():
    with pytest.raises(TypeError, match="The 'gain' parameter"):
        gains.by_name(3.0)


@pytest.mark.parametrize("factory, kw, exc, param", [
    (gains.bounded, dict(k=0.0), ValueError, "k"),
    (gains.bounded, dict(k=-1.0), ValueError, "k"),
    (gains.bounded, dict(k=math.nan), ValueError, "k"),
    (gains.bounded, dict(k="2.5"), TypeError, "k"),
    (gains.literal, dict(k=0.0), ValueError, "k"),
    (gains.literal, dict(k=math.inf), ValueError, "k"),
    (gains.literal, dict(k=None), TypeError, "k"),
    (gains.polynomial, dict(p=1.0), ValueError, "p"),     # p > 1 for (24)
    (gains.polynomial, dict(p=0.5), ValueError, "p"),
    (gains.polynomial, dict(p=math.nan), ValueError, "p"),
    (gains.polynomial, dict(p="2"), TypeError, "p"),
    (gains.constant, dict(g=0.0), ValueError, "g"),
    (gains.constant, dict(g=-10.0), ValueError, "g"),
    (gains.constant, dict(g=math.inf), ValueError, "g"),
    (gains.constant, dict(g=[10.0]), TypeError, "g"),
])
def test_bad_parameters(factory, kw, exc, param):
    with pytest.raises(exc, match=rf"The '{param}' parameter of "
                       rf"gains\.{factory.__name__} must be"):
        factory(**kw)
