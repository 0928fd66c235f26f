"""Sampled-data simulation: a digital controller around the continuous plant."""

from __future__ import annotations

import copy
import math
import time
from typing import TYPE_CHECKING, Any

import control as ct
import numpy as np

from ..declare import block_info, check_real, fail
from ..simulation import (
    SimulationError,
    check_horizon,
    check_solver_options,
    event_times,
    initial_state,
)
from ._discrete import signal_names
from ._noise import check_levels, measure
from ._process import (
    actuated_plant,
    flat_process,
    held_process,
    loop_blocks,
    memory_projection,
)

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Mapping, Sequence

    from ..codegen import CExport

__all__ = ["simulate_sampled"]

_CALLER = "simulate_sampled"
_ESTIMATORS = ("ukf_estimator", "failure_detector")


def _sensor(name):
    """``y`` is the sensor of ``x[0]``: one signal, two names."""
    return "x[0]" if name == "y" else name


def _per_signal(name, value, measured):
    """A level per measured signal from a float, a sequence or a dict by name."""
    if isinstance(value, dict):
        by_sensor = {}
        for key, level in value.items():
            sensor = _sensor(key) if isinstance(key, str) else key
            if sensor in by_sensor and by_sensor[sensor] != level:
                fail(_CALLER, name, "one level per signal (y is x[0])", value)
            by_sensor[sensor] = level
        unknown = set(by_sensor) - set(measured)
        if unknown:
            fail(_CALLER, name, f"a float, or a dict over the measured signals "
                 f"{list(measured)} (unknown: {sorted(map(str, unknown))})", value)
        value = [by_sensor.get(s, 0.0) for s in measured]
    return check_levels(_CALLER, name, value, len(measured))


def _check_block(name, block, Ts, model):
    info = block_info(block)
    if info is None or info.factory not in _ESTIMATORS:
        fail(_CALLER, name, "a block from sensing.ukf_estimator or "
             "sensing.failure_detector", block, TypeError)
    p = info.params
    if not math.isclose(p["Ts"], Ts, rel_tol=1e-12):
        fail(_CALLER, name, f"a block with the same sample period Ts = {Ts!r}",
             f"{block.name} with Ts = {p['Ts']!r}")
    if p["model"] is not model:
        fail(_CALLER, name, "a block built for the loop's model", block)
    return info


