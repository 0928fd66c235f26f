"""The multiple-model failure detector: its bank, its decisions, its Monte Carlo."""

import math

import numpy as np
import pytest

from hysteresis_ftc.declare._record import block_info
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.sensing import detection_report, failure_detector, simulate_sampled
from hysteresis_ftc.studies import sampled_data
from hysteresis_ftc.systems import paper

LAG = 1e-3


def _detector(Ts=2e-3, noise=1e-3, **kw):
    return failure_detector(paper.model(), Ts=Ts, lag=LAG, measured=["y"],
                            noise_std=noise, a=paper.TRUTH["a"], b=paper.TRUTH["b"],
                            x0=paper.PARAMETERS["x0"],
                            P0=np.diag([4 * noise ** 2, 1.0]), **kw)


def test_signals_and_initial_probabilities():
    det = _detector()
    labels = det.output_labels
    for name in ("x_hat[0]", "x_hat[1]", "p_base", "p_stuck[0]", "p_stuck[1]",
                 "p_partial[0]", "p_partial[1]", "status[0]", "stuck_value[1]",
                 "effectiveness[0]", "detected_at[1]"):
        assert name in labels
    assert det.input_labels == ["meas[0]", "uc[0]", "uc[1]"]
    out = dict(zip(labels, det.output(0.0, block_info(det).x0, [0.3, 0.0, 0.0])))
    total = out["p_base"] + sum(out[f"p_{k}[{j}]"] for k in ("stuck", "partial")
                                for j in range(2))
    assert total == pytest.approx(1.0, abs=1e-12)
    assert out["p_base"] > 0.999
    assert math.isnan(out["detected_at[0]"]) and out["status[0]"] == 0.0
    assert block_info(det).params["hypotheses"] == [
        "base", "stuck[0]", "stuck[1]", "partial[0]", "partial[1]"]


def test_a_stuck_actuator_is_found_and_assumption_2_prunes_the_bank():
    # u1 stuck at 45 from 0.1 s, the controller fed the sampled state, the
    # detector watching y only
    failures = [Stuck(at=0.1, value=45.0), None]
    loop = paper.closed_loop_case(2, lag=LAG, failures=failures)
    resp = simulate_sampled(loop, 0.4, Ts=2e-3, noise_std=1e-3, seed=0,
                            monitor=_detector())
    rep = detection_report(resp, failures)
    first, second = rep["actuators"]
    assert first["outcome"] == "detected" and 0.0 < first["delay"] < 0.2
    assert second["outcome"] == "quiet"
    out = resp.outputs
    assert out["stuck_value[0]"][-1] == pytest.approx(45.0, abs=0.5)
    # confirmed: permanent, probability one; with m - 1 = 1 actuator stuck the
    # other may no longer be stuck (Assumption 2), only partially lost
    after = resp.time >= first["detected_at"]
    assert np.all(out["status[0]"][after] == 1.0) and np.all(out["p_stuck[0]"][after] == 1)
    assert np.all(out["p_stuck[1]"][after] == 0.0)
    assert np.all(np.isnan(out["stuck_value[1]"][after]))
    assert np.all(np.isfinite(out["effectiveness[1]"][after]))


def test_report_scores_outcomes():
    class Fake:
        def __init__(self, status, detected, t_end=4.0):
            self.time = np.array([0.0, t_end])
            self.outputs = {}
            for j, (s, d) in enumerate(zip(status, detected)):
                self.outputs[f"status[{j}]"] = np.array([0.0, s])
                self.outputs[f"detected_at[{j}]"] = np.array([np.nan, d])

    failures = [Stuck(at=3.0, value=45.0), None]
    rep = detection_report(Fake([1, 0], [3.1, np.nan]), failures)
    assert [a["outcome"] for a in rep["actuators"]] == ["detected", "quiet"]
    assert rep["actuators"][0]["delay"] == pytest.approx(0.1)
    assert rep["monitored_healthy_s"] == pytest.approx(3.0 + 4.0)
    rep = detection_report(Fake([1, 2], [2.5, 1.0]), failures)
    assert [a["outcome"] for a in rep["actuators"]] == ["false alarm", "false alarm"]
    assert rep["n_false_alarms"] == 2 and rep["n_detected"] == 0
    rep = detection_report(Fake([2, 0], [3.2, np.nan]), failures)
    assert rep["actuators"][0]["outcome"] == "wrong kind"
    rep = detection_report(Fake([0, 0], [np.nan, np.nan]),
                           [PartialLoss(at=6.0, rho=0.4), None])
    assert rep["actuators"][0]["outcome"] == "quiet"  # not failed within 4 s


@pytest.mark.slow
def test_monte_carlo_finds_every_failure_of_the_paper_cases_and_no_false_alarm():
    # the paper's Cases 1-3, three seeds at sensor noise 1e-3 on y, Ts = 4 ms;
    # the detector's estimate feeds the controller. The cases share their
    # history until 2.9 s (simulated once per seed and resumed).
    result = sampled_data.run_detection(cases=(1, 2, 3), seeds=(0, 1, 2),
                                        noise_levels=(1e-3,), Ts=4e-3,
                                        horizon={1: 2.9, 2: 3.3, 3: 6.3})
    table, summary = result.table, result.summary.set_index("case")
    assert (table["status"] == "ok").all(), table["message"].unique()
    assert summary.loc[1, "false_alarms"] == 0
    failed = table[table["truth"] != "healthy"]
    assert len(failed) == 3 * 3  # u1 in Case 2; u2 and u1 in Case 3
    assert (failed["outcome"] == "detected").all(), failed
    assert (failed["delay"] < 0.3).all()
    assert (table.loc[table["truth"] == "healthy", "outcome"] == "quiet").all()
    assert summary["false_alarms"].sum() == 0


def test_bad_settings_name_the_parameter():
    model = paper.model()
    with pytest.raises(ValueError, match="'Ts' parameter of failure_detector must be "
                       "a finite float > 0"):
        failure_detector(model, Ts=0.0, lag=LAG)
    with pytest.raises(ValueError, match="'measured' parameter of failure_detector "
                       "must be names of signals the plant has"):
        failure_detector(model, Ts=1e-3, lag=LAG, measured=["theta"])
    with pytest.raises(ValueError, match="'R' parameter of failure_detector.*not "
                       "positive definite"):
        failure_detector(model, Ts=1e-3, lag=LAG, R=[[-1e-6]])
    with pytest.raises(ValueError, match="'Q' parameter of failure_detector.*not "
                       "symmetric"):
        failure_detector(model, Ts=1e-3, lag=LAG, Q=[[1.0, 1.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match="'threshold' parameter of failure_detector"):
        failure_detector(model, Ts=1e-3, lag=LAG, threshold=0.3)
    with pytest.raises(ValueError, match="'effectiveness' parameter of "
                       "failure_detector"):
        failure_detector(model, Ts=1e-3, lag=LAG, effectiveness=(1.5, 0.1))
    with pytest.raises(ValueError, match="'switch_probability' parameter"):
        failure_detector(model, Ts=1e-3, lag=LAG, switch_probability=0.0)
    with pytest.raises(ValueError, match="'max_effectiveness' parameter"):
        failure_detector(model, Ts=1e-3, lag=LAG, max_effectiveness=1.0)
