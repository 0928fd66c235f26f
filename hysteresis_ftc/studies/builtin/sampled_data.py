r"""Study: the paper's controller on a computer -- sampling, noise, estimation, diagnosis.

The paper's controller sees the exact state in continuous time, with gains
near 50 (the high-gain function) and ``c = 60``. This study puts it on a
computer (:func:`hysteresis_ftc.sensing.simulate_sampled`): sample period
``Ts`` with zero-order hold through an actuator lag, Gaussian sensor noise,
and three ways of forming the state it feeds back:

``"state"``
    every state measured (with the noise) and fed back as read;
``"estimator"``
    ``y`` measured, the other states estimated by the unscented Kalman
    filter :func:`~hysteresis_ftc.sensing.ukf_estimator`;
``"diagnosis"``
    ``y`` measured, the state estimated by the multiple-model failure
    detector :func:`~hysteresis_ftc.sensing.failure_detector`, whose
    estimate follows the failures it diagnoses.

For each it records the tracking error and the chattering of the command
(its total variation per second) against ``Ts`` and the noise level. The
estimator and the detector model the actuators with Bouc-Wen parameters
*identified* from a recorded run (:func:`~hysteresis_ftc.sensing.identify_bouc_wen`),
whose errors against the truth are reported. :func:`run_detection` runs the
seeded Monte Carlo of the detector on the paper's Cases 1-3 (detection
delay, false alarms).

What it shows (lag 1 ms, measured with this module; ``settle`` 0.5 s):

* **Sample period.** With the paper's gains the loop holds up to
  ``Ts = 8 ms``: ``max |e|`` stays at the design's floor (0.027 in Case 1,
  0.034 in Case 2, Theory, item 4) from 1 to 8 ms, the command's
  chattering grows from about 100/s (4 ms) to 860/s (8 ms). At 10-12 ms
  the loop diverges at about 2.4-2.5 s, *before* any failure: the gain
  :math:`e^{2.5 \arctan t}` is still rising towards 50.8, and with it the
  bandwidth the hold must follow. With sensor noise 1e-2 on the fed-back
  state the limit drops to 6 ms.
* **Noise.** Feeding back noisy states multiplies the noise by the high
  gain: the chattering is about 7e3/s at noise 1e-3 and 7e4/s at 1e-2
  (Ts = 1 ms), proportional to ``1/Ts``. The estimator, measuring ``y``
  only, brings it down to 300-1300/s (Ts = 1-8 ms, both noise levels) at
  about the same tracking error in Case 1.
* **Failures.** After Case 2's stuck actuator the plain estimator's model
  is wrong (it expects ``u_1`` near its command, about -44, while ``u_1``
  delivers +45) and the
  tracking error grows to 0.4 (noise 1e-3) or 1.6 (noise 1e-2); the
  detector's estimate follows the diagnosed failure (confirmed 0.03-0.2 s
  after it) and keeps ``max |e|`` at 0.034-0.067, as with the exact state.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ...declare import check_int, check_real, fail
from ...simulation import SimulationError
from ...systems import paper as _paper
from ..metrics import total_variation

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Callable, Mapping, Sequence

    import control as ct
    import pandas as pd
    from matplotlib.axes import Axes

    from ...failures import Failure

__all__ = ["Result", "DetectionResult", "run", "plot", "run_detection",
           "plot_diagnosis", "largest_workable_period", "CONFIGURATIONS"]

#: The three ways of forming the fed-back state, as the module's docstring
#: describes them: measured, estimated by the UKF, estimated by the
#: multiple-model failure detector.
CONFIGURATIONS = ("state", "estimator", "diagnosis")
_CALLER = "sampled_data.run"


@dataclass(frozen=True)
class Result:
    """What :func:`run` measured.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per run: ``configuration``, ``Ts``, ``noise``, ``status``
        (``"ok"`` or ``"failed"``), ``message``, ``max_abs_e`` and ``rms_e``
        (after ``settle``), ``chattering`` (total variation of the commands
        per second after ``settle``, summed over actuators), ``detections``
        (for ``"diagnosis"``), ``wall_s``.
    workable : pandas.DataFrame
        Per configuration and noise level, the largest ``Ts`` whose run
        succeeded with ``max_abs_e`` at most ``factor`` times that of the
        smallest ``Ts`` (see :func:`largest_workable_period`).
    identification : list of dict
        Per actuator: the identified parameters, the truth, their errors and
        the fit's residual.
    params : dict
        The settings of the study.

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import sampled_data
    >>> result = sampled_data.run(t_final=0.1, settle=0.05, periods=(2e-3,), noise_levels=(0.0,),
    ...                           configurations=["state"])
    >>> isinstance(result, sampled_data.Result), len(result.table), len(result.identification)
    (True, 1, 2)
    """

    table: pd.DataFrame
    workable: pd.DataFrame
    identification: list[dict[str, Any]]
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class DetectionResult:
    """What :func:`run_detection` measured.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per run and actuator: ``case``, ``seed``, ``noise``,
        ``actuator``, ``truth``, ``failed_at``, ``diagnosis``,
        ``detected_at``, ``delay``, ``outcome``, ``status``, ``message``.
    summary : pandas.DataFrame
        Per case and noise level: ``runs``, ``failures``, ``detected``,
        ``missed``, ``false_alarms``, ``false_alarms_per_run``,
        ``false_alarms_per_s`` (per actuator-second of healthy operation),
        ``mean_delay``, ``max_delay``.
    params : dict

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import sampled_data
    >>> result = sampled_data.run_detection(cases=(2,), seeds=(0,), horizon=0.1)
    >>> isinstance(result, sampled_data.DetectionResult), list(result.summary.columns)[:4]
    (True, ['case', 'noise', 'runs', 'failed_runs'])
    """

    table: pd.DataFrame
    summary: pd.DataFrame
    params: dict[str, Any] = field(default_factory=dict)


def _check_sequence(caller, name, values, low):
    if isinstance(values, (int, float)) and not isinstance(values, bool):
        values = (values,)
    if not isinstance(values, (list, tuple)) or not values:
        fail(caller, name, "a non-empty sequence of floats", values, TypeError)
    return tuple(check_real(caller, f"{name}[{i}]", v, low=low,
                            closed="neither" if low == 0.0 and name == "periods"
                            else "both") for i, v in enumerate(values))


def _metrics(resp, settle):
    t = np.asarray(resp.time)
    out = resp.outputs
    keep = t >= settle
    e = np.asarray(out["e"])[keep]
    span = max(t[keep][-1] - t[keep][0], 1e-300) if keep.sum() > 1 else math.nan
    ucs = [lab for lab in resp.output_labels if lab.startswith("uc[")]
    tv = sum(total_variation(np.asarray(out[u])[keep]) for u in ucs)
    return dict(max_abs_e=float(np.max(np.abs(e))) if e.size else math.nan,
                rms_e=float(np.sqrt(np.mean(e ** 2))) if e.size else math.nan,
                chattering=float(tv / span))


def _actuator_models(identification):
    return [dict(mu1=r["mu1"], mu2=r["mu2"], chi1=r["chi1"], chi2=r["chi2"], L=1.0)
            for r in identification]


def _observer(kind, Ts, noise, lag, actuators, x0):
    from ...sensing import failure_detector, ukf_estimator

    model = _paper.model()
    kw = dict(Ts=Ts, lag=lag, measured=("y",), noise_std=noise,
              a=_paper.TRUTH["a"], b=_paper.TRUTH["b"], actuators=actuators,
              x0=x0, P0=np.diag([max(noise, 1e-4) ** 2 * 4, 1.0]))
    if kind == "estimator":
        return ukf_estimator(model, **kw)
    return failure_detector(model, **kw)


def _identify(case, t_final, Ts, lag, noise, seed):
    """Record a run's actuator input and output, and fit each actuator."""
    from ...sensing import identify_bouc_wen, simulate_sampled

    loop = _paper.closed_loop_case(case, lag=lag)
    resp = simulate_sampled(loop, t_final, Ts=Ts)
    truth = _paper.PARAMETERS["actuators"]
    rng = np.random.default_rng(seed)
    rows = []
    for j in range(_paper.model().m):
        w = np.asarray(resp.outputs[f"w[{j}]"])
        v = np.asarray(resp.outputs[f"v[{j}]"])
        v = v + noise * rng.standard_normal(v.size)
        fit = identify_bouc_wen(w, v)
        errors = fit.errors(truth)
        rows.append(dict(actuator=j, mu1=fit.mu1, mu2=fit.mu2, chi1=fit.chi1,
                         chi2=fit.chi2, rms_residual=fit.rms_residual,
                         success=fit.success,
                         **{f"{k}_error": errors[k]["error"] for k in errors},
                         **{f"{k}_truth": errors[k]["truth"] for k in errors}))
    return rows


