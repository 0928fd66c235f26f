"""SUNDIALS CVODE as a driver of :func:`~hysteresis_ftc.simulate`.

CVODE (the variable-order BDF solver of SUNDIALS, here through
scikit-sundae, the ``fast`` extra) steps in C and calls back only for the
right-hand side and the Jacobian. On the loop's generated numba functions,
one segment between two failure instants is one call that returns the
states at every output time: no Python runs per solver step. That is the
*fast* mode. Where scikit-sundae's SUNDIALS libraries can be found, the
fast mode drives them from compiled code (:mod:`._sundials`): CVODE calls
the loop's ``cvode_rhs_c`` and ``cvode_jac_c`` as C functions and a
compiled loop calls CVODE for each output time, the same steps as
scikit-sundae's ``solve`` makes (which calls ``cvode_rhs`` and
``cvode_jac`` through Python, about five times slower on the paper's
loop, and serves where the libraries are not found).

The run's guards then live where the steps are:

* ``max_steps``, ``state_bound``, non-finite states and the wall-clock
  ``timeout`` are checked inside the compiled right-hand side (every new
  time it is evaluated at is a step attempt; the clock, ``clock_gettime``
  through :func:`~hysteresis_ftc.codegen.clock_now`, is read every 32); once one trips,
  every later derivative is NaN, CVODE fails at once and returns the
  output times it reached. The time limit is also checked at the end of
  every segment (the only check where the platform has no
  ``clock_gettime``);
* the blocks' guards (the plant's floor on ``|beta_j|``) are checked at the
  output times once the segment is done (a change of sign is seen between
  two output times).

A segment that fails (except by ``max_steps`` or the ``timeout``) or whose
block guards trip is integrated again in the *stepwise* mode, which
reproduces the same steps (same equations, same solver, same tolerances,
the same first step) one at a time, from Python, with every guard checked
after every accepted step as on the ``input_output_response`` driver, and
the blocks' guards also at the output times inside each step: it decides
what stopped the run, where, and what the partial response holds. The stepwise
mode also serves the loops whose right-hand side is Python (the
``"python"`` back end) and the loops with memory blocks, whose memories
:class:`~hysteresis_ftc.simulation.MemoryTrack` projects on every step's
interpolant. The interpolant of a step is CVODE's own: the polynomial of
degree at most 5 of its last step, sampled at six points, which it
reproduces exactly.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import io
import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from ...codegen import CLOCK, STOPS, clock_now
from .._run import Outcome
from ._base import Driver

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from .._run import Run

__all__ = ["available", "CvodeDriver", "NAME"]

#: The solver's name in messages.
NAME = "CVODE"
#: Whether the fast mode steps CVODE from compiled code where it can
#: (:mod:`._sundials`; scikit-sundae's ``solve`` otherwise: the same steps).
DIRECT = True

# Chebyshev-Lobatto nodes on [-1, 1], and the map from values at them to
# the monomial coefficients of the interpolating quintic.
_NODES = np.cos(np.pi * np.arange(5, -1, -1) / 5.0)
_TO_COEFFS = np.linalg.inv(np.vander(_NODES, 6, increasing=True))


@functools.lru_cache(maxsize=1)
def available():
    """Whether scikit-sundae (CVODE) can be imported (the ``fast`` extra).

    Examples
    --------
    >>> from hysteresis_ftc.simulation import cvode_available
    >>> isinstance(cvode_available(), bool)  # True with the ``fast`` extra installed
    True
    """
    if importlib.util.find_spec("sksundae") is None:
        return False
    try:
        import sksundae.cvode  # noqa: F401
    except Exception:  # noqa: BLE001 - a broken install counts as absent
        return False
    return True


class _Interpolant:
    """The state over one CVODE step, as ``solve_ivp``'s dense output is called."""

    def __init__(self, t0, t1, values):
        self.t0, self.t1 = t0, t1
        self.half = 0.5 * (t1 - t0)
        self.coeffs = _TO_COEFFS @ values  # (6, n)

    def __call__(self, t):
        s = (np.asarray(t, dtype=float) - self.t0) / self.half - 1.0 \
            if self.half > 0 else np.zeros(np.shape(t))
        powers = np.power.outer(np.atleast_1d(s), np.arange(6))  # (m, 6)
        out = (powers @ self.coeffs).T
        return out[:, 0] if np.ndim(t) == 0 else out


