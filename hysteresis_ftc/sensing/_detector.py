"""Multiple-model failure detector: filterpy's IMM over failure hypotheses."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np

from ..declare import attach, check_real, check_vector, fail
from ._estimator import filter_setup
from ._prediction import InputMap
from ._ukf import BatchUKF, IMMEstimator, sigma_points, unscented_transform

__all__ = ["failure_detector", "IMMDetector", "detection_report", "HEALTHY", "STUCK",
           "PARTIAL"]

_CALLER = "failure_detector"

#: Codes of the ``status[j]`` outputs.
HEALTHY, STUCK, PARTIAL = 0, 1, 2


def failure_detector(model: Any, *, Ts: float, lag: float, measured: Any = ("y",),
                     noise_std: Any = 0.0, quantization: Any = 0.0, a: Any = None,
                     b: Any = None, actuators: Any = None, x0: Any = None, P0: Any = None,
                     Q: Any = None, R: Any = None, process_std: Any = None,
                     stuck_std: float = 50.0,
                     effectiveness: tuple[float, float] = (0.5, 0.3),
                     max_effectiveness: float = 0.9, drift: float = 0.01,
                     switch_probability: float = 1e-5, return_probability: float = 1e-5,
                     threshold: float = 0.95, dwell: float = 0.02, alpha: float = 1.0,
                     beta: float = 2.0, kappa: float = 0.0, substeps: int | None = None,
                     name: str = "detector") -> ct.NonlinearIOSystem:
    """Interacting-multiple-model detector of actuator failures (3).

    A discrete-time block (period ``Ts``) built on
    :class:`filterpy.kalman.IMMEstimator` over unscented Kalman filters,
    one per hypothesis about the actuators:

    * ``base``: no failure beyond those already confirmed;
    * ``stuck[j]``: actuator ``j`` is stuck at an unknown value ``s_j``
      (``u_j = s_j``, total loss of effectiveness);
    * ``partial[j]``: actuator ``j`` delivers ``u_j = r_j v_j`` with an
      unknown effectiveness ``0 <= r_j <= max_effectiveness``.

    Every filter estimates ``[x, xi, s_1..s_m, r_1..r_m]`` with the
    declared plant driven through a model of the lags and actuators (any
    actuator blocks, Bouc-Wen by default, as :func:`ukf_estimator`); a
    parameter that a hypothesis does not use is reset each period to its
    prior (``s_j`` to the modelled actuator output with standard deviation
    ``stuck_std``, ``r_j`` to ``effectiveness``), so that the IMM's mixing
    hands a newly likely hypothesis a sensible starting value. A failure
    is *confirmed* when its hypothesis holds a probability above
    ``threshold`` for ``dwell`` seconds; it is then permanent (Remark 1),
    becomes part of the base model, and the bank is rebuilt with the
    hypotheses still possible: other actuators may fail, but at most
    ``m - 1`` may be stuck (Assumption 2).

    Parameters
    ----------
    model : StrictFeedbackModel
    Ts : float, > 0
        Sample period in seconds.
    lag : float, > 0
        Actuator lag time constant of the model.
    measured, noise_std, quantization, a, b, actuators, x0, P0, R, process_std
        As for :func:`ukf_estimator` (``x0`` and ``P0`` concern the plant
        state ``[x, xi]``; ``actuators`` may be the loop's own blocks).
    Q : covariance (n, n), optional
        Process noise of the plant state per period (default as for
        :func:`ukf_estimator`); the parameters get their own.
    stuck_std : float, > 0, default=50.0
        Prior standard deviation of a stuck value about the current
        actuator output.
    effectiveness : (float, float), default=(0.5, 0.3)
        Prior mean and standard deviation of a partial effectiveness.
    max_effectiveness : float, 0 < . < 1, default=0.9
        The largest effectiveness a partial loss may have: without a
        margin below 1 a partial-loss hypothesis could mimic the healthy
        one exactly.
    drift : float, >= 0, default=0.01
        Relative random-walk rate (per second) of an estimated stuck value
        or effectiveness: ``drift * stuck_std`` and ``drift``.
    switch_probability : float, 0 < . < 1, default=1e-5
        Markov probability per period that a healthy actuator fails in a
        given way (base -> a failure hypothesis).
    return_probability : float, 0 < . < 1, default=1e-5
        Markov probability per period of a tentative hypothesis returning
        to the base one before it is confirmed; at least
        ``switch_probability``, so that uninformative data do not favour a
        failure.
    threshold : float, 0.5 < . < 1, default=0.95
        Confirmation probability.
    dwell : float, >= 0, default=0.02
        Seconds the probability must stay above ``threshold``.
    alpha, beta, kappa, substeps
        As for :func:`ukf_estimator`.
    name : str, default="detector"

    Returns
    -------
    control.NonlinearIOSystem
        Discrete time (``dt = Ts``). Inputs ``meas[k]``, ``uc[j]``.
        Outputs ``x_hat[i]``, ``x_std[i]``, ``cov[k]`` (the IMM estimate of
        ``[x, xi]``, so the block can feed a controller), ``p_base``,
        ``p_stuck[j]``, ``p_partial[j]`` (hypothesis probabilities; a
        confirmed failure shows probability 1), ``status[j]`` (0 healthy, 1
        stuck, 2 partial; confirmed failures only), ``stuck_value[j]``,
        ``effectiveness[j]`` (estimates under the hypothesis, ``nan`` when
        it is not in the bank), ``detected_at[j]`` (confirmation time,
        ``nan`` before).

    Notes
    -----
    *What can be told apart.* The control law (11) gives every actuator
    the command ``uc_j = sign(b_j) k_hat^T omega / beta_j``, so each healthy
    channel delivers the same ``b_j beta_j mu_j1 uc_j`` to the plant; only
    the hysteretic parts ``beta_j mu_j2 zeta_j`` differ. A stuck actuator
    stops following its command and is told apart quickly (Cases 2 and 3:
    about 0.05-0.15 s at a noise of 1e-3 on ``y``). A partial loss of one
    of several *healthy* actuators looks almost the same whichever actuator
    it is: the probability then splits between the ``partial[j]``
    hypotheses, each with the right effectiveness, and no single one is
    confirmed (seen with ``rho = 0.4`` on either actuator of the paper's
    plant: about 0.5 each for a second). Once the other actuators are
    stuck, as in Case 3, a partial loss is the only hypothesis left for the
    working one and is confirmed within tens of milliseconds.

    filterpy's ``IMMEstimator`` does the measurement step: each filter's
    update, its likelihood, the mode probabilities and the mixing
    probabilities ``omega``. The time step mixes the filters' estimates
    with that same ``omega``, exactly as ``IMMEstimator.predict`` does, and
    then propagates the sigma points of all filters through the model in
    one vectorised pass, each filter's prior being filterpy's unscented
    transform of its own points. ``IMMEstimator.predict`` itself is not
    used: it predicts the filters one by one (five times the model
    evaluations), and it passes its argument to each filter's ``predict``
    as the first positional parameter, which for an unscented filter is the
    time step, not a control input. The transition matrix ``M[i, j]`` is
    the probability of switching from hypothesis ``i`` to ``j`` (rows sum
    to one), which is what filterpy's code computes with (its docstring
    says the reverse).

    Examples
    --------
    >>> from hysteresis_ftc.sensing import failure_detector, simulate_sampled
    >>> from hysteresis_ftc.systems import paper
    >>> detector = failure_detector(paper.model(), Ts=2e-3, lag=1e-3, measured=["y"],
    ...                             noise_std=1e-3, a=paper.TRUTH["a"], b=paper.TRUTH["b"],
    ...                             x0=paper.PARAMETERS["x0"])
    >>> detector.output_labels[8:11]
    ['p_base', 'p_stuck[0]', 'p_stuck[1]']
    >>> loop = paper.closed_loop_case(2, lag=1e-3)
    >>> response = simulate_sampled(loop, 0.05, Ts=2e-3, noise_std=1e-3, seed=0,
    ...                             monitor=detector)
    >>> round(float(response.outputs["p_base"][-1]), 3)
    1.0
    """
    setup = filter_setup(
        _CALLER, model, Ts=Ts, a=a, b=b, actuators=actuators, lag=lag,
        substeps=substeps, measured=measured, noise_std=noise_std,
        quantization=quantization, x0=x0, P0=P0, Q=Q, process_std=process_std, R=R)
    dm, measured, index, Q, R = setup.dm, setup.measured, setup.index, setup.Q, setup.R
    Ts, n, m = dm.Ts, dm.n, dm.m
    settings = _check_settings(
        Ts, stuck_std=stuck_std, effectiveness=effectiveness,
        max_effectiveness=max_effectiveness, drift=drift,
        switch_probability=switch_probability, return_probability=return_probability,
        threshold=threshold, dwell=dwell)
    alpha = check_real(_CALLER, "alpha", alpha, low=0.0, high=1.0, closed="right")
    beta = check_real(_CALLER, "beta", beta, low=0.0)
    kappa = check_real(_CALLER, "kappa", kappa, low=-(n + 2 * m), closed="neither")
    bank = IMMDetector(dm, index, len(measured), Q=Q, R=R,
                       points=sigma_points(n + 2 * m, alpha, beta, kappa),
                       **{k: v for k, v in settings.items() if k != "dwell"})
    sys = ct.nlsys(bank.update, bank.output, dt=Ts, name=name,
                   inputs=bank.input_labels(), outputs=bank.output_labels(),
                   states=bank.state_labels())
    params = dict(model=model, Ts=Ts, measured=measured, index=index,
                  noise_std=setup.noise_std, quantization=setup.quantization, a=dm.a,
                  b=dm.b,
                  lag=dm.tau, Q=Q, R=R, **settings, hypotheses=bank.names,
                  actuators=tuple(dm.blocks))
    params["effectiveness"] = tuple(settings["effectiveness"])
    return attach(sys, factory="failure_detector",
                  x0=bank.initial_state(setup.x0, setup.P0),
                  params=params)


def _check_settings(Ts, *, stuck_std, effectiveness, max_effectiveness, drift,
                    switch_probability, return_probability, threshold, dwell):
    """The detector's own settings, checked; ``n_dwell`` derived from ``dwell``."""
    stuck_std = check_real(_CALLER, "stuck_std", stuck_std, low=0.0, closed="neither")
    eff = check_vector(_CALLER, "effectiveness", effectiveness, length=2)
    if not (0.0 < eff[0] < 1.0 and eff[1] > 0.0):
        fail(_CALLER, "effectiveness", "(mean, std) with 0 < mean < 1 and std > 0",
             effectiveness)
    settings = dict(
        stuck_std=stuck_std, effectiveness=eff,
        max_effectiveness=check_real(_CALLER, "max_effectiveness", max_effectiveness,
                                     low=0.0, high=1.0, closed="neither"),
        drift=check_real(_CALLER, "drift", drift, low=0.0),
        switch_probability=check_real(_CALLER, "switch_probability",
                                      switch_probability, low=0.0, high=1.0,
                                      closed="neither"),
        return_probability=check_real(_CALLER, "return_probability",
                                      return_probability, low=0.0, high=1.0,
                                      closed="neither"),
        threshold=check_real(_CALLER, "threshold", threshold, low=0.5, high=1.0,
                             closed="neither"),
        dwell=check_real(_CALLER, "dwell", dwell, low=0.0))
    settings["n_dwell"] = max(1, int(math.ceil(settings["dwell"] / Ts - 1e-9)))
    return settings