def simulate_sampled(loop: ct.InterconnectedSystem, t_final: float, *, Ts: float,
                     noise_std: float | Sequence[float] | Mapping[str, float] = 0.0,
                     quantization: float | Sequence[float] | Mapping[str, float] = 0.0,
                     delay: bool = False, seed: int | None = None,
                     estimator: ct.NonlinearIOSystem | None = None,
                     monitor: ct.NonlinearIOSystem | None = None,
                     initial: dict[str, Any] | None = None, method: str = "RK45",
                     rtol: float = 1e-5, atol: float = 1e-8, state_bound: float = 1e8,
                     timeout: float | None = 300.0, fast: bool = True,
                     resume: ct.TimeResponseData | None = None,
                     computer: CExport | None = None) -> ct.TimeResponseData:
    """Simulate ``loop`` with its controller run digitally at period ``Ts``.

    The continuous part -- the loop's own plant, lag, actuator (of any
    model) and failure switch blocks, wired again by :func:`actuated_plant`
    -- is
    integrated with :func:`control.input_output_response` from one sampling
    instant to the next (and across any failure instant in between, as a
    segment boundary), the held command being its input and the previous
    segment's final state its initial state. At each instant
    ``t_k = k Ts`` the computer:

    1. reads the sensors: the measured signals plus seeded Gaussian noise,
       quantised;
    2. forms the state it feeds back: the readings themselves (then every
       state must be measured) or an ``estimator``'s output;
    3. evaluates the loop's controller block, (5)-(11), at that state, the
       reference and the estimates ``a_hat``, ``k_hat``;
    4. integrates the update laws (12)-(13) over the period by the forward
       Euler rule;
    5. holds the command (zero-order hold) for one period, or, with
       ``delay``, from the next instant on (one-sample computation delay;
       the first period then holds zero).

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From :func:`hysteresis_ftc.systems.closed_loop` (or
        ``systems.paper.closed_loop_case``) **with** ``lag`` set: the lag
        is the physical actuator bandwidth that turns the held command into
        a signal the hysteresis can follow.
    t_final : float, > 0
        Horizon in seconds; rounded to a whole number of periods.
    Ts : float, > 0
        Sample period in seconds.
    noise_std : float, sequence or dict, >= 0, default=0.0
        Standard deviation of the sensor noise of each measured signal (a
        dict maps signal names such as ``"y"`` or ``"x[1]"`` to values;
        ``"y"`` and ``"x[0]"`` name the same sensor).
    quantization : float, sequence or dict, >= 0, default=0.0
        Quantisation step of each sensor (0: none).
    delay : bool, default=False
        One-sample computation delay.
    seed : int or None, default=None
        Seed of ``numpy.random.default_rng`` for the sensor noise.
    estimator : block, optional
        A :func:`ukf_estimator` or :func:`failure_detector` of period
        ``Ts`` whose estimate the controller uses; it decides what is
        measured. Without one, every state of the plant is measured and
        fed back.
    monitor : block, optional
        A :func:`failure_detector` that runs beside the loop on the same
        readings without feeding the controller.
    initial : dict, optional
        Initial values by name, as for :func:`hysteresis_ftc.initial_state`
        of ``loop`` (``{"plant.x": [0.3, 0.0]}``).
    method : str, default="RK45"
        :func:`scipy.integrate.solve_ivp` method between samples. Each held
        command starts a fast Bouc-Wen transient (its rate is
        ``chi1 |w'|``), which the explicit RK45 resolves in fewer
        evaluations than LSODA over one short period.
    rtol, atol : float, > 0
        Its tolerances.
    state_bound : float, > 0, default=1e8
        The run stops with :class:`~hysteresis_ftc.SimulationError` when a
        plant or actuator state exceeds it in magnitude.
    timeout : float, > 0 or None, default=300.0
        Wall-clock limit in seconds.
    fast : bool, default=True
        With ``method="RK45"``, no ``computer``, numba installed and every
        block symbolic, run the loop in compiled code
        (:func:`hysteresis_ftc.codegen.sampled_module`: the controller's
        step printed from the :class:`~hysteresis_ftc.codegen.DigitalStep`
        that :func:`~hysteresis_ftc.codegen.export_c` prints, the process
        stepped as ``solve_ivp``'s RK45 steps it, the noise drawn in one
        block; the same record to rounding). Without an ``estimator`` and a
        ``monitor`` the whole horizon is one call (a few microseconds a
        period); with them the module is called once a period for the
        process's outputs, the step and the period under the held command,
        and the filters run between the calls in Python (filterpy's sigma
        points, transform and update; their plant prediction compiled, see
        :func:`ukf_estimator`), which are then most of the cost. Otherwise
        (another ``method``, a ``computer``, no numba) integrate
        :func:`flat_process` with ``solve_ivp`` a period (the same
        equations evaluated block by block, several times faster than the
        interconnection). ``False``: the interconnection, through
        :func:`control.input_output_response`, a period at a time.
    resume : control.TimeResponseData, optional
        A response of this function to continue from its last instant, with
        every internal state (plant, actuators, estimates, held command,
        estimator and monitor states, the noise generator) restored; the
        continuation is then identical to one longer run. ``loop`` may have
        other failures (after the resume instant), which lets several
        scenarios share a common history. ``t_final`` is then the absolute
        end time; ``seed`` and ``initial`` must be left out, and the sensor
        settings, ``Ts``, ``delay``, the estimator, the monitor and the
        ``computer`` must match the first run's.
    computer : hysteresis_ftc.codegen.CExport, optional
        Processor in the loop: the controller exported from this ``loop``
        at this ``Ts`` by :func:`hysteresis_ftc.codegen.export_c`, built
        with the system's C compiler and called through ctypes, runs steps
        3 and 4 in place of the Python computer (in its precision). The
        sensors, the estimator, the monitor and the delay are as without
        it, and a step that returns a non-zero status (an input or a result
        not finite) holds the last finite command, as on the target.

    Returns
    -------
    control.TimeResponseData
        At the sampling instants ``t_k``: ``y``, ``y_r``, ``e``, ``x[i]``,
        ``xi[i]``, ``w[j]``, ``v[j]``, ``u[j]`` (true signals), ``uc[j]``
        (the command held on ``[t_k, t_k+1)``), ``a_hat[i]``, ``k_hat[i]``,
        ``z[i]``, ``meas[k]`` (the readings, in the order of
        ``response.params["measured"]``, where ``y`` appears as ``x[0]``),
        ``x_fb[i]`` (the state fed back); with a ``computer`` also
        ``status`` (what its step returned: 0, or 1 for an input and 2 for a
        result that was not finite); with an estimator also
        ``x_hat[i]``, ``x_std[i]``, ``nis`` and ``nees`` (the normalised
        estimation error squared of the true state); with a detector its
        diagnosis signals (see :func:`failure_detector`). ``response.states``
        are the continuous part's states, named as in :func:`actuated_plant`.
        ``response.params`` records the settings and ``response.final`` the
        internal state at the last instant (for ``resume``).

    Raises
    ------
    hysteresis_ftc.SimulationError
        When the integration fails or a state exceeds ``state_bound``; it
        carries the response up to the last instant reached.

    Notes
    -----
    The memories of a memory block (a Prandtl-Ishlinskii actuator's plays)
    are projected at every sampling and failure instant, and at no other:
    under a held command the lag output ``uc + (w0 - uc) exp(-s / tau)`` is
    monotone within a period, so that is exact, and the recorded memories
    are the plays of the sampled lag output (see :func:`memory_projection`).

    Examples
    --------
    >>> from hysteresis_ftc.sensing import simulate_sampled
    >>> from hysteresis_ftc.systems import paper
    >>> loop = paper.closed_loop_case(1, lag=1e-3)
    >>> response = simulate_sampled(loop, 0.1, Ts=2e-3, noise_std=1e-3, seed=0)
    >>> response.time.size, response.output_labels[:3]
    (51, ['y', 'y_r', 'e'])
    >>> f"{abs(response.outputs['e'][-1]):.3g}"
    '0.0179'
    """
    model, blocks = loop_blocks(_CALLER, loop)
    t_final, Ts, solver = _check_options(t_final, Ts, delay, seed, method, rtol, atol,
                                         state_bound, timeout)
    check_horizon(loop, t_final)
    est_info, mon_info = _check_observers(estimator, monitor, Ts, model)
    measured = _measured(model, est_info, mon_info)
    std = _per_signal("noise_std", noise_std, measured)
    quantum = _per_signal("quantization", quantization, measured)
    compiled = _check_computer(computer, loop, Ts)
    final = None
    if resume is not None:
        settings = dict(Ts=Ts, delay=delay, measured=tuple(measured),
                        noise_std=std.tolist(), quantization=quantum.tolist(),
                        computer=_computer_record(computer))
        final, seed, rng = _check_resume(
            resume, seed, initial, settings, loop, t_final, Ts,
            (("estimator", estimator, "est"), ("monitor", monitor, "mon")))
    else:
        rng = np.random.default_rng(seed)
    observers = [None if info is None else _Observer(block, info, measured)
                 for block, info in ((estimator, est_info), (monitor, mon_info))]
    run = _Run(loop, model, blocks, Ts=Ts, delay=delay, seed=seed, fast=fast,
               solver=solver, measured=measured, std=std, quantum=quantum, rng=rng,
               estimator=observers[0], monitor=observers[1], computer=compiled)
    run.start(initial, final, t_final)
    if fast and computer is None and method == "RK45":
        engine = _compiled_engine(loop, Ts)
        if engine is not None and run.use_engine(engine):
            if estimator is None and monitor is None:
                return run.simulate_compiled(engine)
            return run.simulate()
    return run.simulate()


