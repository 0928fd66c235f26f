"""The fixed-step RK4 over a whole segment, printed into the loop's module.

:mod:`~hysteresis_ftc.codegen._python` prints a loop as one module of
numba functions; this module gives the text of the two kernels it prints
beside ``rhs_into`` and ``cvode_rhs``, which the ``"rk4"`` driver
(:mod:`~hysteresis_ftc.simulation.drivers.rk4`) calls once per segment
between two failure instants:

``rk4_segment(t0, t1, h, times, y, p, w, X, R)``
    the classical Runge-Kutta method with the fixed step ``h`` (the last
    one shortened to end at ``t1``), the states at the output ``times``
    written into the columns of ``X`` from each step's cubic Hermite
    interpolant as the steps pass them;
``rk4_segment_memory(t0, t1, h, times, y, p, w, X, R, index, values)``
    the same for a loop with memory blocks (Prandtl-Ishlinskii plays),
    compiled when first called (not when the module is loaded: it costs as
    much to compile as the rest of the module, and only the ``"rk4"``
    driver calls it):
    the memories ``y[index]`` are held in the right-hand side, and after
    every step each memory block's input is followed over the step's
    interpolant, and the memories projected at its extrema, as
    :class:`~hysteresis_ftc.simulation.MemoryTrack` does (the same six
    samples a step, the same bounded Brent search for an extremum, the
    same order of projections), so that the trajectories agree to
    rounding with the ``solve_ivp`` path.

Both do exactly the arithmetic of :class:`~hysteresis_ftc.simulation.FixedStepRK4`
(the same operations in the same order), and check the run's guards
after every step as :class:`~hysteresis_ftc.simulation.StepChecks` does:
the number of steps against ``max_steps``, a finite state, the state
bound, and (every 32 steps) the wall clock of
:mod:`~hysteresis_ftc.codegen._clock`. A step that trips one is the last:
its output times are written, and ``w`` says which guard and where.
The blocks' own guards are Python; the driver checks them at the output
times, and to say at which step one tripped it integrates the segment
again up to there, recording every step (``R``).
"""

from __future__ import annotations

__all__ = ["FIXED_STEP_WORK", "fixed_step_source"]

#: Entries of the work array ``w`` of the kernels: what stopped the run (0
#: while it runs; the codes of ``STOPS`` of :mod:`~hysteresis_ftc.codegen._python`),
#: the steps so far (over the whole run), their limit, the wall-clock
#: deadline (0 for none), the state bound, the time of the last step, the
#: number of output times written, the time after whose first step to halt
#: (``inf``: at ``t1``), the time after which to record every step into
#: ``R`` (``inf``: none), and the number of steps recorded. Then the state
#: before the last step (``n`` entries), and the last state before the
#: first step recorded (``n`` entries).
FIXED_STEP_WORK = ("stop", "steps", "max_steps", "deadline", "bound", "t_last",
                   "written", "halt", "record_from", "recorded")

_SIGNATURE = ("int64(float64, float64, float64, float64[::1], float64[::1], "
              "float64[::1], float64[::1], float64[:, ::1], float64[:, ::1])")

# The step, the output times it passes, the guards: shared by both kernels.
# ``hold`` is a statement that puts the held memories back into a stage's
# state (``pass`` without memories).
_STEP = """\
        remaining = abs(t1 - t)
        if remaining <= h * (1 + 1e-9):
            hh = remaining
        else:
            hh = h
        half = hh / 2
        for i in range(n):
            ys[i] = y[i] + half * f[i]
{hold}
        rhs_into(t + half, ys, k2, p)
        for i in range(n):
            ys[i] = y[i] + half * k2[i]
{hold}
        rhs_into(t + half, ys, k3, p)
        for i in range(n):
            ys[i] = y[i] + hh * k3[i]
{hold}
        rhs_into(t + hh, ys, k4, p)
        sixth = hh / 6
        for i in range(n):
            y_new[i] = y[i] + sixth * (f[i] + 2 * k2[i] + 2 * k3[i] + k4[i])
{hold_new}
        if hh == remaining:
            t_new = t1
        else:
            t_new = t + hh
        rhs_into(t_new, y_new, f_new, p)
        steps += 1.0
        span = t_new - t
        first_written = j
        while j < n_times and times[j] <= t_new:
            s = (times[j] - t) / span
            h00 = (1 + 2 * s) * ((1 - s) * (1 - s))
            h10 = s * ((1 - s) * (1 - s))
            h01 = (s * s) * (3 - 2 * s)
            h11 = (s * s) * (s - 1)
            for i in range(n):
                X[i, j] = (y[i] * h00 + y_new[i] * h01) + span * (f[i] * h10
                                                                  + f_new[i] * h11)
            j += 1
"""

