"""Sampled-data simulation: a digital controller around the continuous plant."""

from __future__ import annotations

import copy
import math
import time

import control as ct
import numpy as np

from .._initial_state import initial_state
from .._meta import block_info
from .._simulate import SimulationError, check_solver_options, event_times
from .._validation import check_real, fail
from ._discrete import signal_names
from ._noise import check_levels, measure
from ._process import actuated_plant, flat_process, loop_blocks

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
    if info is None or info["factory"] not in _ESTIMATORS:
        fail(_CALLER, name, "a block from sensing.ukf_estimator or "
             "sensing.failure_detector", block, TypeError)
    p = info["params"]
    if not math.isclose(p["Ts"], Ts, rel_tol=1e-12):
        fail(_CALLER, name, f"a block with the same sample period Ts = {Ts!r}",
             f"{block.name} with Ts = {p['Ts']!r}")
    if p["model"] is not model:
        fail(_CALLER, name, "a block built for the loop's model", block)
    return info


def simulate_sampled(loop, t_final, *, Ts, noise_std=0.0, quantization=0.0,
                     delay=False, seed=None, estimator=None, monitor=None,
                     initial=None, method="RK45", rtol=1e-5, atol=1e-8,
                     state_bound=1e8, timeout=300.0, fast=True, resume=None):
    """Simulate ``loop`` with its controller run digitally at period ``Ts``.

    The continuous part -- the loop's own plant, lag, Bouc-Wen actuator and
    failure switch blocks, wired again by :func:`actuated_plant` -- is
    integrated with ``control.input_output_response`` from one sampling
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
        ``scipy.integrate.solve_ivp`` method between samples. Each held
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
        Integrate :func:`flat_process` (the same equations evaluated block
        by block, several times faster) instead of the interconnection.
    resume : control.TimeResponseData, optional
        A response of this function to continue from its last instant, with
        every internal state (plant, actuators, estimates, held command,
        estimator and monitor states, the noise generator) restored; the
        continuation is then identical to one longer run. ``loop`` may have
        other failures (after the resume instant), which lets several
        scenarios share a common history. ``t_final`` is then the absolute
        end time; ``seed`` and ``initial`` must be left out, and the sensor
        settings, ``Ts``, ``delay`` and the estimator and monitor must match
        the first run's.

    Returns
    -------
    control.TimeResponseData
        At the sampling instants ``t_k``: ``y``, ``y_r``, ``e``, ``x[i]``,
        ``xi[i]``, ``w[j]``, ``v[j]``, ``u[j]`` (true signals), ``uc[j]``
        (the command held on ``[t_k, t_k+1)``), ``a_hat[i]``, ``k_hat[i]``,
        ``z[i]``, ``meas[k]`` (the readings, in the order of
        ``response.params["measured"]``, where ``y`` appears as ``x[0]``),
        ``x_fb[i]`` (the state fed back); with an estimator also ``x_hat[i]``, ``x_std[i]``, ``nis`` and
        ``nees`` (the normalised estimation error squared of the true
        state); with a detector its diagnosis signals (see
        :func:`failure_detector`). ``response.params`` records the settings
        and ``response.final`` the internal state at the last instant (for
        ``resume``).

    Raises
    ------
    hysteresis_ftc.SimulationError
        When the integration fails or a state exceeds ``state_bound``; it
        carries the response up to the last instant reached.
    """
    model, blocks = loop_blocks(_CALLER, loop)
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
    rho, nz, q, m, n = model.rho, model.nz, model.q, model.m, model.n

    est_info = None if estimator is None else _check_block("estimator", estimator,
                                                           Ts, model)
    mon_info = None if monitor is None else _check_block("monitor", monitor, Ts, model)
    if mon_info is not None and mon_info["factory"] != "failure_detector":
        fail(_CALLER, "monitor", "a block from sensing.failure_detector", monitor,
             TypeError)
    if (est_info is not None and mon_info is not None
            and est_info["factory"] == "failure_detector"):
        fail(_CALLER, "monitor", "None when the estimator is itself a "
             "failure_detector", monitor)
    # the sensors, by state name (y is the sensor of x[0])
    if est_info is not None:
        measured = [_sensor(s) for s in est_info["params"]["measured"]]
    else:
        measured = signal_names(model)[1:]
    if mon_info is not None:
        measured += [_sensor(s) for s in mon_info["params"]["measured"]
                     if _sensor(s) not in measured]
    names = signal_names(model)
    sensor_index = np.array([names.index(s) - 1 for s in measured])
    std = _per_signal("noise_std", noise_std, measured)
    quantum = _per_signal("quantization", quantization, measured)
    if resume is not None:
        final = getattr(resume, "final", None)
        if final is None:
            fail(_CALLER, "resume", "a response of simulate_sampled", resume, TypeError)
        if seed is not None or initial is not None:
            fail(_CALLER, "resume", "given without seed and initial (the noise "
                 "stream and the states continue)", "a resume with them")
        prev = resume.params
        mine = dict(Ts=Ts, delay=delay, measured=tuple(measured), noise_std=std.tolist(),
                    quantization=quantum.tolist())
        for key, value in mine.items():
            if prev[key] != value:
                fail(_CALLER, "resume", f"a run with the same {key} ({value!r})",
                     prev[key])
        if final["loop_states"] != list(loop.state_labels):
            fail(_CALLER, "resume", "a run of a loop with the same states", loop.name)
        if final["t"] >= t_final - 0.5 * Ts:
            fail(_CALLER, "t_final", f"after the resume instant {final['t']!r}",
                 t_final)
        for name, block, key in (("estimator", estimator, "est"),
                                 ("monitor", monitor, "mon")):
            size = None if block is None else block.nstates
            have = None if final[key] is None else final[key].size
            if size != have:
                fail(_CALLER, "resume", f"a run with the same {name}", block)
        seed = prev["seed"]
        rng = np.random.default_rng()
        rng.bit_generator.state = final["rng"]
    else:
        rng = np.random.default_rng(seed)

    # -- the continuous part and the digital blocks -------------------------
    process = actuated_plant(loop)
    proc = flat_process(process) if fast else process
    ctrl, adapt, ref = blocks["controller"], blocks["adaptation"], blocks["reference"]
    ctrl_out = {lab: i for i, lab in enumerate(ctrl.output_labels)}
    i_uc = [ctrl_out[f"uc[{j}]"] for j in range(m)]
    i_z = [ctrl_out[f"z[{i}]"] for i in range(rho)]
    i_tau = [ctrl_out[f"tau[{i}]"] for i in range(q)]
    i_om = [ctrl_out[f"omega[{i}]"] for i in range(m + 1)]
    n_rates = rho + nz + q + m + 1

    x_loop = initial_state(loop, initial)
    loop_index = {lab: i for i, lab in enumerate(loop.state_labels)}
    xp = x_loop[[loop_index[lab] for lab in process.state_labels]]
    xa = x_loop[[loop_index[f"{adapt.name}_{lab}"] for lab in adapt.state_labels]]
    a_hat, k_hat = xa[:q].copy(), xa[q:].copy()

    def sub_index(info):
        return [measured.index(_sensor(s)) for s in info["params"]["measured"]]

    s_est = None if est_info is None else est_info["x0"].copy()
    s_mon = None if mon_info is None else mon_info["x0"].copy()
    k0 = 0
    if resume is not None:
        xp, a_hat, k_hat = (final["xp"].copy(), final["a_hat"].copy(),
                            final["k_hat"].copy())
        s_est = None if s_est is None else final["est"].copy()
        s_mon = None if s_mon is None else final["mon"].copy()
        k0 = final["k"]
    est_meas = None if est_info is None else sub_index(est_info)
    mon_meas = None if mon_info is None else sub_index(mon_info)
    detector = next((b for b, i in ((estimator, est_info), (monitor, mon_info))
                     if i is not None and i["factory"] == "failure_detector"), None)
    det_labels = ([] if detector is None else
                  [lab for lab in detector.output_labels
                   if not lab.startswith(("x_hat[", "x_std[", "cov["))])

    # -- the time grid ------------------------------------------------------
    k_end = max(k0 + 1, int(round(t_final / Ts)))
    N = k_end - k0
    times = Ts * np.arange(k0, k_end + 1)
    events = [e for e in event_times(loop) if times[0] < e < times[-1]]
    deadline = None if timeout is None else time.perf_counter() + timeout

    def escaped(t, y):
        return state_bound - np.max(np.abs(y))
    escaped.terminal = True

    def overtime(t, y):
        return deadline - time.perf_counter()
    overtime.terminal = True

    kwargs = dict(rtol=rtol, atol=atol,
                  events=[escaped] + ([overtime] if deadline is not None else []))

    labels = (["y", "y_r", "e"] + [f"x[{i}]" for i in range(rho)]
              + [f"xi[{i}]" for i in range(nz)] + [f"w[{j}]" for j in range(m)]
              + [f"v[{j}]" for j in range(m)] + [f"u[{j}]" for j in range(m)]
              + [f"uc[{j}]" for j in range(m)] + [f"a_hat[{i}]" for i in range(q)]
              + [f"k_hat[{i}]" for i in range(m + 1)] + [f"z[{i}]" for i in range(rho)]
              + [f"meas[{i}]" for i in range(len(measured))]
              + [f"x_fb[{i}]" for i in range(n)])
    if est_info is not None:
        labels += ([f"x_hat[{i}]" for i in range(n)] + [f"x_std[{i}]" for i in range(n)]
                   + ["nis", "nees"])
    labels += det_labels
    rows = []
    held = np.zeros(m) if resume is None else final["held"].copy()
    # held: the last command computed (with delay: the next one to hold)
    final_state = {}
    proc_out = {lab: i for i, lab in enumerate(proc.output_labels)}
    i_true = [proc_out[f"x[{i}]"] for i in range(rho)] + [
        proc_out[f"xi[{i}]"] for i in range(nz)]
    x_rates = [0.0] * n_rates

    def response(k_reached, success=True, message=None):
        data = np.array(rows).T if rows else np.zeros((len(labels), 0))
        resp = ct.TimeResponseData(
            times[:data.shape[1]], data, None, None, issiso=False,
            output_labels=labels, title=f"Sampled-data response of {loop.name}",
            sysname=loop.name, success=success, message=message, plot_inputs=False)
        resp.params = dict(Ts=Ts, t_final=float(times[-1]), delay=delay, seed=seed,
                           measured=tuple(measured), noise_std=std.tolist(),
                           quantization=quantum.tolist(), method=method,
                           estimator=None if estimator is None else estimator.name,
                           monitor=None if monitor is None else monitor.name,
                           loop=loop.name)
        resp.final = final_state or None
        return resp

    def digital(block, method, t, k, *args):
        """Run an estimator's step; a numerical breakdown stops the run."""
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                value = getattr(block, method)(t, *args)
            if not np.all(np.isfinite(value[:n] if method == "output" else value)):
                raise FloatingPointError("its estimate became non-finite")
            return value
        except (np.linalg.LinAlgError, ValueError, FloatingPointError) as exc:
            why = f"the {block.name} broke down ({exc})"
            raise SimulationError(
                f"Sampled-data simulation of {loop.name} stopped at t = {t:.6g} s of "
                f"{times[-1]:g} s (Ts = {Ts:g}): {why}", t_reached=t,
                solver_message=why, response=response(k, False, why)) from exc

    for k in range(N + 1):
        t = float(times[k])
        if k == N:  # what a continuation starts from
            final_state.update(
                t=t, k=k0 + k, xp=xp.copy(), a_hat=a_hat.copy(), k_hat=k_hat.copy(),
                held=held.copy(), est=None if s_est is None else s_est.copy(),
                mon=None if s_mon is None else s_mon.copy(),
                rng=copy.deepcopy(rng.bit_generator.state),
                loop_states=list(loop.state_labels))
        # 1. sensors
        y_true = proc.output(t, xp, held)
        x_true = y_true[i_true]
        clean = x_true[sensor_index]
        reading = measure(clean, std, quantum, rng)
        # 2. the state fed back
        if est_info is not None:
            u_est = np.concatenate([reading[est_meas], held])
            est_y = digital(estimator, "output", t, k, s_est, u_est)
            x_fb = est_y[:n]
        else:
            x_fb = reading.copy()
        # 3. the controller
        yr = ref.output(t, [], [])
        u_ctrl = np.concatenate([x_fb, a_hat, k_hat, yr, x_rates])
        c_out = ctrl.output(t, [], u_ctrl)
        command = c_out[i_uc]
        z = c_out[i_z]
        # 4. update laws (12)-(13), forward Euler
        rates = adapt.dynamics(t, np.concatenate([a_hat, k_hat]),
                               np.concatenate([c_out[i_tau], c_out[i_om], z[-1:]]))
        # 5. hold
        applied = held if delay else command
        # the estimator and the monitor learn the command held on [t_k, t_k+1)
        row = [y_true[proc_out["y"]], yr[0], y_true[proc_out["y"]] - yr[0],
               *x_true, *(y_true[proc_out[f"w[{j}]"]] for j in range(m)),
               *(y_true[proc_out[f"v[{j}]"]] for j in range(m)),
               *(y_true[proc_out[f"u[{j}]"]] for j in range(m)),
               *applied, *a_hat, *k_hat, *z, *reading, *x_fb]
        if est_info is not None:
            cov = est_y[2 * n:2 * n + n * n].reshape(n, n)
            err = x_true - x_fb
            try:
                nees = float(err @ np.linalg.solve(cov, err))
            except np.linalg.LinAlgError:
                nees = math.inf
            row += [*x_fb, *est_y[n:2 * n], est_y[2 * n + n * n], nees]
        if detector is not None:
            d_state, d_meas = ((s_est, est_meas) if detector is estimator
                               else (s_mon, mon_meas))
            d_y = (est_y if detector is estimator else
                   digital(detector, "output", t, k, d_state,
                           np.concatenate([reading[d_meas], held])))
            d_out = dict(zip(detector.output_labels, d_y))
            row += [d_out[lab] for lab in det_labels]
        rows.append(row)
        if k == N:
            break
        if est_info is not None:
            s_est = digital(estimator, "dynamics", t, k, s_est,
                            np.concatenate([reading[est_meas], applied]))
        if mon_info is not None:
            s_mon = digital(monitor, "dynamics", t, k, s_mon,
                            np.concatenate([reading[mon_meas], applied]))
        a_hat = a_hat + Ts * rates[:q]
        k_hat = k_hat + Ts * rates[q:]
        # the continuous part over [t_k, t_k+1], cut at failure instants
        t_next = float(times[k + 1])
        cuts = [t, *(e for e in events if t < e < t_next and not math.isclose(
            e, t_next, rel_tol=0.0, abs_tol=1e-12 * max(1.0, t_next))), t_next]
        for a_, b_ in zip(cuts[:-1], cuts[1:]):
            resp = ct.input_output_response(
                proc, [a_, b_], np.column_stack([applied, applied]), xp,
                solve_ivp_method=method, solve_ivp_kwargs=kwargs, ignore_errors=True)
            stopped = (not resp.success or resp.time[-1] < b_ - 1e-12 * max(1.0, b_)
                       or not np.all(np.isfinite(resp.states[:, -1])))
            if not stopped:
                xp = np.asarray(resp.states)[:, -1]
            if stopped or np.max(np.abs(xp)) > state_bound:
                x_last = np.asarray(resp.states)[:, -1]
                if not resp.success:
                    why = resp.message
                elif deadline is not None and time.perf_counter() > deadline:
                    why = f"the time limit of {timeout:g} s was reached"
                elif not np.all(np.isfinite(x_last)):
                    why = "a state became non-finite"
                else:
                    why = f"a state exceeded state_bound = {state_bound:g}"
                raise SimulationError(
                    f"Sampled-data simulation of {loop.name} stopped between t = "
                    f"{a_:.6g} s and {b_:.6g} s of {times[-1]:g} s (Ts = {Ts:g}): "
                    f"{why}", t_reached=a_, solver_message=why,
                    response=response(k, False, why))
        held = command
        if deadline is not None and time.perf_counter() > deadline:
            why = f"the time limit of {timeout:g} s was reached"
            raise SimulationError(
                f"Sampled-data simulation of {loop.name} stopped at t = {t_next:.6g} s"
                f" of {times[-1]:g} s (Ts = {Ts:g}): {why}", t_reached=t_next,
                solver_message=why, response=response(k, False, why))
    return response(N)