def largest_workable_period(table: pd.DataFrame, factor: float = 2.0,
                            chattering_factor: float = 10.0) -> pd.DataFrame:
    """Largest ``Ts`` per configuration and noise that still tracks.

    A period is workable when its run succeeded, its ``max_abs_e`` is at
    most ``factor`` times that of the smallest period of the same
    configuration and noise, its ``chattering`` at most
    ``chattering_factor`` times that one's (a command that starts to
    oscillate between samples announces the loss of the loop before the
    tracking error does), and every smaller period is workable too.

    Parameters
    ----------
    table : pandas.DataFrame
        The ``table`` of a :class:`Result` (columns ``configuration``,
        ``noise``, ``Ts``, ``status``, ``max_abs_e``, ``chattering``).
    factor : float, > 1, default=2.0
        Allowed growth of the tracking error over the smallest period's.
    chattering_factor : float, > 1, default=10.0
        Allowed growth of the chattering over the smallest period's.

    Returns
    -------
    pandas.DataFrame
        ``configuration``, ``noise``, ``reference_max_abs_e`` (at the
        smallest period), ``largest_Ts`` (``nan`` if none).

    Examples
    --------
    >>> import pandas as pd
    >>> from hysteresis_ftc.studies.builtin.sampled_data import largest_workable_period
    >>> table = pd.DataFrame({"configuration": ["full state"] * 3, "noise": [0.0] * 3,
    ...                       "Ts": [1e-3, 2e-3, 5e-3], "status": ["ok"] * 3,
    ...                       "max_abs_e": [0.010, 0.015, 0.030], "chattering": [1.0] * 3})
    >>> largest_workable_period(table)["largest_Ts"].tolist()
    [0.002]
    """
    import pandas as pd

    rows = []
    for (conf, noise), group in table.groupby(["configuration", "noise"], sort=False):
        g = group.sort_values("Ts")
        ok = g[g["status"] == "ok"]
        ref = float(ok["max_abs_e"].iloc[0]) if not ok.empty else math.nan
        ref_chat = (float(ok["chattering"].iloc[0]) if not ok.empty
                    and "chattering" in ok else math.nan)
        largest = math.nan
        for _, row in g.iterrows():
            good = (row["status"] == "ok" and row["max_abs_e"] <= factor * ref
                    and not (row.get("chattering", 0.0) > chattering_factor * ref_chat))
            if not good:
                break
            largest = float(row["Ts"])
        rows.append(dict(configuration=conf, noise=noise, reference_max_abs_e=ref,
                         largest_Ts=largest))
    return pd.DataFrame(rows)