def _compiled_engine(loop, Ts):
    """The compiled sampled-data module of ``loop`` at ``Ts``, or ``None``
    where the loop cannot be compiled (no numba, a block without symbolic
    equations, a controller whose step is not exportable)."""
    from ..codegen import (
        CompiledLoop,
        NotExportableError,
        digital_step,
        numba_available,
        sampled_module,
    )

    if not numba_available():
        return None
    try:
        step = digital_step(loop, Ts=Ts, reference="expression")
    except NotExportableError:
        return None
    try:
        plan = CompiledLoop(held_process(loop), "numba")
    except (ValueError, ImportError):  # a block without symbolic equations
        return None
    return sampled_module(plan, step)


class _Observer:
    """An estimator or a monitor block: its record, its state, its readings."""

    def __init__(self, block, info, measured):
        self.block, self.info = block, info
        self.state = info.x0.copy()
        # which of the computer's readings it takes, in its own order
        self.meas = [measured.index(_sensor(s)) for s in info.params["measured"]]

    @property
    def detects(self):
        return self.info.factory == "failure_detector"


class _Run:
    """One sampled-data run: the computer, the continuous part, the record.

    :meth:`start` sets the initial state (or the resumed one) and the time
    grid; :meth:`simulate` steps from instant to instant: :meth:`sample`
    does what the computer does at ``t_k`` and records it, :meth:`advance`
    integrates the continuous part over the period.
    """

    def __init__(self, loop, model, blocks, *, Ts, delay, seed, fast, solver, measured,
                 std, quantum, rng, estimator, monitor, computer=None):
        self.loop, self.model, self.Ts, self.delay, self.seed = loop, model, Ts, delay, seed
        self.computer = computer
        if computer is not None:  # which entries of the state fed back it reads
            names = signal_names(model)[1:]
            self.c_index = [names.index(s) for s in computer.export.inputs]
            self.n_yr = len(computer.export.references)
        self.solver, self.measured, self.std, self.quantum = solver, measured, std, quantum
        self.rng, self.est, self.mon = rng, estimator, monitor
        names = signal_names(model)
        self.sensor_index = np.array([names.index(s) - 1 for s in measured])
        rho, q, m = model.rho, model.q, model.m
        self.process = actuated_plant(loop)
        self.proc = flat_process(self.process) if fast else self.process
        self.project = memory_projection(self.process)
        self.ctrl, self.adapt, self.ref = (blocks["controller"], blocks["adaptation"],
                                           blocks["reference"])
        ctrl_out = {lab: i for i, lab in enumerate(self.ctrl.output_labels)}
        self.i_uc = [ctrl_out[f"uc[{j}]"] for j in range(m)]
        self.i_z = [ctrl_out[f"z[{i}]"] for i in range(rho)]
        self.i_tau = [ctrl_out[f"tau[{i}]"] for i in range(q)]
        self.i_om = [ctrl_out[f"omega[{i}]"] for i in range(m + 1)]
        self.x_rates = [0.0] * (rho + model.nz + q + m + 1)
        self.proc_out = {lab: i for i, lab in enumerate(self.proc.output_labels)}
        self.i_true = ([self.proc_out[f"x[{i}]"] for i in range(rho)]
                       + [self.proc_out[f"xi[{i}]"] for i in range(model.nz)])
        self.i_y = self.proc_out["y"]
        self.i_wvu = [self.proc_out[f"{s}[{j}]"] for s in "wvu" for j in range(m)]
        self.detector = next((o for o in (estimator, monitor)
                              if o is not None and o.detects), None)
        self.det_labels = ([] if self.detector is None else
                           [lab for lab in self.detector.block.output_labels
                            if not lab.startswith(("x_hat[", "x_std[", "cov["))])
        self.i_det = ([] if self.detector is None else
                      [self.detector.block.output_labels.index(lab)
                       for lab in self.det_labels])
        self.labels = self._labels()
        self.rows, self.states, self.final = [], [], {}
        self.engine = None

    def _labels(self):
        md, n, m = self.model, self.model.n, self.model.m
        labels = (["y", "y_r", "e"] + [f"x[{i}]" for i in range(md.rho)]
                  + [f"xi[{i}]" for i in range(md.nz)] + [f"w[{j}]" for j in range(m)]
                  + [f"v[{j}]" for j in range(m)] + [f"u[{j}]" for j in range(m)]
                  + [f"uc[{j}]" for j in range(m)] + [f"a_hat[{i}]" for i in range(md.q)]
                  + [f"k_hat[{i}]" for i in range(m + 1)]
                  + [f"z[{i}]" for i in range(md.rho)]
                  + [f"meas[{i}]" for i in range(len(self.measured))]
                  + [f"x_fb[{i}]" for i in range(n)])
        if self.computer is not None:
            labels.append("status")
        if self.est is not None:
            labels += ([f"x_hat[{i}]" for i in range(n)]
                       + [f"x_std[{i}]" for i in range(n)] + ["nis", "nees"])
        return labels + self.det_labels

    # -- the initial state and the grid ---------------------------------------
    def start(self, initial, final, t_final):
        """The states at the first instant, and the instants of the run."""
        q, m, Ts = self.model.q, self.model.m, self.Ts
        x_loop = initial_state(self.loop, initial)
        index = {lab: i for i, lab in enumerate(self.loop.state_labels)}
        self.xp = x_loop[[index[lab] for lab in self.process.state_labels]]
        xa = x_loop[[index[f"{self.adapt.name}_{lab}"] for lab in self.adapt.state_labels]]
        self.a_hat, self.k_hat = xa[:q].copy(), xa[q:].copy()
        # held: the last command computed (with delay: the next one to hold)
        self.held = np.zeros(m)
        k0 = 0
        if final is not None:
            self.xp, self.a_hat, self.k_hat = (final["xp"].copy(), final["a_hat"].copy(),
                                               final["k_hat"].copy())
            for obs, key in ((self.est, "est"), (self.mon, "mon")):
                if obs is not None:
                    obs.state = final[key].copy()
            self.held = final["held"].copy()
            k0 = final["k"]
            if self.computer is not None:
                self.computer.restore(final["computer"])
        elif self.computer is not None:  # the loop's initial estimates, as given
            self.computer.init()
            self.computer.set_estimates(self.a_hat, self.k_hat)
        elif self.project is not None:  # the memories at the first instant
            self.xp = self.project(0.0, self.xp, self.held)
        k_end = max(k0 + 1, int(round(t_final / Ts)))
        self.k0, self.N = k0, k_end - k0
        self.times = Ts * np.arange(k0, k_end + 1)
        self.events = [e for e in event_times(self.loop)
                       if self.times[0] < e < self.times[-1]]
        timeout = self.solver["timeout"]
        self.deadline = None if timeout is None else time.perf_counter() + timeout

        def escaped(t, y):
            return self.solver["state_bound"] - np.max(np.abs(y))
        escaped.terminal = True

        def overtime(t, y):
            return self.deadline - time.perf_counter()
        overtime.terminal = True

        self.kwargs = dict(rtol=self.solver["rtol"], atol=self.solver["atol"],
                           events=[escaped] + ([overtime] if self.deadline is not None
                                               else []))

    # -- the run ------------------------------------------------------------------
    def simulate(self):
        for k in range(self.N + 1):
            t = float(self.times[k])
            if k == self.N:  # what a continuation starts from
                self._keep_final(t, k, None if self.engine is None
                                 else self.engine.rng_final)
            reading, command, applied, estimates = self.sample(t)
            if k == self.N:
                break
            # the estimator and the monitor learn the command held on [t_k, t_k+1)
            for obs in (self.est, self.mon):
                if obs is not None:
                    obs.state = self.digital(obs.block, "dynamics", t, obs.state,
                                             np.concatenate([reading[obs.meas], applied]))
            self.a_hat, self.k_hat = estimates
            t_next = float(self.times[k + 1])
            if self.engine is None:
                self.advance(t, t_next, applied)
            else:
                self.xp = self.engine.advance(self, t, t_next, self.xp, applied)
            self.held = command
            if self.deadline is not None and time.perf_counter() > self.deadline:
                self._stop(f"stopped at t = {t_next:.6g} s", t_next,
                           f"the time limit of {self.solver['timeout']:g} s was reached")
        return self.response()

    def simulate_compiled(self, engine):
        """The run of :meth:`simulate` in one call of the compiled module
        (:func:`hysteresis_ftc.codegen.sampled_module`): the same instants,
        readings (the noise drawn beforehand from the same generator), step,
        hold and record, the process integrated by the same RK45 steps."""
        from ..codegen import clock_now

        step, f = engine.step, engine.functions
        model, m, N = self.model, self.model.m, self.N
        n = self.process.nstates
        self.engine = None  # the whole run is one call: nothing per period
        x = np.concatenate([self.xp, self.held]).astype(float)
        est = np.concatenate([self.a_hat, self.k_hat]).astype(float)
        held = np.array(self.held, dtype=float)
        k_meas = len(self.measured)
        # one block of draws is the sequence of the interpreted computer's
        # draws, one a sample (the generator fills it in order); the state
        # after N of them is what a continuation starts from
        noise = np.empty((N + 1, k_meas))
        noise[:N] = self.rng.standard_normal((N, k_meas))
        rng_final = copy.deepcopy(self.rng.bit_generator.state)
        noise[N] = self.rng.standard_normal(k_meas)
        out = {lab: i for i, lab in enumerate(self.proc_out)}
        out_index = np.array([out["y"]] + [out[f"x[{i}]"] for i in range(model.rho)]
                             + [out[f"xi[{i}]"] for i in range(model.nz)]
                             + [out[f"{s}[{j}]"] for s in "wvu" for j in range(m)],
                             dtype=np.int64)
        input_index = np.array([self.measured.index(q.name) for q in step.inputs],
                               dtype=np.int64)
        timeout = self.solver["timeout"]
        solver = np.array([self.solver["rtol"], self.solver["atol"],
                           self.solver["state_bound"],
                           0.0 if timeout is None else clock_now() + timeout])
        rows = np.zeros((N + 1, len(self.labels)))
        states = np.zeros((N + 1, n))
        w = np.zeros(4)
        events = np.array(self.events, dtype=float)
        count = f["sampled_run"](
            np.ascontiguousarray(self.times, dtype=float), x, n, engine.params, est,
            engine.constants, held, int(self.delay), noise, self.std.astype(float),
            self.quantum.astype(float), self.sensor_index.astype(np.int64), input_index,
            out_index, events, solver, rows, states, w)
        self.rows, self.states = list(rows[:count]), list(states[:count])
        if count <= N:
            self.compiled_stop(w)
        self.xp, self.held = x[:n].copy(), held.copy()
        self.a_hat, self.k_hat = est[:model.q].copy(), est[model.q:].copy()
        self._keep_final(float(self.times[N]), N, rng_state=rng_final)
        return self.response()

    def use_engine(self, engine):
        """Take the compiled module for the continuous part and the step
        (:class:`_Stepper`); ``False`` when its step does not fit the loop."""
        step, model = engine.step, self.model
        if len(step.errors) != model.rho or [q.name for q in step.estimates] != \
                [f"a_hat[{i}]" for i in range(model.q)] + \
                [f"k_hat[{j}]" for j in range(model.m + 1)]:
            return False
        self.engine = _Stepper(engine, self)
        return True

    def compiled_stop(self, w):
        """Raise the :class:`SimulationError` of a stop of the compiled module,
        from its work array ``w`` (:data:`~hysteresis_ftc.codegen.SAMPLED_WORK`)."""
        from ..codegen import SAMPLED_STOPS, TOO_SMALL_STEP

        reason = SAMPLED_STOPS[float(w[0])]
        if reason == "solver":
            why = TOO_SMALL_STEP
        elif reason == "state_bound":
            why = f"a state exceeded state_bound = {self.solver['state_bound']:g}"
        elif reason == "timeout":
            why = f"the time limit of {self.solver['timeout']:g} s was reached"
        else:
            why = "a state became non-finite"
        if w[0] == 5.0:
            self._stop(f"stopped at t = {w[2]:.6g} s", float(w[2]), why)
        self._stop(f"stopped between t = {w[2]:.6g} s and {w[3]:.6g} s",
                   float(w[2]), why)

    def _keep_final(self, t, k, rng_state=None):
        self.final.update(
            t=t, k=self.k0 + k, xp=self.xp.copy(), a_hat=self.a_hat.copy(),
            k_hat=self.k_hat.copy(), held=self.held.copy(),
            est=None if self.est is None else self.est.state.copy(),
            mon=None if self.mon is None else self.mon.state.copy(),
            computer=None if self.computer is None else self.computer.snapshot(),
            rng=copy.deepcopy(self.rng.bit_generator.state if rng_state is None
                              else rng_state),
            loop_states=list(self.loop.state_labels))

    def sample(self, t):
        """What the computer does at ``t``, recorded; the command it computes."""
        n, held = self.model.n, self.held
        # 1. sensors
        engine = self.engine
        if engine is None:
            y_true = self.proc.output(t, self.xp, held)
        else:
            y_true = engine.outputs(t, np.concatenate([self.xp, held]), engine.params)
        x_true = y_true[self.i_true]
        reading = measure(x_true[self.sensor_index], self.std, self.quantum, self.rng,
                          None if engine is None else engine.noise(self.rng))
        # 2. the state fed back
        if self.est is not None:
            est_y = self.digital(self.est.block, "output", t, self.est.state,
                                 np.concatenate([reading[self.est.meas], held]))
            x_fb = est_y[:n]
        else:
            x_fb = reading.copy()
        # 3. the controller and 4. the update laws (12)-(13), forward Euler
        yr = self.ref.output(t, [], []) if engine is None else [engine.reference(t)]
        if self.computer is not None:
            status, command = self.computer.step(t, x_fb[self.c_index], yr[:self.n_yr])
            z = self.computer.errors()
            estimates = self.computer.estimates()
        elif engine is not None:
            command, z, estimates = engine.step(t, x_fb, self.a_hat, self.k_hat)
        else:
            u_ctrl = np.concatenate([x_fb, self.a_hat, self.k_hat, yr, self.x_rates])
            c_out = self.ctrl.output(t, [], u_ctrl)
            command = c_out[self.i_uc]
            z = c_out[self.i_z]
            rates = self.adapt.dynamics(t, np.concatenate([self.a_hat, self.k_hat]),
                                        np.concatenate([c_out[self.i_tau], c_out[self.i_om],
                                                        z[-1:]]))
            q = self.model.q
            estimates = (self.a_hat + self.Ts * rates[:q], self.k_hat + self.Ts * rates[q:])
        # 5. hold
        applied = held if self.delay else command
        y = y_true[self.i_y]
        row = [(y, yr[0], y - yr[0]), x_true, y_true[self.i_wvu], applied, self.a_hat,
               self.k_hat, z, reading, x_fb]
        if self.computer is not None:
            row.append((float(status),))
        if self.est is not None:
            cov = est_y[2 * n:2 * n + n * n].reshape(n, n)
            err = x_true - x_fb
            try:
                nees = float(err @ np.linalg.solve(cov, err))
            except np.linalg.LinAlgError:
                nees = math.inf
            row += [x_fb, est_y[n:2 * n], (est_y[2 * n + n * n], nees)]
        det = self.detector
        if det is not None:
            d_y = (est_y if det is self.est else
                   self.digital(det.block, "output", t, det.state,
                                np.concatenate([reading[det.meas], held])))
            row.append(d_y[self.i_det])
        self.rows.append(np.concatenate(row, dtype=float))
        self.states.append(self.xp)
        return reading, command, applied, estimates

    def advance(self, t, t_next, applied):
        """The continuous part over ``[t, t_next]`` under ``applied``, cut at failures."""
        bound = self.solver["state_bound"]
        cuts = [t, *(e for e in self.events if t < e < t_next and not math.isclose(
            e, t_next, rel_tol=0.0, abs_tol=1e-12 * max(1.0, t_next))), t_next]
        for a_, b_ in zip(cuts[:-1], cuts[1:]):
            resp = ct.input_output_response(
                self.proc, [a_, b_], np.column_stack([applied, applied]), self.xp,
                solve_ivp_method=self.solver["method"], solve_ivp_kwargs=self.kwargs,
                ignore_errors=True)
            stopped = (not resp.success or resp.time[-1] < b_ - 1e-12 * max(1.0, b_)
                       or not np.all(np.isfinite(resp.states[:, -1])))
            if not stopped:
                self.xp = np.asarray(resp.states)[:, -1]
                if self.project is not None:  # exact: w was monotone on [a_, b_]
                    self.xp = self.project(b_, self.xp, applied)
            if stopped or np.max(np.abs(self.xp)) > bound:
                x_last = np.asarray(resp.states)[:, -1]
                if not resp.success:
                    why = resp.message
                elif self.deadline is not None and time.perf_counter() > self.deadline:
                    why = f"the time limit of {self.solver['timeout']:g} s was reached"
                elif not np.all(np.isfinite(x_last)):
                    why = "a state became non-finite"
                else:
                    why = f"a state exceeded state_bound = {bound:g}"
                self._stop(f"stopped between t = {a_:.6g} s and {b_:.6g} s", a_, why)

    # -- digital blocks, stops and the record --------------------------------------
    def digital(self, block, method, t, *args):
        """Run an estimator's step; a numerical breakdown stops the run."""
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                value = getattr(block, method)(t, *args)
            if not np.all(np.isfinite(value[:self.model.n] if method == "output"
                                      else value)):
                raise FloatingPointError("its estimate became non-finite")
            return value
        except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
            self._stop(f"stopped at t = {t:.6g} s", t,
                       f"the {block.name} broke down ({exc})", exc)

    def _stop(self, where, t_reached, why, cause=None):
        err = SimulationError(
            f"Sampled-data simulation of {self.loop.name} {where} of "
            f"{self.times[-1]:g} s (Ts = {self.Ts:g}): {why}", t_reached=t_reached,
            solver_message=why, response=self.response(False, why))
        if cause is None:
            raise err
        raise err from cause

    def response(self, success=True, message=None):
        data = (np.array(self.rows).T if self.rows
                else np.zeros((len(self.labels), 0)))
        states = (np.array(self.states).T if self.states
                  else np.zeros((self.process.nstates, 0)))
        resp = ct.TimeResponseData(
            self.times[:data.shape[1]], data, states, None, issiso=False,
            output_labels=self.labels, state_labels=list(self.process.state_labels),
            title=f"Sampled-data response of {self.loop.name}", sysname=self.loop.name,
            success=success, message=message, plot_inputs=False)
        est, mon = self.est, self.mon
        resp.params = dict(Ts=self.Ts, t_final=float(self.times[-1]), delay=self.delay,
                           seed=self.seed, measured=tuple(self.measured),
                           noise_std=self.std.tolist(), quantization=self.quantum.tolist(),
                           method=self.solver["method"],
                           estimator=None if est is None else est.block.name,
                           monitor=None if mon is None else mon.block.name,
                           loop=self.loop.name,
                           computer=_computer_record(None if self.computer is None
                                                     else self.computer.export))
        resp.final = self.final or None
        return resp


