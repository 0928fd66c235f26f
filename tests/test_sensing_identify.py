"""Bouc-Wen identification from recorded actuator input and output."""

import numpy as np
import pytest
import scipy.integrate

from hysteresis_ftc import blocks
from hysteresis_ftc.sensing import bouc_wen_response, identify_bouc_wen


def _record(params, t, w, w_dot, zeta0=0.0):
    """The package's Bouc-Wen block driven by the exact w(t), integrated tightly.

    ``w`` and ``w_dot`` are callables; the block's own update and output
    functions are integrated by scipy, independently of the closed form.
    """
    act = blocks.bouc_wen_actuator(zeta0=zeta0, **params)
    sol = scipy.integrate.solve_ivp(
        lambda s, z: act.updfcn(s, z, [w(s), w_dot(s)], None), (t[0], t[-1]),
        [zeta0], method="DOP853", t_eval=t, rtol=1e-11, atol=1e-13)
    zeta = sol.y[0]
    v = np.array([act.outfcn(s, [z], [w(s), w_dot(s)], None)[0]
                  for s, z in zip(t, zeta)])
    return v, zeta


def test_response_has_the_limit_cycle_of_notes():
    # u = a sin(t), L = 1, chi2 = 0: the periodic loop peaks at
    # tanh(chi1 a) / chi1 and encloses 4 (a - tanh(chi1 a) / chi1) / chi1
    a, chi1 = 2.0, 1.5
    t = np.linspace(0.0, 6 * np.pi, 60001)
    u = a * np.sin(t)
    zeta = bouc_wen_response(u, chi1=chi1, chi2=0.0)
    last = t >= 4 * np.pi
    peak = np.tanh(chi1 * a) / chi1
    assert np.max(zeta[last]) == pytest.approx(peak, rel=1e-9)
    assert np.min(zeta[last]) == pytest.approx(-peak, rel=1e-9)
    area = abs(np.sum(0.5 * (zeta[last][1:] + zeta[last][:-1]) * np.diff(u[last])))
    assert area == pytest.approx(4 * (a - peak) / chi1, rel=1e-6)


@pytest.mark.parametrize("chi2, zeta0", [(0.0, 0.0), (0.6, -0.3), (-0.5, 0.4)])
def test_response_matches_the_block(chi2, zeta0):
    params = dict(mu1=1.0, mu2=1.0, chi1=1.2, chi2=chi2, L=1.0)
    t = np.linspace(0.0, 3.0, 3001)

    def w(s):
        return 2.5 * np.sin(2 * np.pi * s) + 0.4 * s

    def w_dot(s):
        return 5 * np.pi * np.cos(2 * np.pi * s) + 0.4

    _, zeta_block = _record(params, t, w, w_dot, zeta0=zeta0)
    zeta = bouc_wen_response(w(t), chi1=1.2, chi2=chi2, zeta0=zeta0)
    # exact between samples except where the input reverses between two of
    # them: the error is second order in the spacing there
    np.testing.assert_allclose(zeta, zeta_block, rtol=0, atol=5e-6)


@pytest.mark.parametrize("truth", [
    dict(mu1=1.0, mu2=1.0, chi1=1.0, chi2=0.0),   # the paper's actuators
    dict(mu1=0.8, mu2=1.5, chi1=1.3, chi2=0.4),
    dict(mu1=2.0, mu2=0.6, chi1=0.5, chi2=-0.3),
])
def test_identification_recovers_the_parameters(truth):
    t = np.linspace(0.0, 4.0, 2001)

    def w(s):
        return 3 * np.sin(2 * np.pi * s) * (0.3 + 0.7 * s / 4) + 0.5 * np.sin(7 * s)

    def w_dot(s):
        return (6 * np.pi * np.cos(2 * np.pi * s) * (0.3 + 0.7 * s / 4)
                + 3 * np.sin(2 * np.pi * s) * 0.7 / 4 + 3.5 * np.cos(7 * s))

    v, _ = _record(dict(truth, L=1.0), t, w, w_dot)
    w = w(t)
    fit = identify_bouc_wen(w, v)
    assert fit.success
    for key, value in truth.items():
        assert getattr(fit, key) == pytest.approx(value, rel=1e-3, abs=1e-3)
    assert fit.rms_residual < 1e-4
    errors = fit.errors(truth)
    assert abs(errors["mu1"]["error"]) < 1e-3
    block = blocks.bouc_wen_actuator(**fit.as_dict())
    assert block.name == "actuator"


def test_identification_with_output_noise_is_unbiased_to_the_noise_level():
    truth = dict(mu1=0.8, mu2=1.5, chi1=1.3, chi2=0.4)
    t = np.linspace(0.0, 4.0, 2001)
    v, _ = _record(dict(truth, L=1.0), t, lambda s: 3 * np.sin(2 * np.pi * s),
                   lambda s: 6 * np.pi * np.cos(2 * np.pi * s))
    w = 3 * np.sin(2 * np.pi * t)
    noisy = v + 0.01 * np.random.default_rng(0).standard_normal(v.size)
    fit = identify_bouc_wen(w, noisy)
    assert fit.rms_residual == pytest.approx(0.01, rel=0.1)
    for key, value in truth.items():
        assert getattr(fit, key) == pytest.approx(value, rel=0.05, abs=0.02)


def test_bad_records_are_rejected():
    w = np.sin(np.linspace(0, 10, 100))
    with pytest.raises(ValueError, match="'v' parameter of identify_bouc_wen must be "
                       "a record as long as w"):
        identify_bouc_wen(w, w[:50])
    with pytest.raises(ValueError, match="'w' parameter of identify_bouc_wen must be "
                       "an input that changes direction"):
        identify_bouc_wen(np.linspace(0, 1, 50), np.linspace(0, 1, 50))
    with pytest.raises(ValueError, match="at least 10 samples"):
        identify_bouc_wen(w[:5], w[:5])
    bad = w.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="finite records"):
        identify_bouc_wen(bad, w)
