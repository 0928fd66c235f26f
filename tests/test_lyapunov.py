"""The derivative of the Lyapunov function (19) along the closed loop.

For the tuning-function design the identity

    V' = - sum_i c_i z_i^2 - g z_rho^2 (1 + delta^2 + sum_j beta_j^2)
         + z_rho (d(t) + eta(x, t) + sum_j b_j beta_j rho_j mu_j2 zeta_j)

holds exactly at every state of the closed loop (plant (1), Bouc-Wen
actuators (2), failures (3), controller (5)-(11), update laws (12)-(13)),
for the Lyapunov function (19) corrected as in Theory, item 7:

    V = 1/2 sum z_i^2 + 1/2 a~^T Gamma^-1 a~ + S/2 k~^T Gamma_k^-1 k~,
    S = sum over non-stuck j of |b_j| rho_j mu_j1,
    a~ = a - a_hat, k~ = k_hat - k,
    k_1 = 1/S, k_2j = -b_j u_kj / S (stuck j), 0 otherwise   ((15) corrected).

V is evaluated from the loop's ``z[i]``, ``a_hat[i]``, ``k_hat[i]``
outputs; V' by a central difference along the loop's vector field, in
(t, X) jointly; the right-hand side from numpy expressions written here
(``tests/_plants.py``). Any wrong sign or missing term of the design
(including the rho >= 3 term of Theory, item 6) breaks the identity by
an O(1) relative amount.
"""

import _plants
import numpy as np
import pytest
import sympy as sp

from hysteresis_ftc import gains
from hysteresis_ftc.failures import PartialLoss, Stuck
from hysteresis_ftc.systems import closed_loop

# Central difference of V along the flow, with the step h chosen so that
# the largest displacement |h f| of a state V depends on is H. Its error is
# the truncation, O(H^2) relative to the terms (below 1e-8 here; RTOL
# allows 1e-6), plus the rounding of the two V values, about eps |V| / h
# (allowed ROUNDING times over). At random states the loop's rates reach
# 1e7, so the rounding part matters; the observed total stays below 6e-7
# of the sum of the absolute terms, while a missing or mis-signed term of
# the design is an O(1) relative error.
H = 1e-4
RTOL = 1e-6
ROUNDING = 8.0

#: Failure regimes as (rho_j, u_kj) per actuator, all failing at t = 0, so
#: that every sampled t > 0 lies in the post-failure interval.
REGIMES = {
    "healthy": {2: [(1.0, 0.0), (1.0, 0.0)],
                3: [(1.0, 0.0), (1.0, 0.0), (1.0, 0.0)]},
    "partial": {2: [(0.6, 0.0), (0.35, 0.0)],
                3: [(0.6, 0.0), (0.35, 0.0), (0.8, 0.0)]},
    # m - 1 stuck (Assumption 2): one stuck at a value, one floating for m = 3.
    "stuck": {2: [(0.6, 0.0), (0.0, 1.7)],
              3: [(0.0, 0.0), (0.5, 0.0), (0.0, -1.7)]},
}

#: High-gain functions and their numpy twins (one per seed).
GAINS = [
    (gains.bounded(), lambda t: np.exp(2.5 * np.arctan(t))),
    (gains.polynomial(2.0), lambda t: (1.0 + t) ** 2),
    (gains.constant(7.0), lambda t: 7.0),
]


def yr_np(t):
    return np.sin(2 * t) + 0.5 * np.cos(t)


def _failure(rho, uk):
    if rho == 1.0:
        return None
    if rho == 0.0:
        return Stuck(at=0.0, value=uk)
    return PartialLoss(at=0.0, rho=rho)


def _spd(rng, n):
    A = rng.normal(size=(n, n))
    return A @ A.T / n + 0.5 * np.eye(n)