class _Layout:
    """Where each named part of a block's state lies, from their sizes in order."""

    def __init__(self, parts):
        self.slices, start = {}, 0
        for name, size in parts:
            self.slices[name] = slice(start, start + size)
            start += size
        self.size = start

    def __getitem__(self, name):
        return self.slices[name]


@dataclass(frozen=True)
class Posterior:
    """What one sample's correction gives the block's output and update.

    Attributes
    ----------
    status, detected, counts : numpy.ndarray
        Per actuator, the confirmed diagnosis and its instant (-1: none); per
        hypothesis, the periods its probability has stayed above the
        threshold.
    mu, mu_prev : numpy.ndarray
        The hypotheses' probabilities after and before the sample.
    active : list of int
        The hypotheses in the bank (Assumption 2 removes some).
    imm : IMMEstimator or None
        The bank's combined estimator, when more than one hypothesis is in it.
    confirmed : int or None
        The hypothesis confirmed at this sample.
    A : numpy.ndarray
        The actuator-model state.
    """

    status: np.ndarray
    detected: np.ndarray
    counts: np.ndarray
    mu: np.ndarray
    active: list
    imm: object
    confirmed: int | None
    A: np.ndarray
    mu_prev: np.ndarray


class IMMDetector:
    """The bank of filters of a :func:`failure_detector` block, and its functions.

    Hypothesis ``h`` is ``0`` (base), ``1 + j`` (``stuck[j]``) or
    ``1 + m + j`` (``partial[j]``); every filter estimates the augmented
    state ``[x, xi, s_1..s_m, r_1..r_m]``. The block's state holds, in
    order, each hypothesis's estimate and covariance, the mode
    probabilities ``mu``, the confirmed ``status[j]``, the confirmation
    times, the dwell counters and the actuator-model state ``A`` of
    :class:`~hysteresis_ftc.sensing._discrete.DiscreteModel`.

    Parameters
    ----------
    dm : DiscreteModel
    index : ndarray
        Indices of the measured signals in the plant state.
    k : int
        Number of measured signals.
    Q, R, stuck_std, effectiveness, max_effectiveness, drift
        As for :func:`failure_detector`, checked.
    switch_probability, return_probability, threshold
        Likewise.
    n_dwell : int
        Periods a probability must stay above ``threshold``.
    points : filterpy.kalman.MerweScaledSigmaPoints
        Of dimension ``n + 2 m``.
    """

    def __init__(self, dm, index, k, *, Q, R, stuck_std, effectiveness,
                 max_effectiveness, drift, switch_probability, return_probability,
                 threshold, n_dwell, points):
        self.dm, self.k, self.Q = dm, k, Q
        n, m, Ts = dm.n, dm.m, dm.Ts
        self.n, self.m = n, m
        self.eff, self.r_max = effectiveness, max_effectiveness
        self.p_sw, self.p_ret = switch_probability, return_probability
        self.threshold, self.n_dwell, self.points = threshold, n_dwell, points
        self.na = na = n + 2 * m
        self.H = H = 1 + 2 * m
        self.kinds = [(None, HEALTHY)] + [(j, STUCK) for j in range(m)] + [
            (j, PARTIAL) for j in range(m)]
        self.names = ["base"] + [f"stuck[{j}]" for j in range(m)] + [
            f"partial[{j}]" for j in range(m)]
        self.i_s, self.i_r = n, n + m
        self.var_s_reset, self.var_r_reset = stuck_std ** 2, effectiveness[1] ** 2
        self.var_s_walk = max((drift * stuck_std * Ts) ** 2, 1e-18)
        self.var_r_walk = max((drift * Ts) ** 2, 1e-18)
        self.filters = [BatchUKF(dim_x=na, dim_z=k, dt=Ts, hx=lambda s: s[index],
                                 fx_batch=None, points=points) for _ in range(H)]
        for f in self.filters:
            f.R = R
        self.per = na + na * na
        self.layout = _Layout((("filters", H * self.per), ("mu", H), ("status", m),
                               ("detected", m), ("count", H), ("actuators", dm.n_act)))
        self.n_state = self.layout.size
        self._last = {}

    def filter_slices(self, h):
        """The slices of hypothesis ``h``'s estimate and covariance in the state."""
        base = self.layout["filters"].start + h * self.per
        return slice(base, base + self.na), slice(base + self.na, base + self.per)

    # -- signals and the initial state ------------------------------------------
    def input_labels(self):
        return [f"meas[{i}]" for i in range(self.k)] + [f"uc[{j}]" for j in range(self.m)]

    def output_labels(self):
        n, m = self.n, self.m
        return ([f"x_hat[{i}]" for i in range(n)] + [f"x_std[{i}]" for i in range(n)]
                + [f"cov[{i}]" for i in range(n * n)] + ["p_base"]
                + [f"p_stuck[{j}]" for j in range(m)]
                + [f"p_partial[{j}]" for j in range(m)]
                + [f"status[{j}]" for j in range(m)]
                + [f"stuck_value[{j}]" for j in range(m)]
                + [f"effectiveness[{j}]" for j in range(m)]
                + [f"detected_at[{j}]" for j in range(m)])

    def state_labels(self):
        na, m, names = self.na, self.m, self.names
        return ([f"{hn}_{c}[{i}]" for hn in names for c, size in
                 (("x", na), ("P", na * na)) for i in range(size)]
                + [f"mu_{hn}" for hn in names] + [f"status[{j}]" for j in range(m)]
                + [f"detected[{j}]" for j in range(m)]
                + [f"count_{hn}" for hn in names] + self.dm.state_labels())

    def initial_state(self, x0, P0):
        """Every filter at the same prior; the base hypothesis almost certain."""
        n, m, na, H, at = self.n, self.m, self.na, self.H, self.layout
        i_s, i_r = self.i_s, self.i_r
        xa0 = np.concatenate([x0, np.zeros(m), np.full(m, self.eff[0])])
        Pa0 = np.zeros((na, na))
        Pa0[:n, :n] = P0
        Pa0[i_s:i_s + m, i_s:i_s + m] = np.eye(m) * self.var_s_reset
        Pa0[i_r:i_r + m, i_r:i_r + m] = np.eye(m) * self.var_r_reset
        s0 = np.zeros(self.n_state)
        for h in range(H):
            x_part, P_part = self.filter_slices(h)
            s0[x_part], s0[P_part] = xa0, Pa0.reshape(-1)
        mu0 = np.full(H, self.p_sw)
        mu0[0] = 1.0 - self.p_sw * (H - 1)
        s0[at["mu"]] = mu0
        s0[at["detected"]] = -1.0
        s0[at["actuators"]] = self.dm.initial_state()
        return s0

    # -- the hypotheses ------------------------------------------------------------
    def modes(self, h, status):
        """Mode of each actuator under hypothesis ``h`` given the confirmed ones."""
        mode = status.astype(int).copy()
        j, kind = self.kinds[h]
        if j is not None:
            mode[j] = kind
        return mode

    def allowed(self, status):
        """Active hypotheses: base plus each failure still possible."""
        active = [0]
        n_stuck = int(np.sum(status == STUCK))
        for h in range(1, self.H):
            j, kind = self.kinds[h]
            if status[j] != HEALTHY:
                continue
            if kind == STUCK and n_stuck + 1 > self.m - 1:
                continue
            active.append(h)
        return active

    def q_matrix(self, mode):
        n, m, na = self.n, self.m, self.na
        Qa = np.zeros((na, na))
        Qa[:n, :n] = self.Q
        for j in range(m):
            Qa[self.i_s + j, self.i_s + j] = (self.var_s_walk if mode[j] == STUCK
                                              else self.var_s_reset)
            Qa[self.i_r + j, self.i_r + j] = (self.var_r_walk if mode[j] == PARTIAL
                                              else self.var_r_reset)
        return Qa

    def transition(self, active):
        """Markov matrix ``M[i, j]``: from hypothesis ``i`` to ``j`` (rows sum to 1)."""
        L = len(active)
        M = np.zeros((L, L))
        M[0, 1:] = self.p_sw
        M[0, 0] = 1.0 - self.p_sw * (L - 1)
        for i in range(1, L):
            M[i, 0] = self.p_ret
            M[i, i] = 1.0 - self.p_ret
        return M

    # -- the time step -------------------------------------------------------------
    def propagate(self, t, active, starts, status, A, uc):
        """Predict every filter of the bank over one period in one pass.

        ``starts[h] = (x, P)`` are the mixed initial conditions. The sigma
        points of all filters are stacked and integrated together (rows of
        each filter use its hypothesis), then each filter's prior is formed
        with filterpy's unscented transform. Returns the new actuator state.
        """
        points, m, i_s, i_r, r_max = self.points, self.m, self.i_s, self.i_r, self.r_max
        sig, rows = [], []
        for h in active:
            x_h, P_h = starts[h]
            sig.append(points.sigma_points(x_h, P_h))
            rows.append(np.tile(self.modes(h, status), (points.num_sigmas(), 1)))
        X = np.vstack(sig)
        mode = np.vstack(rows)
        stuck, partial = mode == STUCK, mode == PARTIAL
        # a stuck actuator's input is its value, a partial one's r v, else v
        plant_input = InputMap(
            np.where(stuck, 2, np.where(partial, 1, 0)).astype(np.int64),
            np.where(stuck, X[:, i_s:i_s + m],
                     np.where(partial, np.clip(X[:, i_r:i_r + m], 0.0, r_max), 1.0)))
        X, A1 = self.dm.predict(X, A, uc, plant_input, t=t)
        v_end = self.dm.output(A1, uc, t + self.dm.Ts)
        X[:, i_s:i_s + m] = np.where(stuck, X[:, i_s:i_s + m], v_end)
        X[:, i_r:i_r + m] = np.where(partial, np.clip(X[:, i_r:i_r + m], 0.0, r_max),
                                     self.eff[0])
        ns = points.num_sigmas()
        for i, h in enumerate(active):
            f = self.filters[h]
            f.sigmas_f = X[i * ns:(i + 1) * ns]
            f.Q = self.q_matrix(self.modes(h, status))
            f.x, f.P = unscented_transform(f.sigmas_f, f.Wm, f.Wc, f.Q)
            f.x_prior, f.P_prior = f.x.copy(), f.P.copy()
        return A1

    def mixed_starts(self, active, imm):
        """IMM mixing, as ``IMMEstimator.predict`` does, with filterpy's ``omega``."""
        filters, na = self.filters, self.na
        starts = {}
        for jj, h in enumerate(active):
            w = imm.omega[:, jj]
            x = sum(filters[g].x * w[ii] for ii, g in enumerate(active))
            P = np.zeros((na, na))
            for ii, g in enumerate(active):
                d = filters[g].x - x
                P += w[ii] * (np.outer(d, d) + filters[g].P)
            starts[h] = (x, P)
        return starts

    # -- the measurement step ------------------------------------------------------
    def correct(self, t, state, z):
        """Update with ``z`` and confirm failures, once per sample.

        ``output`` and ``update`` need the same posterior; the last one is
        kept with a snapshot of the filters it leaves behind.
        """
        state = np.asarray(state, dtype=float)
        key = (float(t), state.tobytes(), np.asarray(z, dtype=float).tobytes())
        last, filters = self._last, self.filters
        if last.get("key") == key:
            post, snap = last["value"]
            for h, (xs, Ps) in snap.items():
                filters[h].x, filters[h].P = xs.copy(), Ps.copy()
            return post
        post = self._correct(t, state, z)
        snap = {h: (filters[h].x.copy(), filters[h].P.copy()) for h in post.active}
        last.update(key=key, value=(post, snap))
        return post

    def _correct(self, t, state, z):
        H, na, at = self.H, self.na, self.layout
        status = state[at["status"]].round().astype(int)
        detected = state[at["detected"]].copy()
        counts = state[at["count"]].copy()
        mu_prev = state[at["mu"]].copy()
        active = self.allowed(status)
        for h in active:
            x_part, P_part = self.filter_slices(h)
            self.filters[h].load(state[x_part], state[P_part].reshape(na, na))
        imm = None
        if len(active) > 1:
            imm = IMMEstimator([self.filters[h] for h in active], mu_prev[active],
                               self.transition(active))
            imm.update(z)
            mu_post = np.zeros(H)
            mu_post[active] = imm.mu
        else:
            self.filters[0].update(z)
            mu_post = np.zeros(H)
            mu_post[0] = 1.0
        for h in range(1, H):
            above = h in active and mu_post[h] > self.threshold
            counts[h] = counts[h] + 1 if above else 0
        confirmed = None
        ready = [h for h in active[1:] if counts[h] >= self.n_dwell]
        if ready:
            confirmed = max(ready, key=lambda h: mu_post[h])
            j, kind = self.kinds[confirmed]
            status[j] = kind
            detected[j] = t
            counts[:] = 0
            # the bank restarts from the confirmed model with the failures
            # still possible (Assumption 2 may remove some)
            still = self.allowed(status)
            mu_post = np.zeros(H)
            mu_post[still] = self.p_sw
            mu_post[0] = 1.0 - self.p_sw * (len(still) - 1)
        return Posterior(status=status, detected=detected, counts=counts, mu=mu_post,
                         active=active, imm=imm, confirmed=confirmed,
                         A=state[at["actuators"]].copy(), mu_prev=mu_prev)

    def estimate(self, post):
        """Combined estimate of the full augmented state and its covariance."""
        if post.confirmed is not None:
            f = self.filters[post.confirmed]
            return f.x.copy(), f.P.copy()
        if post.imm is not None:
            return post.imm.x.copy(), post.imm.P.copy()
        return self.filters[0].x.copy(), self.filters[0].P.copy()

    # -- the block's functions -----------------------------------------------------
    def output(self, t, x, u, params):
        n, m, i_s, i_r, r_max, filters = (self.n, self.m, self.i_s, self.i_r,
                                          self.r_max, self.filters)
        post = self.correct(t, x, np.asarray(u[:self.k], dtype=float))
        xa, Pa = self.estimate(post)
        status, mu = post.status, post.mu
        p_stuck = np.where(status == STUCK, 1.0, mu[1:1 + m])
        p_partial = np.where(status == PARTIAL, 1.0, mu[1 + m:1 + 2 * m])
        p_base = mu[0]
        stuck_value = np.full(m, np.nan)
        eff_value = np.full(m, np.nan)
        bank = self.allowed(status) if post.confirmed is not None else post.active
        for j in range(m):
            if status[j] == STUCK:
                stuck_value[j] = xa[i_s + j]
            elif 1 + j in bank:
                stuck_value[j] = filters[1 + j].x[i_s + j]
            if status[j] == PARTIAL:
                eff_value[j] = min(max(xa[i_r + j], 0.0), r_max)
            elif 1 + m + j in bank:
                eff_value[j] = min(max(filters[1 + m + j].x[i_r + j], 0.0), r_max)
        detected = np.where(post.detected >= 0, post.detected, np.nan)
        P = Pa[:n, :n]
        return np.concatenate([
            xa[:n], np.sqrt(np.maximum(np.diag(P), 0.0)), P.reshape(-1), [p_base],
            p_stuck, p_partial, status.astype(float), stuck_value, eff_value,
            detected])

    def update(self, t, x, u, params):
        k, m, H, at = self.k, self.m, self.H, self.layout
        post = self.correct(t, x, np.asarray(u[:k], dtype=float))
        uc = np.asarray(u[k:k + m], dtype=float)
        status, A = post.status, post.A
        new = np.zeros(self.n_state)
        if post.confirmed is not None:
            # the confirmed hypothesis becomes the base; restart the bank from it
            src = self.filters[post.confirmed]
            xs, Ps = src.x.copy(), src.P.copy()
            active = self.allowed(status)
            starts = {h: (xs, Ps) for h in active}
        else:
            active = post.active
            if post.imm is not None:
                starts = self.mixed_starts(active, post.imm)
            else:
                starts = {0: (self.filters[0].x.copy(), self.filters[0].P.copy())}
        A1 = self.propagate(t, active, starts, status, A, uc)
        for h in range(H):
            x_part, P_part = self.filter_slices(h)
            if h in active:
                f = self.filters[h]
                new[x_part], new[P_part] = f.x, (0.5 * (f.P + f.P.T)).reshape(-1)
            else:  # not in the bank: keep a well-formed placeholder
                new[x_part], new[P_part] = x[x_part], x[P_part]
        new[at["mu"]] = post.mu
        new[at["status"]] = status
        new[at["detected"]] = post.detected
        new[at["count"]] = post.counts
        new[at["actuators"]] = A1
        return new