_GUARDS = """\
        code = 0.0
        if steps > w[2]:
            code = 1.0
        else:
            big = 0.0
            for i in range(n):
                if {solver_entry}:
                    v = y_new[i]
                    if not math.isfinite(v):
                        code = 2.0
                        break
                    if abs(v) > big:
                        big = abs(v)
            if code == 0.0 and not big < w[4]:
                code = 3.0
            if code == 0.0 and w[3] > 0.0 and steps % 32.0 == 0.0:
                if _clock_now() > w[3]:
                    code = 4.0
        if t_new > w[8] and r < R.shape[0]:
            R[r, 0] = t_new
            for i in range(n):
                R[r, 1 + i] = y_new[i]
            r += 1
        elif t_new <= w[8]:
            for i in range(n):
                w[10 + n + i] = y_new[i]
        for i in range(n):
            w[10 + i] = y[i]
            y[i] = y_new[i]
            f[i] = f_new[i]
{after}
        t = t_new
        if code != 0.0 or t_new >= w[7]:
            break
"""

_HEAD = """\
    n = y.shape[0]
    n_times = times.shape[0]
    f = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    ys = np.empty(n)
    y_new = np.empty(n)
    f_new = np.empty(n)
    steps = w[1]
    code = 0.0
    t = t0
    j = 0
    r = 0
"""

_TAIL = """\
    w[0] = code
    w[1] = steps
    w[5] = t
    w[6] = j
    w[9] = r
    return j
"""

_PLAIN = f"""\
@jit({_SIGNATURE!r})
def rk4_segment(t0, t1, h, times, y, p, w, X, R):
{_HEAD}    rhs_into(t0, y, f, p)
    while t != t1:
{_STEP.format(hold="        pass", hold_new="        pass")}\
{_GUARDS.format(solver_entry="True", after="        pass")}{_TAIL}"""

_HOLD = """\
        for m in range(n_mem):
            {a}[index[m]] = values[m]"""
_RESTORE = """\
        for m in range(n_mem):
            y[index[m]] = values[m]"""

