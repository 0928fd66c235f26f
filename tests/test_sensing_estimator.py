"""The UKF estimator: its process model, a linear exact reference, consistency."""

import _plants
import control as ct
import numpy as np
import pytest
import scipy.linalg
import sympy as sp
from filterpy.kalman import KalmanFilter
from scipy.stats import chi2

from hysteresis_ftc import StrictFeedbackModel, blocks
from hysteresis_ftc.declare._record import block_info
from hysteresis_ftc.sensing import actuated_plant, simulate_sampled, ukf_estimator
from hysteresis_ftc.sensing._discrete import DiscreteModel
from hysteresis_ftc.sensing._prediction import InputMap
from hysteresis_ftc.systems import paper


def _actuator_reference(tau, act, A0, uc, offsets):
    """Lag and Bouc-Wen blocks wired and integrated tightly: the exact path."""
    lag = blocks.actuator_lag(name="lag", tau=tau)
    bw = blocks.bouc_wen_actuator(name="bw", **act)
    sys = ct.interconnect([lag, bw], connections=[["bw.uc", "lag.w"],
                                                  ["bw.uc_dot", "lag.w_dot"]],
                          inplist=["lag.uc"], inputs=["uc"], outlist=["bw.v"],
                          outputs=["v"])
    T = np.asarray(offsets)
    resp = ct.input_output_response(sys, T, np.full(T.size, uc), A0,
                                    solve_ivp_method="DOP853",
                                    solve_ivp_kwargs=dict(rtol=1e-12, atol=1e-14))
    return np.asarray(resp.outputs).reshape(-1), np.asarray(resp.states)[:, -1]


@pytest.mark.parametrize("act, A0, uc", [
    (dict(mu1=1.0, mu2=1.0, chi1=1.0, chi2=0.0, L=1.0), (0.0, 0.0), 10.0),
    (dict(mu1=0.7, mu2=1.3, chi1=1.2, chi2=0.5, L=1.0), (2.0, -0.6), 5.0),  # crosses 0
    (dict(mu1=0.7, mu2=1.3, chi1=1.2, chi2=-0.4, L=1.0), (1.0, 0.3), -4.0),
    (dict(mu1=1.0, mu2=0.5, chi1=0.8, chi2=0.3, L=2.0), (0.0, 0.2), 3.0),  # marched
])
def test_actuator_path_is_the_block_solution(act, A0, uc):
    tau = 1e-3
    dm = DiscreteModel("test", paper.model(), Ts=2e-3, lag=tau, actuators=[act, act])
    offsets = np.linspace(0.0, 2e-3, 9)
    v, A_end = dm.actuator_path(np.array([A0[0], A0[0], A0[1], A0[1]]),
                                np.array([uc, uc]), offsets)
    v_ref, x_end = _actuator_reference(tau, act, list(A0), uc, offsets)
    tol = 1e-8 if act["L"] == 1.0 else 1e-6
    np.testing.assert_allclose(v[0], v_ref, rtol=0, atol=tol * max(1, abs(uc)))
    np.testing.assert_allclose(A_end[[0, 2]], x_end, rtol=0, atol=tol * max(1, abs(uc)))


@pytest.mark.parametrize("path", ["numpy", "compiled"])
def test_one_period_prediction_converges_to_the_plant_blocks_at_fourth_order(path):
    # the estimator's model against the package's plant, lag and actuator
    # blocks integrated tightly (truth without eta: the model is exact), with
    # the plant's steps in numpy or in the compiled loop (an InputMap and
    # numba). The actuator path is exact; the plant's Runge-Kutta steps
    # converge at fourth order in the substep.
    if path == "compiled":
        pytest.importorskip("numba")
    Ts = 2e-3
    loop = paper.closed_loop_case(1, lag=1e-3, eta=None)
    process = actuated_plant(loop)
    x0 = np.array([0.4, -1.2, 3.0, 0.2, 1.0, -0.5])  # x, (w1, zeta1), (w2, zeta2)
    uc = np.array([6.0, -2.0])
    resp = ct.input_output_response(process, [0.0, Ts], np.column_stack([uc, uc]), x0,
                                    solve_ivp_method="DOP853",
                                    solve_ivp_kwargs=dict(rtol=1e-12, atol=1e-14))
    ref = np.asarray(resp.states)[:, -1]
    errors = []
    for substeps in (4, 8, 16):
        dm = DiscreteModel("test", paper.model(), Ts=Ts, a=[2.0], b=[1.0, 1.0],
                           lag=1e-3, substeps=substeps)
        healthy = (InputMap.healthy(1, 2) if path == "compiled" else
                   (lambda v, X: np.broadcast_to(v, (X.shape[0], 2))))
        X, A = dm.predict(x0[None, :2], x0[[2, 4, 3, 5]], uc, healthy)
        assert bool(dm._rk4) == (path == "compiled")
        np.testing.assert_allclose(A, ref[[2, 4, 3, 5]], rtol=0, atol=1e-11)
        errors.append(np.max(np.abs(X[0] - ref[:2])))
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(order > 3.5), (errors, order)
    assert errors[-1] < 1e-8