class _Stepper:
    """The compiled module of a loop, called once a period by :meth:`_Run.simulate`.

    Used where Python must act at every instant (an estimator or a monitor
    between the periods): the process's outputs at the instant, the
    controller's step (:func:`hysteresis_ftc.codegen.step_source`) and the
    period under the held command (``advance_period``: solve_ivp's RK45
    steps, cut at the failure instants, the memories projected) are the
    module's functions, the held command their argument. The noise is
    drawn in one block from the run's generator at the start, as
    :meth:`_Run.simulate_compiled` draws it: the same stream, and the
    generator's state after the last period's draws kept for a
    continuation.
    """

    def __init__(self, engine, run):
        from ..codegen import clock_now

        f = engine.functions
        self.outputs, self.reference = f["outputs"], f["reference_value"]
        self._step, self._advance = f["controller_step"], f["advance_period"]
        self.params, self.constants = engine.params, engine.constants
        model, step = run.model, engine.step
        names = signal_names(model)[1:]
        self.fb_index = np.array([names.index(q.name) for q in step.inputs],
                                 dtype=np.int64)
        self.q, self.n = model.q, run.process.nstates
        self.u = np.empty(len(step.commands))
        self.z = np.empty(len(step.errors))
        self.est_next = np.empty(len(step.estimates))
        self.events = np.array(run.events, dtype=float)
        timeout = run.solver["timeout"]
        self.solver = np.array([run.solver["rtol"], run.solver["atol"],
                                run.solver["state_bound"],
                                0.0 if timeout is None else clock_now() + timeout])
        self.w = np.zeros(4)
        self.k_meas, self.N = len(run.measured), run.N
        self.draws, self.rng_final, self.k = None, None, 0

    def noise(self, rng):
        """The next instant's standard normal draws (the first call draws all)."""
        if self.draws is None:
            k_meas, N = self.k_meas, self.N
            self.draws = np.empty((N + 1, k_meas))
            self.draws[:N] = rng.standard_normal((N, k_meas))
            self.rng_final = copy.deepcopy(rng.bit_generator.state)
            self.draws[N] = rng.standard_normal(k_meas)
        row = self.draws[self.k]
        self.k += 1
        return row

    def step(self, t, x_fb, a_hat, k_hat):
        """The command, the error coordinates and the estimates one period later."""
        est = np.concatenate([a_hat, k_hat])
        self._step(t, np.ascontiguousarray(x_fb[self.fb_index], dtype=float),
                   self.constants, est, self.u, self.z, self.est_next)
        nxt = self.est_next.copy()
        return self.u.copy(), self.z.copy(), (nxt[:self.q], nxt[self.q:])

    def advance(self, run, t, t_next, xp, applied):
        """The process state at ``t_next``; a stop raises through ``run``."""
        x = np.concatenate([xp, applied]).astype(float)
        if self._advance(t, t_next, x, self.n, self.params, self.events, self.solver,
                         self.w) != 0:
            run.compiled_stop(self.w)
        return x[:self.n].copy()


