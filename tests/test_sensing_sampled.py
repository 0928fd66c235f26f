"""Sampled-data simulation: the process, the hold, the noise, the limit Ts -> 0."""

import numpy as np
import pytest

from hysteresis_ftc import simulate
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.sensing import actuated_plant, flat_process, simulate_sampled, ukf_estimator
from hysteresis_ftc.systems import paper

LAG = 1e-3


@pytest.fixture(scope="module")
def loop2():
    return paper.closed_loop_case(2, lag=LAG)


def test_flat_process_agrees_with_the_interconnection(loop2):
    # the block-by-block evaluation against python-control's own resolution
    # of the same diagram, at random points on both sides of the failure
    process = actuated_plant(loop2)
    flat = flat_process(process)
    assert flat.state_labels == process.state_labels
    assert flat.output_labels == process.output_labels
    rng = np.random.default_rng(0)
    for t in (0.0, 1.0, 2.999, 3.0, 5.0):
        x = rng.normal(size=process.nstates)
        u = 20 * rng.normal(size=process.ninputs)
        np.testing.assert_allclose(flat._rhs(t, x, u), process._rhs(t, x, u),
                                   rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(flat._out(t, x, u), process._out(t, x, u),
                                   rtol=1e-13, atol=1e-12)


def test_process_outputs_follow_the_failure_model(loop2):
    process = actuated_plant(loop2)
    x = np.array([0.1, 0.2, 3.0, 0.5, -2.0, -0.25])  # x, (w1, zeta1), (w2, zeta2)
    out = dict(zip(process.output_labels, process.output(3.5, x, [0.0, 0.0])))
    # v = mu1 w + mu2 zeta (2); u1 stuck at 45 after 3 s, u2 healthy (3)
    assert out["v[0]"] == pytest.approx(3.5) and out["v[1]"] == pytest.approx(-2.25)
    assert out["u[0]"] == 45.0 and out["u[1]"] == pytest.approx(-2.25)
    out = dict(zip(process.output_labels, process.output(2.5, x, [0.0, 0.0])))
    assert out["u[0]"] == pytest.approx(3.5)


@pytest.mark.slow
def test_sampled_loop_converges_to_the_continuous_loop_at_first_order():
    # ZOH and forward-Euler adaptation are first order in Ts: halving Ts
    # halves the distance to the continuous closed loop. A failure instant
    # off the sampling grid (0.1337 s) must be a segment boundary, or the
    # order would drop.
    horizon = 0.2
    loop = paper.closed_loop_case(2, lag=LAG, failures=[Stuck(at=0.1337, value=45.0),
                                                         None])
    ref = simulate(loop, horizon, n_points=101, method="RK45", rtol=1e-9, atol=1e-11)
    periods = [2e-3, 1e-3, 5e-4]
    errors = []
    for Ts in periods:
        resp = simulate_sampled(loop, horizon, Ts=Ts, rtol=1e-8, atol=1e-10)
        step = int(round(2e-3 / Ts))
        assert np.allclose(resp.time[::step], ref.time, atol=1e-12)
        errors.append(np.max(np.abs(resp.outputs["y"][::step] - ref.outputs["y"])))
    errors = np.array(errors)
    assert np.all(np.diff(errors) < 0)
    order = np.polyfit(np.log(periods), np.log(errors), 1)[0]
    assert 0.85 < order < 1.15, (errors, order)
    assert errors[-1] < 2e-3


def _controller_at(loop, resp, k, x_fb):
    """The loop's controller block evaluated at the recorded values of sample k."""
    ctrl = next(s for s in loop.syslist if s.name == "controller")
    ref = next(s for s in loop.syslist if s.name == "reference")
    out = resp.outputs
    t = resp.time[k]
    u = np.concatenate([x_fb, [out["a_hat[0]"][k]],
                        [out[f"k_hat[{i}]"][k] for i in range(3)],
                        ref.output(t, [], []), np.zeros(6)])
    return dict(zip(ctrl.output_labels, ctrl.output(t, [], u)))


@pytest.mark.parametrize("delay", [False, True])
def test_hold_applies_the_controller_at_the_sampled_state(loop2, delay):
    Ts = 1e-3
    resp = simulate_sampled(loop2, 0.02, Ts=Ts, delay=delay, noise_std=1e-3, seed=3)
    out = resp.outputs
    x_fb = np.array([out["x_fb[0]"], out["x_fb[1]"]])
    # the state fed back is the noisy reading of the true state
    np.testing.assert_array_equal(x_fb, [out["meas[0]"], out["meas[1]"]])
    for k in (0, 5, 19):
        c = _controller_at(loop2, resp, k, x_fb[:, k])
        held = out["uc[0]"][k + 1] if delay else out["uc[0]"][k]
        assert held == pytest.approx(c["uc[0]"], rel=1e-12)
        # forward Euler of (12)-(13) over one period
        gamma, gamma_k = paper.PARAMETERS["Gamma"], paper.PARAMETERS["Gamma_k"]
        assert out["a_hat[0]"][k + 1] - out["a_hat[0]"][k] == pytest.approx(
            Ts * gamma * c["tau[0]"], rel=1e-9, abs=1e-15)
        assert out["k_hat[1]"][k + 1] - out["k_hat[1]"][k] == pytest.approx(
            -Ts * gamma_k * c["omega[1]"] * c["z[1]"], rel=1e-9, abs=1e-15)
    if delay:
        assert out["uc[0]"][0] == 0.0 and out["uc[1]"][0] == 0.0


def test_noise_is_seeded_gaussian_and_quantised(loop2):
    kw = dict(Ts=1e-3, noise_std={"x[0]": 1e-3, "x[1]": 1e-2})
    a = simulate_sampled(loop2, 0.1, seed=11, **kw)
    b = simulate_sampled(loop2, 0.1, seed=11, **kw)
    c = simulate_sampled(loop2, 0.02, seed=12, **kw)
    np.testing.assert_array_equal(a.outputs["meas[0]"], b.outputs["meas[0]"])
    assert not np.array_equal(a.outputs["meas[0]"][:21], c.outputs["meas[0]"])
    # the reading errors have the stated spread (101 samples: the sum of
    # squares / sigma^2 lies in the chi-square(101) 99.9 % band)
    for i, sigma in enumerate((1e-3, 1e-2)):
        err = a.outputs[f"meas[{i}]"] - a.outputs[f"x[{i}]"]
        ratio = np.sum(err ** 2) / sigma ** 2
        assert 60.6 < ratio < 154.4, ratio
    q = 1e-2
    d = simulate_sampled(loop2, 0.05, Ts=1e-3, quantization=q, seed=1)
    reading = d.outputs["meas[1]"]
    np.testing.assert_allclose(reading / q, np.round(reading / q), atol=1e-9)
    assert np.max(np.abs(reading - d.outputs["x[1]"])) <= q / 2 + 1e-12


def test_failure_instant_inside_a_period_is_a_segment_boundary():
    # a partial loss at 0.0105 s, between two samples: from then on the
    # plant sees rho * v. The recorded u at 0.011 s must already be 0.4 v.
    loop = paper.closed_loop_case(1, lag=LAG, failures=[PartialLoss(at=0.0105, rho=0.4),
                                                        None])
    resp = simulate_sampled(loop, 0.012, Ts=1e-3)
    out = resp.outputs
    k = 11
    assert out["u[0]"][k] == pytest.approx(0.4 * out["v[0]"][k], rel=1e-12)
    assert out["u[0]"][k - 1] == pytest.approx(out["v[0]"][k - 1], rel=1e-12)


def test_bad_settings_name_the_parameter(loop2):
    with pytest.raises(ValueError, match="'Ts' parameter of simulate_sampled must be "
                       "a finite float > 0"):
        simulate_sampled(loop2, 1.0, Ts=0.0)
    with pytest.raises(ValueError, match="'Ts' parameter of simulate_sampled"):
        simulate_sampled(loop2, 1.0, Ts=-1e-3)
    with pytest.raises(TypeError, match="'Ts' parameter of simulate_sampled"):
        simulate_sampled(loop2, 1.0, Ts="1ms")
    with pytest.raises(ValueError, match="'loop' parameter of simulate_sampled must "
                       "be a closed loop built with lag"):
        simulate_sampled(paper.closed_loop_case(2), 1.0, Ts=1e-3)
    with pytest.raises(TypeError, match="'loop' parameter of simulate_sampled"):
        simulate_sampled(actuated_plant(loop2), 1.0, Ts=1e-3)
    with pytest.raises(ValueError, match="'noise_std' parameter of simulate_sampled "
                       "must be a float, or a dict over the measured signals"):
        simulate_sampled(loop2, 1.0, Ts=1e-3, noise_std={"x[7]": 1.0})
    with pytest.raises(ValueError, match="'noise_std' parameter of simulate_sampled"):
        simulate_sampled(loop2, 1.0, Ts=1e-3, noise_std=-0.1)
    with pytest.raises(ValueError, match="'quantization' parameter"):
        simulate_sampled(loop2, 1.0, Ts=1e-3, quantization=[0.1, -0.1])
    est = ukf_estimator(paper.model(), Ts=2e-3, lag=LAG)
    with pytest.raises(ValueError, match="'estimator' parameter of simulate_sampled "
                       "must be a block with the same sample period"):
        simulate_sampled(loop2, 1.0, Ts=1e-3, estimator=est)
    with pytest.raises(TypeError, match="'estimator' parameter of simulate_sampled"):
        simulate_sampled(loop2, 1.0, Ts=1e-3, estimator=loop2)
    with pytest.raises(TypeError, match="'delay' parameter"):
        simulate_sampled(loop2, 1.0, Ts=1e-3, delay=1)


def test_resume_continues_exactly_with_other_failures():
    # a healthy prefix continued into Case 2's failure equals the one long
    # run of Case 2 with the same seed: the histories coincide before the
    # failure, and every internal state (noise stream included) is carried
    Ts, noise = 1e-3, {"x[0]": 1e-3, "x[1]": 1e-2}
    stuck = [Stuck(at=0.0305, value=45.0), None]
    full = simulate_sampled(paper.closed_loop_case(2, lag=LAG, failures=stuck), 0.05,
                            Ts=Ts, noise_std=noise, seed=4)
    head = simulate_sampled(paper.closed_loop_case(1, lag=LAG), 0.03, Ts=Ts,
                            noise_std=noise, seed=4)
    tail = simulate_sampled(paper.closed_loop_case(2, lag=LAG, failures=stuck), 0.05,
                            Ts=Ts, noise_std=noise, resume=head)
    assert tail.time[0] == pytest.approx(0.03) and tail.time[-1] == pytest.approx(0.05)
    for lab in ("y", "u[0]", "uc[1]", "meas[1]", "a_hat[0]", "k_hat[2]"):
        np.testing.assert_array_equal(head.outputs[lab], full.outputs[lab][:31])
        np.testing.assert_allclose(tail.outputs[lab], full.outputs[lab][30:],
                                   rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError, match="'resume' parameter of simulate_sampled must "
                       "be a run with the same Ts"):
        simulate_sampled(paper.closed_loop_case(1, lag=LAG), 0.05, Ts=2e-3,
                         noise_std=noise, resume=head)
    with pytest.raises(ValueError, match="'resume' parameter of simulate_sampled must "
                       "be given without seed"):
        simulate_sampled(paper.closed_loop_case(1, lag=LAG), 0.05, Ts=Ts,
                         noise_std=noise, resume=head, seed=4)