@pytest.mark.parametrize("plant", ["paper", "rho3_zero_dynamics"])
def test_the_compiled_prediction_takes_the_numpy_prediction_s_steps(plant):
    # many sigma points with parameter columns, each input healthy, partial
    # (r v) or stuck (a value): the compiled loop, its rate printed from the
    # model's expressions, against the numpy steps of the lambdified rate
    pytest.importorskip("numba")
    model = paper.model() if plant == "paper" else _plants.get(plant).model
    n, m = model.n, model.m
    rng = np.random.default_rng(2)
    X = np.hstack([rng.normal(0.0, 0.5, (40, n)), rng.uniform(-3, 3, (40, 2 * m))])
    A = np.concatenate([rng.normal(0.0, 1.0, m), rng.normal(0.0, 0.3, m)])
    uc = rng.normal(0.0, 5.0, m)
    mode = rng.integers(0, 3, (40, m))
    inputs = InputMap(mode, np.where(mode == 2, X[:, n:n + m],
                                     np.where(mode == 1, np.abs(X[:, n + m:]), 1.0)))
    out = {}
    for compiled in (True, False):
        dm = DiscreteModel("test", model, Ts=3e-3, lag=1e-3, a=[0.7] * model.q,
                           b=np.array(model.b_sign, dtype=float))
        dm.compiled = compiled
        out[compiled] = dm.predict(X, A, uc, inputs, t=0.25)
        assert bool(dm._rk4) == compiled
    (X1, A1), (X0, A0) = out[True], out[False]
    assert dm.substeps == 2 and np.ptp(X1[:, :n] - X[:, :n]) > 1e-3
    np.testing.assert_array_equal(X1[:, n:], X[:, n:])  # the parameters stay
    np.testing.assert_allclose(X1, X0, rtol=1e-13, atol=1e-14)
    np.testing.assert_array_equal(A1, A0)


def test_on_a_linear_plant_the_ukf_is_the_kalman_filter():
    # x1' = x2 + a x1, x2' = a x2 + b u (phi = [x1, x2], beta = 1), no input:
    # the unscented transform is exact for linear maps, so the UKF must
    # reproduce filterpy's linear KalmanFilter with F = expm(A Ts).
    x1, x2 = sp.symbols("x1 x2")
    model = StrictFeedbackModel(x=[x1, x2], phi=[x1, x2], beta=[sp.Integer(1)],
                                b_sign=[1], name="linear")
    a, Ts = -0.7, 0.01
    Q = np.array([[1e-6, 2e-7], [2e-7, 4e-6]])
    R = np.array([[2.5e-3]])
    x0, P0 = np.array([1.0, -0.5]), np.diag([0.3, 0.2])
    est = ukf_estimator(model, Ts=Ts, lag=0.01, measured=["y"], a=[a], x0=x0, P0=P0,
                        Q=Q, R=R, substeps=2)
    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.F = scipy.linalg.expm(np.array([[a, 1.0], [0.0, a]]) * Ts)
    kf.H = np.array([[1.0, 0.0]])
    kf.Q, kf.R, kf.x, kf.P = Q, R, x0.copy(), P0.copy()
    state = block_info(est).x0
    labels = est.output_labels
    rng = np.random.default_rng(5)
    for _ in range(60):
        z = rng.normal(0.5, 0.05)
        out = dict(zip(labels, est.output(0.0, state, [z, 0.0])))
        kf.update(np.array([z]))
        np.testing.assert_allclose([out["x_hat[0]"], out["x_hat[1]"]], kf.x,
                                   rtol=0, atol=1e-10)
        np.testing.assert_allclose([[out["cov[0]"], out["cov[1]"]],
                                    [out["cov[2]"], out["cov[3]"]]], kf.P,
                                   rtol=1e-9, atol=1e-14)
        innovation = kf.y[0]
        S = kf.S[0, 0]
        assert out["nis"] == pytest.approx(innovation ** 2 / S, rel=1e-8)
        state = est.dynamics(0.0, state, [z, 0.0])
        kf.predict()


