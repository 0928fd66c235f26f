"""Processor in the loop: the exported C controller run by ``simulate_sampled``.

With ``computer=`` the compiled step (built by the host's compiler, called
through ctypes) replaces the Python computer; in double precision the two
trajectories of Cases 1-3 agree to 1e-9 (relative), and so they do with the
sensor noise, quantisation, delay and estimator options, and across a
resume. In single precision the tracking floors agree with double's to the
float's resolution, and the estimates' compensated sums follow double's
where a plain single-precision sum stalls.
"""

from __future__ import annotations

import numpy as np
import pytest
from _c_tools import need

from hysteresis_ftc.codegen import export_c
from hysteresis_ftc.failures import Stuck
from hysteresis_ftc.sensing import simulate_sampled, ukf_estimator
from hysteresis_ftc.systems import paper

LAG, TS = 1e-3, 1e-3
#: Each case over a horizon that crosses its failures (3 s, then 6 s in Case 3).
HORIZONS = {1: 1.0, 2: 3.5, 3: 6.5}
SIGNALS = ("y", "e", "x[1]", "u[0]", "u[1]", "uc[0]", "uc[1]", "a_hat[0]", "k_hat[0]",
           "k_hat[1]", "k_hat[2]", "z[0]", "z[1]")


@pytest.fixture(autouse=True)
def _compiler():
    need("cc")


def _relative(resp, ref, signals=SIGNALS):
    """``max |resp - ref| / max |ref|`` per signal."""
    return {s: float(np.max(np.abs(resp.outputs[s] - ref.outputs[s]))
                     / max(np.max(np.abs(ref.outputs[s])), 1e-300)) for s in signals}


@pytest.mark.slow
@pytest.mark.parametrize("case", [1, 2, 3])
def test_processor_in_the_loop_gives_the_python_computer_s_trajectory(case, tmp_path):
    loop = paper.closed_loop_case(case, lag=LAG)
    export = export_c(loop, tmp_path, Ts=TS)
    python = simulate_sampled(loop, HORIZONS[case], Ts=TS)
    pil = simulate_sampled(loop, HORIZONS[case], Ts=TS, computer=export)
    assert np.all(pil.outputs["status"] == 0)
    errors = _relative(pil, python)
    print(f"\nCase {case}: largest relative difference {max(errors.values()):.1e}")
    assert max(errors.values()) < 1e-9, errors
    assert pil.params["computer"][:2] == ("controller", "double")


def test_processor_in_the_loop_with_noise_quantisation_delay_and_an_estimator(tmp_path):
    loop = paper.closed_loop_case(2, lag=LAG, failures=[Stuck(at=0.05, value=45.0), None])
    est = ukf_estimator(paper.model(), Ts=2e-3, lag=LAG, measured=["y"], noise_std=1e-3,
                        a=paper.TRUTH["a"], b=paper.TRUTH["b"], x0=paper.PARAMETERS["x0"],
                        P0=np.diag([4e-6, 1.0]), Q=np.diag([1e-12, 1e-10]))
    export = export_c(loop, tmp_path, Ts=2e-3)
    options = dict(Ts=2e-3, noise_std=1e-3, quantization=1e-4, delay=True, seed=3,
                   estimator=est)
    python = simulate_sampled(loop, 0.12, **options)
    pil = simulate_sampled(loop, 0.12, computer=export, **options)
    errors = _relative(pil, python, SIGNALS + ("x_hat[1]", "meas[0]", "nis"))
    assert max(errors.values()) < 1e-9, errors
    np.testing.assert_array_equal(pil.outputs["uc[0]"][0], 0.0)  # the delay: zero first


def test_processor_in_the_loop_resumes_exactly(tmp_path):
    loop = paper.closed_loop_case(1, lag=LAG)
    for precision in ("double", "float"):
        export = export_c(loop, tmp_path / precision, Ts=TS, precision=precision)
        full = simulate_sampled(loop, 0.06, Ts=TS, computer=export)
        head = simulate_sampled(loop, 0.03, Ts=TS, computer=export)
        tail = simulate_sampled(loop, 0.06, Ts=TS, computer=export, resume=head)
        for s in ("y", "uc[0]", "a_hat[0]", "k_hat[0]", "z[1]"):
            np.testing.assert_allclose(tail.outputs[s], full.outputs[s][30:], rtol=1e-12,
                                       atol=1e-14)
        with pytest.raises(ValueError, match="'resume' parameter of simulate_sampled must "
                           "be a run with the same computer"):
            simulate_sampled(loop, 0.06, Ts=TS, resume=head)