def run(*, case: int = 1, t_final: float = 2.0,
        periods: Sequence[float] = (5e-4, 1e-3, 2e-3, 5e-3),
        noise_levels: Sequence[float] = (0.0, 1e-3, 1e-2),
        configurations: str | Sequence[str] = CONFIGURATIONS, lag: float = 1e-3,
        settle: float = 0.5, seed: int = 0, identification_noise: float = 0.0,
        factor: float = 2.0, state_bound: float = 1e4, timeout: float = 120.0,
        log: Callable[[str], object] | None = None) -> Result:
    """Tracking and chattering of the sampled paper loop against ``Ts`` and noise.

    Parameters
    ----------
    case : {1, 2, 3}, default=1
        The paper's case (failures as in Section 5).
    t_final : float, > 0, default=2.0
        Horizon of each run in seconds.
    periods : sequence of float, > 0
        Sample periods ``Ts`` to sweep.
    noise_levels : sequence of float, >= 0
        Standard deviations of the sensor noise (the same on every measured
        signal).
    configurations : sequence of {"state", "estimator", "diagnosis"}
        What the controller is fed (see the module notes).
    lag : float, > 0, default=1e-3
        Actuator lag time constant (the physical bandwidth behind the hold).
    settle : float, >= 0, default=0.5
        Metrics are taken after this time (the initial transient from
        ``x0 = [0.3, 0]`` is left out).
    seed : int, default=0
        Seed of the sensor noise of every run (and of the identification
        noise).
    identification_noise : float, >= 0, default=0.0
        Noise added to the recorded actuator output before the fit.
    factor : float, > 1, default=2.0
        Tolerance of :func:`largest_workable_period`.
    state_bound : float, > 0, default=1e4
        A run whose plant or actuator state exceeds it is stopped and
        recorded as failed (the loop has lost the reference: the paper's
        commands stay below a few hundred).
    timeout : float, > 0, default=120.0
        Wall-clock limit of one run in seconds (a run that diverges slowly
        makes the solver crawl).
    log : callable, optional
        Called with one line per run (``print`` for progress).

    Returns
    -------
    Result
        A failed run is recorded (status and message) and the sweep goes on.

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import sampled_data
    >>> result = sampled_data.run(t_final=0.1, settle=0.05, periods=(1e-3, 2e-3),
    ...                           noise_levels=(0.0,), configurations=["state"])
    >>> result.table[["Ts", "status"]].values.tolist()
    [[0.001, 'ok'], [0.002, 'ok']]
    >>> result.workable["largest_Ts"].tolist()
    [0.002]
    """
    import pandas as pd

    from ...sensing import detection_report, simulate_sampled

    if case not in _paper.CASES:
        fail(_CALLER, "case", f"one of {sorted(_paper.CASES)}", case)
    t_final = check_real(_CALLER, "t_final", t_final, low=0.0, closed="neither")
    periods = _check_sequence(_CALLER, "periods", periods, 0.0)
    noise_levels = _check_sequence(_CALLER, "noise_levels", noise_levels, 0.0)
    if isinstance(configurations, str):
        configurations = (configurations,)
    for c in configurations:
        if c not in CONFIGURATIONS:
            fail(_CALLER, "configurations", f"names among {list(CONFIGURATIONS)}",
                 configurations)
    lag = check_real(_CALLER, "lag", lag, low=0.0, closed="neither")
    settle = check_real(_CALLER, "settle", settle, low=0.0)
    seed = check_int(_CALLER, "seed", seed, low=0)
    identification_noise = check_real(_CALLER, "identification_noise",
                                      identification_noise, low=0.0)
    factor = check_real(_CALLER, "factor", factor, low=1.0, closed="neither")
    state_bound = check_real(_CALLER, "state_bound", state_bound, low=0.0,
                             closed="neither")
    timeout = check_real(_CALLER, "timeout", timeout, low=0.0, closed="neither")
    if settle >= t_final:
        fail(_CALLER, "settle", f"less than t_final = {t_final!r}", settle)

    # the actuators are identified from a healthy (Case 1) recording at the
    # smallest period, then modelled by the estimator and the detector
    identification = _identify(1, t_final, min(periods), lag, identification_noise,
                               seed)
    actuators = _actuator_models(identification)
    failures = _paper.failures(case)
    x0 = _paper.PARAMETERS["x0"]
    rows = []
    for conf in configurations:
        for noise in noise_levels:
            for Ts in sorted(periods):
                loop = _paper.closed_loop_case(case, lag=lag)
                start = time.perf_counter()
                row = dict(configuration=conf, Ts=Ts, noise=noise, status="ok",
                           message="", detections="")
                try:
                    estimator = (None if conf == "state" else
                                 _observer(conf, Ts, noise, lag, actuators, x0))
                    resp = simulate_sampled(loop, t_final, Ts=Ts, noise_std=noise,
                                            seed=seed, estimator=estimator,
                                            state_bound=state_bound, timeout=timeout)
                    row.update(_metrics(resp, settle))
                    if conf == "diagnosis":
                        rep = detection_report(resp, failures)
                        row["detections"] = "; ".join(
                            f"u{a['actuator'] + 1} {a['diagnosis']} at "
                            f"{a['detected_at']:.3f} s" for a in rep["actuators"]
                            if a["diagnosis"] != "healthy")
                except (SimulationError, np.linalg.LinAlgError, ValueError,
                        FloatingPointError, RuntimeError) as exc:
                    row.update(status="failed", message=str(exc).splitlines()[0],
                               max_abs_e=math.nan, rms_e=math.nan,
                               chattering=math.nan)
                row["wall_s"] = time.perf_counter() - start
                rows.append(row)
                if log is not None:
                    log(f"{conf:9s} Ts={Ts:.1e} noise={noise:.0e}: {row['status']}, "
                        f"max|e|={row['max_abs_e']:.3e}, chattering="
                        f"{row['chattering']:.3g}/s {row['detections']} "
                        f"[{row['wall_s']:.1f} s]")
    table = pd.DataFrame(rows)
    return Result(table=table, workable=largest_workable_period(table, factor),
                  identification=identification,
                  params=dict(case=case, t_final=t_final, periods=list(periods),
                              noise_levels=list(noise_levels),
                              configurations=list(configurations), lag=lag,
                              settle=settle, seed=seed, factor=factor,
                              identification_noise=identification_noise,
                              state_bound=state_bound, timeout=timeout,
                              measured="y (estimator, diagnosis); x (state)"))


