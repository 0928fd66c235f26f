"""Study metrics against closed forms on hand-made responses."""

import math

import control as ct
import numpy as np
import pytest

from hysteresis_ftc.studies.metrics import (
    integral_squared_error,
    max_error_final,
    recovery_time,
    study_metrics,
)


def response(t, **signals):
    labels = list(signals)
    y = np.vstack([np.asarray(signals[k], dtype=float) for k in labels])
    return ct.TimeResponseData(t, y, np.zeros((0, t.size)), np.zeros((0, t.size)),
                               output_labels=labels, issiso=False)


T = np.linspace(0.0, np.pi, 20001)


def test_integral_squared_error_of_a_sine():
    r = response(T, e=np.sin(T))
    # int_0^pi sin^2 = pi / 2; trapezoidal error ~ h^2
    assert integral_squared_error(r) == pytest.approx(np.pi / 2, rel=1e-8)


def test_max_error_over_the_final_window():
    r = response(T, e=np.cos(T))
    assert max_error_final(r, window=0.5) == pytest.approx(1.0)  # cos(pi) = -1
    assert max_error_final(response(T, e=T), window=1.0) == pytest.approx(np.pi)


def test_recovery_time_of_an_exponential_transient():
    t = np.linspace(0.0, 10.0, 100001)
    at, tol = 2.0, 0.05
    e = np.where(t < at, 0.0, np.exp(-(t - at)))
    r = response(t, e=e)
    # |e| = exp(-(t - at)) <= tol from t - at = ln(1/tol)
    assert recovery_time(r, at, tol=tol) == pytest.approx(math.log(1 / tol), abs=2e-4)
    assert recovery_time(r, 20.0, tol=tol) != recovery_time(r, 20.0, tol=tol)  # nan
    assert recovery_time(response(t, e=0 * t), at, tol=tol) == 0.0
    assert math.isnan(recovery_time(response(t, e=np.ones_like(t)), at, tol=tol))


def test_study_metrics_names_and_values():
    t = np.linspace(0.0, 2.0, 2001)
    uc0 = np.sin(2 * np.pi * t)  # two periods: total variation 8, peak 1
    r = response(t, e=0 * t, **{"uc[0]": uc0, "uc[1]": 3 * t, "a_hat[0]": 1 + t,
                                "k_hat[0]": -t})
    m = study_metrics(r, failure_times={1: 0.5})
    assert m["uc_peak[0]"] == pytest.approx(1.0, rel=1e-5)
    assert m["uc_tv[0]"] == pytest.approx(8.0, rel=1e-5)
    assert m["uc_peak[1]"] == pytest.approx(6.0)
    assert m["uc_tv[1]"] == pytest.approx(6.0)
    assert m["a_hat_final[0]"] == 3.0 and m["k_hat_final[0]"] == -2.0
    assert m["recovery_failure2"] == 0.0
    assert m["ise"] == 0.0


# --------------------------------------------------------------------------
# The chattering index.
# --------------------------------------------------------------------------

from hysteresis_ftc.studies.metrics import chattering  # noqa: E402


def test_chattering_counts_the_reversals_of_a_sine():
    t = np.linspace(0.0, 101.0, 100001)
    # sin 3t turns every pi/3 s: 3 / pi reversals per second (less the last one,
    # which the window ends before it is confirmed)
    assert chattering(np.sin(3 * t), t) == pytest.approx(3 / np.pi, rel=0.02)


def test_chattering_of_a_square_wave_is_its_switching_rate():
    t = np.linspace(0.0, 6.0, 60001)
    square = np.sign(np.sin(2 * np.pi * 50 * t))  # 100 switches per second
    assert chattering(square, t) == pytest.approx(100.0, rel=0.02)


def test_chattering_ignores_wiggles_below_the_threshold():
    t = np.linspace(0.0, 11.0, 11001)
    smooth = np.sin(0.5 * t)  # two reversals in the window [1, 11], at pi and 3 pi
    # wiggles faster than the smooth signal moves, of a swing (1e-3) below the
    # default threshold (1e-3 of a range of 2)
    noisy = smooth + 5e-4 * np.sin(2 * np.pi * 200 * t)
    assert chattering(noisy, t) == chattering(smooth, t) == pytest.approx(0.2)
    assert chattering(noisy, t, threshold=1e-5) > 300


def test_chattering_of_a_constant_or_too_short_signal_is_zero():
    t = np.linspace(0.0, 2.0, 201)
    assert chattering(np.ones_like(t), t) == 0.0
    assert chattering(np.sin(t), t, start=5.0) == 0.0


def test_the_compiled_reversal_count_is_the_interpreted_one():
    # with numba, chattering counts in compiled code; the Python loop it is
    # compiled from is the reference, on random walks, switching signals,
    # plateaus and a NaN
    from hysteresis_ftc.studies import metrics

    compiled = metrics._reversal_counter()
    assert compiled is not metrics._reversals  # the test extras install numba
    rng = np.random.default_rng(7)
    signals = [np.cumsum(rng.standard_normal(5000)),
               np.sign(np.sin(np.linspace(0.0, 300.0, 4001))),
               np.repeat(rng.standard_normal(50), 40),
               np.r_[np.sin(np.linspace(0.0, 20.0, 300)), np.nan, np.cos(np.linspace(0, 9, 99))]]
    for s in signals:
        for delta in (0.0, 1e-3, 0.5):
            assert compiled(s, delta) == metrics._reversals(s, delta)