def detection_report(response: Any, failures: Any, *,
                     t_start: float | None = None) -> dict[str, Any]:
    """Compare a detector's diagnosis with the failures that happened.

    Parameters
    ----------
    response : control.TimeResponseData
        From :func:`simulate_sampled` with a :func:`failure_detector` (as
        estimator or monitor): outputs ``status[j]`` and ``detected_at[j]``.
    failures : sequence of m of None, PartialLoss or Stuck
        The true failures (``systems.paper.failures(case)``).
    t_start : float, optional
        When the monitoring began; by default the response's first instant
        (give ``0.0`` for a run resumed from an earlier one).

    Returns
    -------
    dict
        ``actuators``: one entry per actuator with ``truth`` (``"healthy"``,
        ``"stuck"`` or ``"partial"``), ``failed_at``, ``diagnosis`` (the
        same words), ``detected_at``, ``delay`` (``detected_at - failed_at``
        for a correct detection, else ``nan``) and ``outcome`` (one of
        ``"detected"``, ``"missed"``, ``"false alarm"``, ``"wrong kind"``,
        ``"quiet"``); and the totals ``n_detected``, ``n_missed``,
        ``n_false_alarms`` (a confirmed failure of a healthy actuator, one
        confirmed before the actuator failed, or of the wrong kind),
        ``monitored_healthy_s`` (actuator-seconds observed before failure,
        the denominator of a false-alarm rate).

    Examples
    --------
    >>> from hysteresis_ftc.sensing import detection_report, failure_detector, simulate_sampled
    >>> from hysteresis_ftc.systems import paper
    >>> detector = failure_detector(paper.model(), Ts=2e-3, lag=1e-3, noise_std=1e-3,
    ...                             a=paper.TRUTH["a"], b=paper.TRUTH["b"])
    >>> loop = paper.closed_loop_case(2, lag=1e-3)
    >>> response = simulate_sampled(loop, 0.05, Ts=2e-3, noise_std=1e-3, seed=0,
    ...                             monitor=detector)
    >>> report = detection_report(response, paper.failures(2))
    >>> [row["outcome"] for row in report["actuators"]], report["n_false_alarms"]
    (['quiet', 'quiet'], 0)
    """
    out = response.outputs
    t_end = float(response.time[-1])
    t0 = float(response.time[0]) if t_start is None else float(t_start)
    words = {HEALTHY: "healthy", STUCK: "stuck", PARTIAL: "partial"}
    rows, detected, missed, false_alarms, healthy_s = [], 0, 0, 0, 0.0
    for j, failure in enumerate(failures):
        status = int(round(float(out[f"status[{j}]"][-1])))
        at = float(out[f"detected_at[{j}]"][-1])
        truth = ("healthy" if failure is None or failure.at > t_end
                 else getattr(failure, "diagnosis", "unknown"))
        failed_at = math.nan if failure is None else float(failure.at)
        healthy_s += max(0.0, (min(t_end, failed_at) if failure is not None
                               else t_end) - t0)
        diagnosis = words[status]
        delay = math.nan
        if status == HEALTHY:
            outcome = "quiet" if truth == "healthy" else "missed"
        elif truth == "healthy" or at < failed_at:
            outcome = "false alarm"
        elif diagnosis != truth:
            outcome = "wrong kind"
        else:
            outcome = "detected"
            delay = at - failed_at
        detected += outcome == "detected"
        missed += outcome in ("missed", "wrong kind")
        false_alarms += outcome in ("false alarm", "wrong kind")
        rows.append(dict(actuator=j, truth=truth, failed_at=failed_at,
                         diagnosis=diagnosis,
                         detected_at=at if status != HEALTHY else math.nan,
                         delay=delay, outcome=outcome))
    return dict(actuators=rows, n_detected=int(detected), n_missed=int(missed),
                n_false_alarms=int(false_alarms), monitored_healthy_s=healthy_s)