def plot(result: Result, ax: Axes | Sequence[Axes] | None = None) -> list[Axes]:
    """Tracking error and chattering against ``Ts``, one line per configuration and noise.

    Parameters
    ----------
    result : Result
    ax : matplotlib Axes or sequence of 2 Axes, optional
        One Axes gets the tracking error only; two get the tracking error
        and the chattering. New axes are made when omitted.

    Returns
    -------
    list of matplotlib Axes

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from hysteresis_ftc.studies.builtin import sampled_data
    >>> result = sampled_data.run(t_final=0.1, settle=0.05, periods=(1e-3, 2e-3),
    ...                           noise_levels=(0.0,), configurations=["state"])
    >>> [ax.get_xlabel() for ax in sampled_data.plot(result)]
    ['sample period $T_s$ [s]', 'sample period $T_s$ [s]']
    """
    import matplotlib.pyplot as plt

    if ax is None:
        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        axes = list(axes)
    elif hasattr(ax, "plot"):
        axes = [ax]
    else:
        axes = list(ax)
        if len(axes) not in (1, 2):
            fail("sampled_data.plot", "ax", "an Axes or a sequence of 2 Axes", ax)
    table = result.table
    styles = {"state": "-", "estimator": "--", "diagnosis": ":"}
    for (conf, noise), g in table.groupby(["configuration", "noise"], sort=False):
        g = g[g["status"] == "ok"].sort_values("Ts")
        label = f"{conf}, noise {noise:g}"
        axes[0].loglog(g["Ts"], g["max_abs_e"], styles.get(conf, "-"), marker="o",
                       label=label)
        if len(axes) > 1:
            axes[1].loglog(g["Ts"], g["chattering"], styles.get(conf, "-"),
                           marker="o", label=label)
    axes[0].set_xlabel("sample period $T_s$ [s]")
    axes[0].set_ylabel(f"max $|e|$ after {result.params.get('settle', 0):g} s")
    axes[0].set_title(f"Case {result.params.get('case', '?')}: tracking error")
    axes[0].grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize="small")
    if len(axes) > 1:
        axes[1].set_xlabel("sample period $T_s$ [s]")
        axes[1].set_ylabel("total variation of $u_c$ per second")
        axes[1].set_title("chattering of the command")
        axes[1].grid(True, which="both", alpha=0.3)
    return axes