def _check_options(t_final, Ts, delay, seed, method, rtol, atol, state_bound, timeout):
    """The horizon, the period and the solver's options, checked."""
    t_final = check_real(_CALLER, "t_final", t_final, low=0.0, closed="neither")
    Ts = check_real(_CALLER, "Ts", Ts, low=0.0, closed="neither")
    if Ts > t_final:
        fail(_CALLER, "Ts", f"at most t_final = {t_final!r}", Ts)
    if not isinstance(delay, bool):
        fail(_CALLER, "delay", "True or False", delay, TypeError)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        fail(_CALLER, "seed", "an int or None", seed, TypeError)
    rtol, atol, state_bound, timeout = check_solver_options(
        _CALLER, method, rtol, atol, state_bound, timeout)
    return t_final, Ts, dict(method=method, rtol=rtol, atol=atol,
                             state_bound=state_bound, timeout=timeout)


def _check_computer(computer, loop, Ts):
    """The exported controller of ``loop``, built and loaded (``None`` for none)."""
    if computer is None:
        return None
    from ..codegen import CExport, digital_step

    if not isinstance(computer, CExport):
        fail(_CALLER, "computer", "None or the result of hysteresis_ftc.codegen.export_c",
             computer, TypeError)
    if not math.isclose(computer.Ts, Ts, rel_tol=1e-12):
        fail(_CALLER, "computer", f"a controller exported with Ts = {Ts!r}",
             f"{computer.name} with Ts = {computer.Ts!r}")
    reference = "input" if computer.references else "expression"
    if digital_step(loop, Ts=Ts, reference=reference).fingerprint() != \
            computer.step.fingerprint():
        fail(_CALLER, "computer", f"a controller exported from this loop ({loop.name}: "
             "the same controller, reference, update laws and gains)",
             f"{computer.name} exported from {computer.step.loop}")
    return computer.load()