def test_defaults_derive_from_the_noise_levels():
    est = ukf_estimator(paper.model(), Ts=1e-3, lag=1e-3, measured=["y", "x[1]"],
                        noise_std=[1e-3, 2e-2], quantization=[0.0, 1e-2])
    p = block_info(est).params
    np.testing.assert_allclose(np.diag(p["R"]), [1e-6, 4e-4 + 1e-4 / 12])
    assert np.all(np.linalg.eigvalsh(p["Q"]) > 0)
    assert est.dt == 1e-3
    assert est.input_labels == ["meas[0]", "meas[1]", "uc[0]", "uc[1]"]


@pytest.mark.slow
def test_nees_is_consistent_over_seeded_runs():
    # the truth is the declared plant (no eta), the initial state is drawn
    # from the filter's prior, the sensor noise is the filter's R: the
    # average NEES over N runs is chi-square(2N)/N at every sample.
    N, Ts, noise, horizon = 10, 1e-3, 1e-3, 0.25
    loop = paper.closed_loop_case(1, lag=1e-3, eta=None)
    x0, P0 = np.array([0.3, 0.0]), np.diag([1e-4, 1e-2])
    nees = []
    for seed in range(N):
        x_true = np.random.default_rng(100 + seed).multivariate_normal(x0, P0)
        est = ukf_estimator(paper.model(), Ts=Ts, lag=1e-3, measured=["y"],
                            noise_std=noise, a=[2.0], b=[1.0, 1.0], x0=x0, P0=P0,
                            Q=np.diag([1e-14, 1e-14]))
        resp = simulate_sampled(loop, horizon, Ts=Ts, estimator=est, noise_std=noise,
                                seed=100 + seed, initial={"plant.x": x_true})
        nees.append(resp.outputs["nees"])
    anees = np.mean(nees, axis=0)
    lo, hi = chi2.ppf(0.025, 2 * N) / N, chi2.ppf(0.975, 2 * N) / N
    inside = np.mean((anees > lo) & (anees < hi))
    # 95 % bands; the samples of one run are strongly correlated in time
    # (the error of x2 decays slowly), so ask for 85 % of the instants
    # inside and for the time average to be within the band of one instant
    # (seeds 100-109: 97 % inside, mean 1.85; 200-209: 100 %, 2.16)
    assert inside > 0.85, inside
    assert lo < np.mean(anees) < hi


def test_bad_settings_name_the_parameter():
    model = paper.model()
    with pytest.raises(ValueError, match="'Ts' parameter of ukf_estimator must be a "
                       "finite float > 0"):
        ukf_estimator(model, Ts=0.0, lag=1e-3)
    with pytest.raises(ValueError, match="'Ts' parameter of ukf_estimator"):
        ukf_estimator(model, Ts=-1e-3, lag=1e-3)
    with pytest.raises(ValueError, match=r"'measured' parameter of ukf_estimator must "
                       r"be names of signals the plant has, among \['y', 'x\[0\]', "
                       r"'x\[1\]'\] \(unknown: 'x\[5\]'\)"):
        ukf_estimator(model, Ts=1e-3, lag=1e-3, measured=["x[5]"])
    with pytest.raises(ValueError, match="'measured' parameter of ukf_estimator must "
                       "be distinct signals"):
        ukf_estimator(model, Ts=1e-3, lag=1e-3, measured=["y", "x[0]"])
    with pytest.raises(ValueError, match="'Q' parameter of ukf_estimator must be a "
                       "symmetric positive definite 2x2 covariance.*not positive "
                       "definite: smallest eigenvalue -1"):
        ukf_estimator(model, Ts=1e-3, lag=1e-3, Q=np.diag([1.0, -1.0]))
    with pytest.raises(ValueError, match="'R' parameter of ukf_estimator.*not "
                       "symmetric"):
        ukf_estimator(model, Ts=1e-3, lag=1e-3, measured=["x[0]", "x[1]"],
                      R=[[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(ValueError, match=r"'R' parameter of ukf_estimator.*got shape "
                       r"\(2, 2\)"):
        ukf_estimator(model, Ts=1e-3, lag=1e-3, R=np.eye(2))
    with pytest.raises(ValueError, match="'P0' parameter of ukf_estimator.*not "
                       "positive definite"):
        ukf_estimator(model, Ts=1e-3, lag=1e-3, P0=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="'noise_std' parameter of ukf_estimator"):
        ukf_estimator(model, Ts=1e-3, lag=1e-3, noise_std=-1.0)
    with pytest.raises(ValueError, match="'lag' parameter of ukf_estimator"):
        ukf_estimator(model, Ts=1e-3, lag=0.0)
    with pytest.raises(TypeError, match="'model' parameter of ukf_estimator"):
        ukf_estimator("paper", Ts=1e-3, lag=1e-3)