_HORIZON = {1: 3.0, 2: 3.5, 3: 7.0}


def run_detection(*, cases: Sequence[int] = (1, 2, 3), seeds: Sequence[int] = (0, 1, 2),
                  noise_levels: Sequence[float] = (1e-3,), Ts: float = 2e-3,
                  lag: float = 1e-3, horizon: dict[int, float] | float | None = None,
                  split: float | None = None,
                  detector_options: Mapping[str, Any] | None = None,
                  log: Callable[[str], object] | None = None) -> DetectionResult:
    """Seeded Monte Carlo of the failure detector on the paper's cases.

    The detector (:func:`~hysteresis_ftc.sensing.failure_detector`, ``y``
    measured) feeds the controller; each run is scored with
    :func:`~hysteresis_ftc.sensing.detection_report`. The paper's three
    cases coincide until the first failure (3 s), so for each seed and
    noise level the common history is simulated once, up to ``split``, and
    each case continues from it (``simulate_sampled(..., resume=...)``):
    every run is exactly the run of its case from ``t = 0`` with that seed.

    Parameters
    ----------
    cases : sequence of {1, 2, 3}
    seeds : sequence of int
        Seeds of the sensor noise, one run of each case each.
    noise_levels : sequence of float, >= 0
        Standard deviations of the noise on ``y``.
    Ts : float, > 0, default=2e-3
    lag : float, > 0, default=1e-3
    horizon : dict or float, optional
        End time per case; by default 3 s (Case 1), 3.5 s (Case 2, failure at
        3 s) and 7 s (Case 3, failures at 3 s and 6 s).
    split : float, optional
        End of the shared history; by default 0.1 s before the first failure
        (and before the shortest horizon).
    detector_options : dict, optional
        Keywords for :func:`~hysteresis_ftc.sensing.failure_detector`.
    log : callable, optional
        Called with one line per run.

    Returns
    -------
    DetectionResult

    Examples
    --------
    >>> from hysteresis_ftc.studies.builtin import sampled_data
    >>> result = sampled_data.run_detection(cases=(2,), seeds=(0,), horizon=0.1)  # no failure yet
    >>> result.table[["actuator", "truth", "outcome"]].values.tolist()
    [[0, 'healthy', 'quiet'], [1, 'healthy', 'quiet']]
    """
    import pandas as pd

    from ...sensing import detection_report, failure_detector, simulate_sampled

    caller = "sampled_data.run_detection"
    Ts = check_real(caller, "Ts", Ts, low=0.0, closed="neither")
    lag = check_real(caller, "lag", lag, low=0.0, closed="neither")
    if isinstance(cases, int) or not cases or any(c not in _paper.CASES for c in cases):
        fail(caller, "cases", f"a sequence of cases among {sorted(_paper.CASES)}", cases)
    noise_levels = _check_sequence(caller, "noise_levels", noise_levels, 0.0)
    options = dict(detector_options or {})

    def end(case):
        if isinstance(horizon, dict):
            return float(horizon.get(case, _HORIZON[case]))
        return float(horizon) if horizon is not None else _HORIZON[case]

    first = min([f.at for c in cases for f in _paper.failures(c) if f is not None]
                + [min(end(c) for c in cases)])
    if split is None:
        split = max(Ts, first - 0.1)
    split = check_real(caller, "split", split, low=0.0, closed="neither")
    if split > first:
        fail(caller, "split", f"at most the first failure or horizon, {first!r}", split)

    rows: list[dict[str, Any]] = []
    for noise in noise_levels:
        for seed in seeds:
            det = failure_detector(
                _paper.model(), Ts=Ts, lag=lag, measured=("y",), noise_std=noise,
                a=_paper.TRUTH["a"], b=_paper.TRUTH["b"],
                actuators=_paper.PARAMETERS["actuators"], x0=_paper.PARAMETERS["x0"],
                P0=np.diag([max(noise, 1e-4) ** 2 * 4, 1.0]), **options)
            start = time.perf_counter()
            try:
                head = simulate_sampled(_paper.closed_loop_case(1, lag=lag), split,
                                        Ts=Ts, noise_std=noise, seed=seed,
                                        estimator=det)
                head_error = None
            except (SimulationError, np.linalg.LinAlgError, ValueError) as exc:
                head, head_error = None, str(exc).splitlines()[0]
            for case in cases:
                base = dict(case=case, seed=seed, noise=noise)
                failures = _paper.failures(case)
                try:
                    if head is None:
                        raise RuntimeError(head_error)
                    resp = (head if end(case) <= split + 0.5 * Ts else
                            simulate_sampled(_paper.closed_loop_case(case, lag=lag),
                                             end(case), Ts=Ts, noise_std=noise,
                                             estimator=det, resume=head))
                    rep = detection_report(resp, failures, t_start=0.0)
                    for a in rep["actuators"]:
                        rows.append(dict(base, **a, status="ok", message="",
                                         healthy_s=rep["monitored_healthy_s"]))
                except (SimulationError, np.linalg.LinAlgError, ValueError,
                        RuntimeError) as exc:
                    rows.append(dict(base, actuator=-1, status="failed",
                                     message=str(exc).splitlines()[0]))
                if log is not None:
                    done = [r for r in rows if r["case"] == case and r["seed"] == seed
                            and r["noise"] == noise]
                    log(f"case {case} noise {noise:g} seed {seed}: " + ", ".join(
                        f"u{r['actuator'] + 1} {r.get('outcome', r['status'])}"
                        + (f" ({r['delay'] * 1e3:.0f} ms)" if
                           r.get("outcome") == "detected" else "") for r in done)
                        + f" [{time.perf_counter() - start:.1f} s]")
    table = pd.DataFrame(rows)
    summary = []
    for (case, noise), g in table.groupby(["case", "noise"]):
        ok = g[g["status"] == "ok"]
        runs = ok[["seed"]].drop_duplicates().shape[0]
        fails = ok[ok["truth"] != "healthy"]
        delays = ok.loc[ok["outcome"] == "detected", "delay"]
        false_alarms = int(ok["outcome"].isin(["false alarm", "wrong kind"]).sum())
        healthy_s = float(ok.drop_duplicates("seed")["healthy_s"].sum()) if runs else 0.0
        summary.append(dict(
            case=case, noise=noise, runs=runs,
            failed_runs=int(g.loc[g["status"] == "failed", "seed"].nunique()),
            failures=len(fails), detected=int((fails["outcome"] == "detected").sum()),
            missed=int(fails["outcome"].isin(["missed", "wrong kind"]).sum()),
            false_alarms=false_alarms,
            false_alarms_per_run=false_alarms / runs if runs else math.nan,
            false_alarms_per_s=false_alarms / healthy_s if healthy_s else math.nan,
            mean_delay=float(delays.mean()) if len(delays) else math.nan,
            max_delay=float(delays.max()) if len(delays) else math.nan))
    return DetectionResult(table=table, summary=pd.DataFrame(summary),
                           params=dict(cases=list(cases), seeds=list(seeds),
                                       noise_levels=list(noise_levels), Ts=Ts,
                                       lag=lag, split=split, horizon={
                                           c: end(c) for c in cases},
                                       detector_options=options))