def _computer_record(computer):
    """What a response records of its computer: name, precision, fingerprint."""
    if computer is None:
        return None
    return (computer.name, computer.precision, computer.step.fingerprint())


def _check_observers(estimator, monitor, Ts, model):
    """The records of the estimator and the monitor (``None`` when absent)."""
    est_info = None if estimator is None else _check_block("estimator", estimator,
                                                           Ts, model)
    mon_info = None if monitor is None else _check_block("monitor", monitor, Ts, model)
    if mon_info is not None and mon_info.factory != "failure_detector":
        fail(_CALLER, "monitor", "a block from sensing.failure_detector", monitor,
             TypeError)
    if (est_info is not None and mon_info is not None
            and est_info.factory == "failure_detector"):
        fail(_CALLER, "monitor", "None when the estimator is itself a "
             "failure_detector", monitor)
    return est_info, mon_info


def _measured(model, est_info, mon_info):
    """The sensors, by state name (``y`` is the sensor of ``x[0]``)."""
    if est_info is not None:
        measured = [_sensor(s) for s in est_info.params["measured"]]
    else:
        measured = signal_names(model)[1:]
    if mon_info is not None:
        measured += [_sensor(s) for s in mon_info.params["measured"]
                     if _sensor(s) not in measured]
    return measured