# MemoryTrack.step over one step's Hermite interpolant: the memory blocks'
# inputs at six equally spaced instants (with the previous step's last inner
# sample before them), a turn wherever two differences change sign, its
# extremum by the bounded Brent search over the two sample intervals around
# it (and the end of the previous step for a turn at the step's start), and
# the projections at the extrema in the order of their instants.
_MEMORY = f"""\
@jit(None)
def _hermite_at(t, t_old, span, y_old, y, f_old, f, out):
    s = (t - t_old) / span
    h00 = (1 + 2 * s) * ((1 - s) * (1 - s))
    h10 = s * ((1 - s) * (1 - s))
    h01 = (s * s) * (3 - 2 * s)
    h11 = (s * s) * (s - 1)
    for i in range(out.shape[0]):
        out[i] = (y_old[i] * h00 + y[i] * h01) + span * (f_old[i] * h10 + f[i] * h11)


@jit(None)
def _event_at(t, piece, index, values, p, i, sign, x):
    _hermite_at(t, piece[0, 0], piece[0, 1] - piece[0, 0], piece[1], piece[2], piece[3],
                piece[4], x)
    for m in range(index.shape[0]):
        x[index[m]] = values[m]
    return -sign * events(t, x, p)[i]


@jit(None)
def _bounded_minimum(a, b, piece, index, values, p, i, sign, x):
    # scipy.optimize.minimize_scalar(method="bounded") with
    # xatol = 1e-12 max(1, |b|): Brent's method as scipy writes it
    xatol = 1e-12 * max(1.0, abs(b))
    sqrt_eps = math.sqrt(2.2e-16)
    golden_mean = 0.5 * (3.0 - math.sqrt(5.0))
    fulc = a + golden_mean * (b - a)
    nfc = fulc
    xf = fulc
    rat = 0.0
    e = 0.0
    fx = _event_at(xf, piece, index, values, p, i, sign, x)
    num = 1
    ffulc = fx
    fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = True
        if abs(e) > tol1:
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            pp = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                pp = -pp
            q = abs(q)
            r = e
            e = rat
            if (abs(pp) < abs(0.5 * q * r)) and (pp > q * (a - xf)) and (pp < q * (b - xf)):
                rat = (pp + 0.0) / q
                xx = xf + rat
                if ((xx - a) < tol2) or ((b - xx) < tol2):
                    si = np.sign(xm - xf) + (1.0 if (xm - xf) == 0 else 0.0)
                    rat = tol1 * si
            else:
                golden = True
        if golden:
            if xf >= xm:
                e = a - xf
            else:
                e = b - xf
            rat = golden_mean * e
        si = np.sign(rat) + (1.0 if rat == 0 else 0.0)
        xx = xf + si * max(abs(rat), tol1)
        fu = _event_at(xx, piece, index, values, p, i, sign, x)
        num += 1
        if fu <= fx:
            if xx >= xf:
                a = xf
            else:
                b = xf
            fulc = nfc
            ffulc = fnfc
            nfc = xf
            fnfc = fx
            xf = xx
            fx = fu
        else:
            if xx < xf:
                a = xx
            else:
                b = xx
            if (fu <= fnfc) or (nfc == xf):
                fulc = nfc
                ffulc = fnfc
                nfc = xx
                fnfc = fu
            elif (fu <= ffulc) or (fulc == xf) or (fulc == nfc):
                fulc = xx
                ffulc = fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= 500:
            break
    return fx, xf


@jit(None)
def rk4_segment_memory(t0, t1, h, times, y, p, w, X, R, index, values):
{_HEAD}    n_mem = index.shape[0]
    held = np.zeros(n, dtype=np.bool_)
    for m in range(n_mem):
        held[index[m]] = True
        y[index[m]] = values[m]
    x = np.empty(n)
    # a step's interpolant: rows t_old and t_new, y_old, y_new, f_old, f_new
    piece = np.zeros((5, n))
    before = np.zeros((5, n))
    n_events = events(t0, y, p).shape[0]
    samples = np.empty(6)
    seq = np.empty((7, n_events))
    before_t = 0.0
    have_before = False
    found_t = np.empty(6 * n_events)
    found_piece = np.empty(6 * n_events, dtype=np.int64)
    rhs_into(t0, y, f, p)
    while t != t1:
{_STEP.format(hold=_HOLD.format(a="ys"), hold_new=_HOLD.format(a="y_new"))}\
        # the memory blocks' inputs over the step
        piece[0, 0] = t
        piece[0, 1] = t_new
        for i in range(n):
            piece[1, i] = y[i]
            piece[2, i] = y_new[i]
            piece[3, i] = f[i]
            piece[4, i] = f_new[i]
        step5 = (t_new - t) / 5
        for k in range(6):
            samples[k] = k * step5 + t
        samples[5] = t_new
        head = 1 if have_before else 0
        for k in range(6):
            _hermite_at(samples[k], t, span, y, y_new, f, f_new, x)
            for m in range(n_mem):
                x[index[m]] = values[m]
            ev = events(samples[k], x, p)
            for i in range(n_events):
                seq[head + k, i] = ev[i]
        n_found = 0
        for i in range(n_events):
            for a in range(4 + head):
                d0 = seq[a + 1, i] - seq[a, i]
                d1 = seq[a + 2, i] - seq[a + 1, i]
                if d0 * d1 < 0.0:
                    k = a + 1 - head
                    sign = 1.0 if d0 > 0 else -1.0
                    lo = samples[k - 1] if k > 0 else samples[0]
                    best_f, best_t = _bounded_minimum(lo, samples[k + 1], piece, index,
                                                      values, p, i, sign, x)
                    best_piece = 0
                    if k == 0:
                        f2, t2 = _bounded_minimum(before_t, t, before, index, values, p,
                                                  i, sign, x)
                        if f2 < best_f:
                            best_f, best_t, best_piece = f2, t2, 1
                    # sorted by instant as they are found (stable, as sorted())
                    pos = n_found
                    while pos > 0 and found_t[pos - 1] > best_t:
                        found_t[pos] = found_t[pos - 1]
                        found_piece[pos] = found_piece[pos - 1]
                        pos -= 1
                    found_t[pos] = best_t
                    found_piece[pos] = best_piece
                    n_found += 1
        # the output times the step passed carry the memories of its start;
        # a projection at tk changes those at tk and after (MemoryTrack.states)
        for c in range(first_written, j):
            for m in range(n_mem):
                X[index[m], c] = values[m]
        for q in range(n_found):
            tk = found_t[q]
            if found_piece[q] == 0:
                _hermite_at(tk, t, span, y, y_new, f, f_new, x)
            else:
                _hermite_at(tk, before[0, 0], before[0, 1] - before[0, 0], before[1],
                            before[2], before[3], before[4], x)
            for m in range(n_mem):
                x[index[m]] = values[m]
            projected = memory(tk, x, p)
            for m in range(n_mem):
                values[m] = projected[index[m]]
            c = j - 1
            while c >= 0 and times[c] >= tk:
                for m in range(n_mem):
                    X[index[m], c] = values[m]
                c -= 1
        # the last inner sample and this step, for the next step's first turn
        for i in range(n_events):
            seq[0, i] = seq[head + 4, i]
        before_t = samples[4]
        for r_ in range(5):
            for i in range(n):
                before[r_, i] = piece[r_, i]
        have_before = True
{_GUARDS.format(solver_entry="not held[i]", after=_RESTORE)}{_TAIL}"""


def fixed_step_source(*, memory: bool) -> str:
    """The text of the RK4 kernels for the generated module.

    Parameters
    ----------
    memory : bool
        Whether the loop has memory blocks (then the module also has
        ``events`` and ``memory``, and gets ``rk4_segment_memory``).

    Returns
    -------
    str
    """
    return _PLAIN + ("\n\n" + _MEMORY if memory else "")