def test_the_initial_estimates_of_the_run_are_the_computer_s(tmp_path):
    loop = paper.closed_loop_case(1, lag=LAG)
    export = export_c(loop, tmp_path, Ts=TS)
    initial = {"adaptation.a_hat": [1.8], "adaptation.k_hat": [0.5, 0.01, -0.01]}
    python = simulate_sampled(loop, 0.02, Ts=TS, initial=initial)
    pil = simulate_sampled(loop, 0.02, Ts=TS, initial=initial, computer=export)
    assert pil.outputs["a_hat[0]"][0] == 1.8
    assert max(_relative(pil, python).values()) < 1e-9


def test_a_computer_of_another_loop_or_period_is_refused(tmp_path):
    loop = paper.closed_loop_case(1, lag=LAG)
    other = export_c(paper.closed_loop_case(1, lag=LAG, c=[30.0, 30.0]), tmp_path / "c",
                     Ts=TS)
    slower = export_c(loop, tmp_path / "ts", Ts=2e-3)
    with pytest.raises(ValueError, match=r"The 'computer' parameter of simulate_sampled "
                       r"must be a controller exported from this loop"):
        simulate_sampled(loop, 0.01, Ts=TS, computer=other)
    with pytest.raises(ValueError, match=r"The 'computer' parameter of simulate_sampled "
                       r"must be a controller exported with Ts = 0.001"):
        simulate_sampled(loop, 0.01, Ts=TS, computer=slower)
    with pytest.raises(TypeError, match=r"The 'computer' parameter of simulate_sampled "
                       r"must be None or the result of hysteresis_ftc.codegen.export_c"):
        simulate_sampled(loop, 0.01, Ts=TS, computer="controller.c")


# -- single precision ---------------------------------------------------------------

@pytest.mark.slow
def test_single_precision_tracking_floor_and_estimates_are_double_s(tmp_path):
    # Case 1 over 2 s (the floor after the transient): the float controller's
    # floor is the double one's to 1e-5, and its estimates moved as double's
    # did, to 1e-5 of the change
    loop = paper.closed_loop_case(1, lag=LAG)
    runs = {p: simulate_sampled(loop, 2.0, Ts=TS, computer=export_c(
        loop, tmp_path / p, Ts=TS, precision=p)) for p in ("double", "float")}
    late = runs["double"].time >= 0.5
    floors = {p: np.max(np.abs(r.outputs["e"][late])) for p, r in runs.items()}
    assert floors["float"] == pytest.approx(floors["double"], rel=1e-5), floors
    for s in ("a_hat[0]", "k_hat[0]", "k_hat[1]", "k_hat[2]"):
        change = {p: r.outputs[s][-1] - r.outputs[s][0] for p, r in runs.items()}
        assert change["float"] == pytest.approx(change["double"], rel=1e-5), (s, change)


def test_a_plain_single_precision_sum_stalls_where_the_compensated_one_follows(tmp_path):
    # At Ts = 10 us the increments of k_hat[0] are a few hundredths of a float's
    # ulp: a plain float sum of them does not move; the compensated sum of the
    # generated code moves as the double one does
    loop = paper.closed_loop_case(1, lag=LAG)
    export = export_c(loop, tmp_path / "double", Ts=1e-5)
    runs = {"double": export.load(),
            "compensated": export_c(loop, tmp_path / "comp", Ts=1e-5,
                                    precision="float").load(),
            "plain": export_c(loop, tmp_path / "plain", Ts=1e-5, precision="float",
                              compensated=False).load()}
    for step in runs.values():
        step.set_estimates([1.5], [0.4, 0.0, 0.0])
    start = {name: step.estimates()[1][0] for name, step in runs.items()}
    for k in range(20000):
        # near the reference: z1 = z2 = 1e-3 at a_hat = 1.5, c1 = 60 (5)-(6)
        t = k * 1e-5
        x1 = np.sin(3 * t) + 1e-3
        x = [x1, 3 * np.cos(3 * t) - 60 * 1e-3 - (1 + x1**2) * 1.5 + 1e-3]
        for step in runs.values():
            assert step.step(t, x)[0] == 0
    change = {name: step.estimates()[1][0] - start[name] for name, step in runs.items()}
    ulp = float(np.spacing(np.float32(0.4)))
    per_period = abs(change["double"]) / 20000
    assert per_period < 0.1 * ulp, (per_period, ulp)     # far below half an ulp
    assert change["plain"] == 0.0                          # stalled
    # the compensated estimate is the float nearest to the double one, and
    # with what the compensation holds back it is the double sum
    assert abs(change["compensated"] - change["double"]) <= 0.5 * ulp, change
    held_back = runs["compensated"].state.k_hat_c[0]
    assert change["compensated"] - held_back == pytest.approx(change["double"], rel=1e-4)