def _check_resume(resume, seed, initial, settings, loop, t_final, Ts, observers):
    """What ``resume`` carries, checked against this run's settings.

    Returns the recorded final state, the first run's seed and its noise
    generator, restored.
    """
    final = getattr(resume, "final", None)
    if final is None:
        fail(_CALLER, "resume", "a response of simulate_sampled", resume, TypeError)
    if seed is not None or initial is not None:
        fail(_CALLER, "resume", "given without seed and initial (the noise "
             "stream and the states continue)", "a resume with them")
    prev = resume.params
    for key, value in settings.items():
        if prev[key] != value:
            fail(_CALLER, "resume", f"a run with the same {key} ({value!r})", prev[key])
    if final["loop_states"] != list(loop.state_labels):
        fail(_CALLER, "resume", "a run of a loop with the same states", loop.name)
    if final["t"] >= t_final - 0.5 * Ts:
        fail(_CALLER, "t_final", f"after the resume instant {final['t']!r}", t_final)
    for name, block, key in observers:
        size = None if block is None else block.nstates
        have = None if final[key] is None else final[key].size
        if size != have:
            fail(_CALLER, "resume", f"a run with the same {name}", block)
    rng = np.random.default_rng()
    rng.bit_generator.state = final["rng"]
    return final, prev["seed"], rng