def plot_diagnosis(response: ct.TimeResponseData,
                   failures: Sequence[Failure | None] | None = None,
                   ax: Axes | None = None) -> Axes:
    """The detector's hypothesis probabilities over time, with its decisions.

    Parameters
    ----------
    response : control.TimeResponseData
        From :func:`~hysteresis_ftc.sensing.simulate_sampled` with a
        :func:`~hysteresis_ftc.sensing.failure_detector`.
    failures : sequence of m failures, optional
        The truth, drawn as grey vertical lines at the failure instants.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from hysteresis_ftc.sensing import failure_detector, simulate_sampled
    >>> from hysteresis_ftc.studies.builtin.sampled_data import plot_diagnosis
    >>> from hysteresis_ftc.systems import paper
    >>> detector = failure_detector(paper.model(), Ts=2e-3, lag=1e-3, noise_std=1e-3,
    ...                             a=paper.TRUTH["a"], b=paper.TRUTH["b"])
    >>> response = simulate_sampled(paper.closed_loop_case(2, lag=1e-3), 0.05, Ts=2e-3,
    ...                             noise_std=1e-3, seed=0, monitor=detector)
    >>> plot_diagnosis(response, paper.failures(2)).get_ylabel()
    'hypothesis probability'
    """
    import matplotlib.pyplot as plt

    if ax is None:
        ax = plt.figure(figsize=(7, 3.5)).add_subplot()
    t, out = response.time, response.outputs
    labels = response.output_labels
    if "p_base" not in labels:
        fail("plot_diagnosis", "response", "a response with a failure_detector's "
             "outputs (p_base, p_stuck[j], ...)", response.title)
    ax.plot(t, out["p_base"], color="k", lw=1, label="no (further) failure")
    m = sum(lab.startswith("p_stuck[") for lab in labels)
    for j in range(m):
        line, = ax.plot(t, out[f"p_stuck[{j}]"], label=f"$u_{j + 1}$ stuck")
        ax.plot(t, out[f"p_partial[{j}]"], "--", color=line.get_color(),
                label=f"$u_{j + 1}$ partial loss")
        at = np.asarray(out[f"detected_at[{j}]"])[-1]
        if np.isfinite(at):
            ax.axvline(at, color=line.get_color(), lw=2, alpha=0.5)
    for f in failures or ():
        if f is not None:
            ax.axvline(f.at, color="grey", ls=":", lw=1)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("hypothesis probability")
    ax.legend(loc="center left", fontsize="small")
    ax.grid(True, alpha=0.3)
    return ax