def _check_identity(plant_name, regime, seed, n_states=4, errors=False, gamma=1.0):
    p = _plants.get(plant_name)
    rng = np.random.default_rng(seed)
    m, rho, q = p.m, p.rho, p.q
    gain, g_np = GAINS[seed % len(GAINS)]
    c = rng.uniform(0.5, 3.0, rho)
    Gamma, Gamma_k = gamma * _spd(rng, q), _spd(rng, m + 1)
    acts = [dict(mu1=rng.uniform(0.5, 1.5), mu2=rng.uniform(0.2, 1.2),
                 chi1=1.0, chi2=rng.uniform(-0.5, 0.5), L=rng.uniform(1.0, 2.0))
            for _ in range(m)]
    rho_j = np.array([r for r, _ in REGIMES[regime][m]])
    u_k = np.array([u for _, u in REGIMES[regime][m]])
    loop = closed_loop(
        p.model, **p.truth(), reference=sp.sin(2 * _plants.t) + sp.cos(_plants.t) / 2,
        c=c, gain=gain, Gamma=Gamma, Gamma_k=Gamma_k, actuators=acts,
        failures=[_failure(r, u) for r, u in REGIMES[regime][m]])

    out, states = loop.output_labels, loop.state_labels
    iz = [out.index(f"z[{i}]") for i in range(rho)]
    ia = [out.index(f"a_hat[{i}]") for i in range(q)]
    ik = [out.index(f"k_hat[{i}]") for i in range(m + 1)]
    ix = [states.index(f"plant_x[{i}]") for i in range(rho)]
    izeta = [states.index(f"actuator{j + 1}_zeta") for j in range(m)]

    a, b = np.array(p.a), np.array(p.b)
    mu1 = np.array([d["mu1"] for d in acts])
    mu2 = np.array([d["mu2"] for d in acts])
    S = np.sum(np.abs(b) * rho_j * mu1)  # rho_j = 0 for the stuck ones
    k_star = np.r_[1.0 / S, -b * u_k / S]  # (15), Theory, item 7
    Gi, Gki = np.linalg.inv(Gamma), np.linalg.inv(Gamma_k)

    def V(t, X):
        y = loop.output(t, X, [])
        z, a_err, k_err = y[iz], a - y[ia], y[ik] - k_star
        return 0.5 * z @ z + 0.5 * a_err @ Gi @ a_err + 0.5 * S * k_err @ Gki @ k_err

    numeric, formula, scale, rounding = [], [], [], []
    draws = 0
    while len(numeric) < n_states:
        draws += 1
        assert draws <= 50 * n_states, "too few well-conditioned states drawn"
        X = 0.7 * rng.normal(size=loop.nstates)
        X[izeta] = rng.uniform(-1.0, 1.0, m)
        t = rng.uniform(0.2, 3.0)
        if errors:
            # Draw the error coordinates z rather than x: z_i is x_i minus a
            # function of x_1 .. x_(i-1), so x_i follows in one correction
            # each. At random x the nested terms of a high-rho design reach
            # 1e20, and V' cannot be resolved by differences there.
            z_target = 0.5 * rng.normal(size=rho)
            for i in range(rho):
                X[ix[i]] += z_target[i] - loop.output(t, X, [])[iz[i]]
        f = loop.dynamics(t, X, [])
        if errors:
            # V' = sum z_i z_i' - a~ Gamma^-1 a_hat' + S k~ Gamma_k^-1 k_hat':
            # where the two estimate terms are many orders above the
            # identity's own terms, they cancel against sum z_i z_i' below
            # what double precision resolves; such states are drawn again.
            y = loop.output(t, X, [])
            a_err, k_err = a - y[ia], y[ik] - k_star
            fa, fk = f[[states.index(f"adaptation_a_hat[{i}]") for i in range(q)]], \
                f[[states.index(f"adaptation_k_hat[{i}]") for i in range(m + 1)]]
            cancel = abs(a_err @ Gi @ fa) + abs(S * k_err @ Gki @ fk)
            if cancel > 1e3 * (1.0 + abs(y[iz]) @ abs(y[iz])):
                continue
        # V does not depend on zeta, whose rate (carrying uc_dot) is huge at
        # random states: scale the step by the rates V sees.
        h = H / (1.0 + np.max(np.abs(np.delete(f, izeta))))
        numeric.append((V(t + h, X + h * f) - V(t - h, X - h * f)) / (2 * h))
        rounding.append(np.finfo(float).eps * abs(V(t, X)) / h)
        if errors:
            # At high rho, V's own terms are computed from much larger ones
            # (z_i = x_i - y_r^(i-1) - alpha_(i-1)), so its rounding is above
            # eps |V|: estimate the quotient's error from a second step 2 h,
            # whose rounding is independent and whose truncation is 4x.
            twice = (V(t + 2 * h, X + 2 * h * f) - V(t - 2 * h, X - 2 * h * f)) / (4 * h)
            rounding[-1] += 4 * abs(twice - numeric[-1]) / ROUNDING

        x, zeta = X[ix], X[izeta]
        z = loop.output(t, X, [])[iz]
        assert z[0] == pytest.approx(x[0] - yr_np(t), rel=1e-12, abs=1e-12)
        beta = p.beta_np(x)
        g = g_np(t)
        terms = np.array([
            *(-c * z**2),
            -g * z[-1]**2,
            -g * p.delta_np(x, t)**2 * z[-1]**2,
            -g * (beta @ beta) * z[-1]**2,
            z[-1] * p.d_np(t),
            z[-1] * p.eta_np(x, t),
            z[-1] * np.sum(b * beta * rho_j * mu2 * zeta),
        ])
        formula.append(terms.sum())
        scale.append(np.abs(terms).sum())
    numeric, formula, scale, rounding = map(np.array, (numeric, formula, scale, rounding))
    rel = np.abs(numeric - formula) / scale
    tol = RTOL * scale + ROUNDING * rounding
    assert np.all(np.abs(numeric - formula) <= tol), (
        f"V' along the loop differs from the design's identity: relative "
        f"errors {rel}, numeric {numeric}, formula {formula}")


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("regime", list(REGIMES))
@pytest.mark.parametrize("plant_name", ["rho1_zero_dynamics", "rho2_three_inputs",
                                        "rho3_zero_dynamics"])
def test_lyapunov_derivative_matches_design(plant_name, regime, seed):
    _check_identity(plant_name, regime, seed)


@pytest.mark.parametrize("regime", ["healthy", "stuck"])
@pytest.mark.parametrize("plant_name", ["rho4_chain", "rho5_chain",
                                        "rho6_zero_dynamics"])
def test_lyapunov_derivative_matches_design_high_rho(plant_name, regime):
    # rho = 4 .. 6: two to four terms in the sum of Theory, item 6, and the
    # partial derivatives of alpha_(i-1) nested up to five deep.
    _check_identity(plant_name, regime, seed=3, n_states=6, errors=True, gamma=0.1)