class CvodeDriver(Driver):
    """One simulation's CVODE solver, stepped segment by segment.

    CVODE's BDF with a dense Newton solver; it takes no ``method``. The
    loop's Jacobian is given to it when ``jacobian`` is set (else CVODE
    forms one by differences).

    Parameters
    ----------
    run : Run
        The simulation (its plan, memories, options and guards).

    Examples
    --------
    >>> from hysteresis_ftc.simulation.drivers.cvode import CvodeDriver
    >>> CvodeDriver.name, CvodeDriver.label, CvodeDriver.methods  # CVODE's BDF: no method to choose
    ('cvode', 'CVODE', ())
    """

    name = "cvode"
    rank = 10
    label = NAME

    @classmethod
    def available(cls) -> bool:
        """Whether scikit-sundae can be imported."""
        return available()

    @classmethod
    def missing(cls) -> str:
        return ("scikit-sundae cannot be imported; install it with pip install "
                "'hysteresis-ftc[fast]'")

    @classmethod
    def refuses(cls, method: str | None, plan: Any, *, compiled: bool) -> str | None:
        if not compiled:
            return "CVODE integrates the compiled loop (compiled=True)"
        return super().refuses(method, plan, compiled=compiled)

    @classmethod
    def claims(cls, method: str | None, plan: Any) -> bool:
        """With no method, on the ``"numba"`` back end, when scikit-sundae is there."""
        return (method is None and plan is not None and plan.backend == "numba"
                and available())

    def __init__(self, run: Run) -> None:
        super().__init__(run)
        plan, memory, n = run.plan, run.memory, run.n_solver
        self.plan, self.memory, self.n = plan, memory, n
        self.max_steps, self.state_bound, self.deadline = (run.max_steps, run.state_bound,
                                                           run.deadline)
        self.timeout = run.timeout
        deadline, jacobian = run.deadline, run.jacobian
        # the deadline on the clock the compiled right-hand side reads
        self.clock_deadline = 0.0
        if deadline is not None and CLOCK is not None:
            self.clock_deadline = clock_now() + (deadline - time.perf_counter())
        self.check_step, self.first_trip = run.checks, run.checks.first_trip
        self.full = run.full
        self.steps = 0
        self.nfev = self.njev = 0  # right-hand sides and Jacobians, over the run
        self.bad = None  # (t, y) where a Python right-hand side raised
        fns = getattr(plan, "functions", None) if plan.backend == "numba" else None
        self.fast = fns is not None and memory is None
        self.work = np.zeros(9 + 2 * n)
        self._reset_work()
        if fns is not None and memory is None:
            rhsfn, jacfn = fns["cvode_rhs"], fns["cvode_jac"] if jacobian else None
            userdata = (np.ascontiguousarray(plan.params, dtype=float), self.work)
        else:
            rhs = plan.rhs if memory is None else memory.rhs
            jac = plan.jacobian if memory is None else (
                memory.jacobian if plan.jacobian is not None else None)
            driver = self

            def rhsfn(t, y, yp):
                w = driver.work
                if t != w[4]:  # a step attempt, counted as the compiled code does
                    w[4] = t
                    w[1] += 1.0
                try:
                    yp[:] = rhs(t, np.array(y))
                except Exception:
                    driver.bad = (float(t), np.array(y, dtype=float))
                    raise

            def jac_py(t, y, yp, J):
                try:
                    J[:, :] = jac(t, np.array(y))
                except Exception:
                    driver.bad = (float(t), np.array(y, dtype=float))
                    raise

            jacfn = jac_py if jac is not None and jacobian else None
            userdata = None
        tolerances: dict[str, Any] = dict(rtol=float(run.rtol), atol=float(run.atol),
                                          max_num_steps=int(min(run.max_steps + 1,
                                                                2**31 - 1)),
                                          max_step=0.0 if run.max_step is None
                                          else float(run.max_step))
        options: dict[str, Any] = dict(method="BDF", linsolver="dense", jacfn=jacfn,
                                       **tolerances)
        if userdata is not None:
            options["userdata"] = userdata
        self._solver_args = (rhsfn, options)
        self._solver = None
        #: the fast mode's solver when CVODE can be stepped from compiled code
        #: (``_sundials.DirectCvode``), else None: scikit-sundae's (which the
        #: stepwise mode always uses)
        self.direct = None
        if (userdata is not None and fns is not None and DIRECT
                and fns.get("cvode_rhs_c") is not None):
            from . import _sundials

            if _sundials.library() is not None:
                self.direct = _sundials.DirectCvode(
                    n, fns["cvode_rhs_c"], fns["cvode_jac_c"] if jacobian else None,
                    userdata[0], self.work, **tolerances)

    @property
    def solver(self) -> Any:
        """scikit-sundae's solver (made when first needed: the direct path
        leaves it to the stepwise mode)."""
        if self._solver is None:
            import sksundae.cvode

            rhsfn, options = self._solver_args
            self._solver = sksundae.cvode.CVODE(rhsfn, **options)
        return self._solver

    @property
    def uses_jacobian(self) -> bool:
        """Whether CVODE was given the loop's Jacobian."""
        return self.run.jacobian and self.plan.jacobian is not None

    # ------------------------------------------------------------------ work
    def _reset_work(self, *, guards=True):
        w = self.work
        w[:] = 0.0
        w[1] = float(self.steps)
        w[2] = float(self.max_steps) if guards else math.inf
        w[3] = self.clock_deadline if guards else 0.0
        w[4] = math.nan
        w[5] = self.state_bound if guards else math.inf
        w[7] = math.nan

    def _nonfinite_at(self, t_min):
        """``(t, x)`` of the last non-finite derivative at or after ``t_min``, or None."""
        w, n = self.work, self.n
        if w[6] > 0 and w[8] >= t_min:
            return float(w[8]), self.full(w[9 + n:9 + 2 * n].copy())
        return None

    # -------------------------------------------------------------- segments
    def segment(self, t0: float, t1: float, times: np.ndarray, y0: np.ndarray,
                keep: np.ndarray) -> Outcome:
        """Integrate ``[t0, t1]`` from the solver's state ``y0``.

        ``times`` are the output times (``t0`` and ``t1`` among them);
        ``keep`` those to report. Returns an :class:`~hysteresis_ftc.simulation.Outcome`.
        """
        # SUNDIALS reports a failure by printing it (scikit-sundae's handler);
        # the outcome carries it instead
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            if self.fast:
                out = self._fast(t0, t1, times, y0, keep)
                if out is not None:
                    return out
                printed.seek(0)
                printed.truncate()
            out = self._stepwise(t0, t1, times, y0, keep)
        if out.reason == "solver":
            said = [line.strip() for line in printed.getvalue().splitlines()
                    if line.strip()]
            if said:
                out.why = said[-1].partition("] ")[2] or said[-1]
        return out

    def _fast(self, t0, t1, times, y0, keep):
        """The segment in one CVODE call; ``None`` when the stepwise mode must judge."""
        self._reset_work()
        steps_before = self.steps
        grid = _solve_times(t0, t1, times)
        sol = (self.direct or self.solver).solve(grid, np.asarray(y0, dtype=float))
        self.nfev, self.njev = self.nfev + int(sol.nfev), self.njev + int(sol.njev)
        T, Y = np.asarray(sol.t, dtype=float), np.asarray(sol.y, dtype=float)
        n_out = T.size if sol.success else T.size - 1  # a failure adds where it stopped
        if n_out == times.size and grid is times:  # every output time, in order
            T_ok, X_ok = T, Y.T
        else:
            reached = np.isin(T[:n_out], times)
            T_ok, X_ok = T[:n_out][reached], Y[:n_out][reached].T
        ok = np.isin(T_ok, keep)
        w = self.work
        self.steps = int(w[1])
        reason = STOPS.get(float(w[0]))
        if sol.success and n_out == grid.size:
            if self.deadline is not None and time.perf_counter() > self.deadline:
                reason = "timeout"  # done, but after the time limit: as if stopped at t1
                w[7] = t1
            else:
                trip = self.first_trip(T_ok, X_ok, y0)
                if trip is None:
                    return Outcome(T_ok[ok], X_ok[:, ok], x_end=Y[-1].copy())
                self.steps = steps_before
                return None
        if reason in ("max_steps", "timeout"):
            t_stop = float(w[7]) if math.isfinite(w[7]) else float(T[-1])
            why = self.check_step.message(reason)
            return Outcome(T_ok[ok], X_ok[:, ok], reason=reason, why=why,
                           t_reached=max(t_stop, float(T_ok[-1]) if T_ok.size else t0))
        self.steps = steps_before
        return None

    def _stepwise(self, t0, t1, times, y0, keep):
        """The segment one accepted step at a time, every guard after every step."""
        self._reset_work(guards=False)
        solver, memory = self.solver, self.memory
        y_old = np.array(y0, dtype=float)
        t_old = float(t0)
        self.bad = None
        rec_t, rec_X = [], []
        k = 0
        if times.size and times[0] == t0:
            rec_t.append(t0)
            rec_X.append(y_old)
            k = 1

        def outcome(**kw):
            T = np.array(rec_t)
            X = np.array(rec_X).T if rec_X else np.zeros((len(y0), 0))
            if memory is not None:
                X = memory.states(T, X)
            ok = np.isin(T, keep)
            return Outcome(T[ok], X[:, ok], **kw)

        res = None
        # the first call's target sets CVODE's first step: the fast mode's
        # first output time, so that both modes make the same steps
        target = _solve_times(t0, t1, times)[1]
        try:
            solver.init_step(t0, y_old)
            while t_old < t1:
                res = solver.step(target, "onestep", tstop=t1)
                target = t1
                if not res.success:
                    at = self._nonfinite_at(t_old)
                    if at is not None:
                        return outcome(reason="nonfinite", t_reached=t_old, at=at,
                                       why="the right-hand side became non-finite "
                                           "(NaN or infinite)")
                    return outcome(reason="solver", why=str(res.message), t_reached=t_old,
                                   at=(t_old, self.full(y_old)))
                t_new, y_new = float(res.t), np.array(res.y, dtype=float)
                if not t_new > t_old:
                    # after the interpolations in the step, CVODE's next
                    # one-step call returns where it already is
                    continue
                sol = self._interpolant(t_old, y_old, t_new, y_new)
                if memory is not None:
                    memory.step(t_old, t_new, sol)
                j = int(np.searchsorted(times, t_new, side="right"))
                if j > k:
                    points = times[k:j]
                    Xs = np.asarray(sol(points))
                    if points[-1] == t_new:
                        Xs[:, -1] = y_new
                    # the blocks' guards at the output times inside the step
                    # first, as the fast mode checks them
                    trip = self.first_trip(
                        points, Xs if memory is None else memory.states(points, Xs),
                        y_old)
                    if trip is not None:
                        rec_t.extend(points[:trip[0] + 1].tolist())
                        rec_X.extend(Xs[:, :trip[0] + 1].T)
                        return outcome(reason="guard", why=trip[1],
                                       t_reached=float(points[trip[0]]))
                    rec_t.extend(points.tolist())
                    rec_X.extend(Xs.T)
                    k = j
                self.steps = int(self.work[1])  # step attempts, as in the fast mode
                stop = self.check_step(t_new, y_new, y_old, self.steps)
                if stop is not None:
                    reason, why = stop
                    at = at_finite = None
                    if reason == "nonfinite":
                        at, at_finite = (t_new, self.full(y_new)), (t_new, self.full(y_old))
                    return outcome(reason=reason, why=why, t_reached=t_new, at=at,
                                   at_finite=at_finite)
                t_old, y_old = t_new, y_new
        except Exception as exc:  # noqa: BLE001 - the right-hand side raised
            t_bad, y_bad = self.bad or (t_old, y_old)
            return outcome(reason="exception", t_reached=t_old, exc=exc,
                           why=f"the right-hand side raised {type(exc).__name__}: {exc}",
                           at=(t_bad, self.full(y_bad)))
        finally:
            if res is not None:
                self.nfev, self.njev = self.nfev + int(res.nfev), self.njev + int(res.njev)
        return outcome(x_end=y_old)

    def _interpolant(self, t0, y0, t1, y1):
        """The polynomial CVODE holds over its last step ``[t0, t1]``."""
        values = np.empty((6, y0.size))
        values[0], values[-1] = y0, y1
        half = 0.5 * (t1 - t0)
        for i in range(1, 5):
            s = t0 + (_NODES[i] + 1.0) * half
            values[i] = self.solver.step(s, "normal").y
        return _Interpolant(t0, t1, values)

def _solve_times(t0, t1, times):
    """The output times a segment's CVODE call steps to (at least three: with
    two, scikit-sundae would return every internal step instead)."""
    return times if times.size > 2 else np.array([t0, 0.5 * (t0 + t1), t1])

