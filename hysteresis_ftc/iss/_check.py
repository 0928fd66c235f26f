"""The layered check and its verdict."""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence
from typing import Any

from ..declare import check_int, check_real, fail
from ._falsify import run_falsify
from ._field import make_field
from ._linearization import run_linearization
from ._region import run_region
from ._report import ISSReport
from ._robust_lmi import run_lmi
from ._sos import run_sos

__all__ = ["check_iss", "check_zero_dynamics", "quick_check", "budgeted_check",
           "ISSWarning", "warn_unless_iss", "LAYERS"]

#: What the SOS layer needs, and how to install it.
_SOS_EXTRA = ("the SOS layer, which can prove global ISS, needs cvxpy and Clarabel: "
              "pip install 'hysteresis-ftc[iss]'")

#: Layer names, cheap to expensive.
LAYERS = ("linearization", "lmi", "sos", "region", "falsification")

_KIND_PHRASE = {
    "proof": "proved",
    "verified certificate": "by a verified certificate (a proof up to the "
                            "floating-point eigenvalue bound)",
    "numerical certificate": "by a numerical certificate only (not verified; "
                             "not a proof)",
    "evidence": "by evidence only (not a proof)",
}
_RANK = {"proof": 0, "verified certificate": 1, "numerical certificate": 2,
         "evidence": 3}


class ISSWarning(UserWarning):
    """Input-to-state stability of the zero dynamics (Assumption 4) is not
    established."""


def _lc(sentence):
    """A summary sentence as a clause: no final period, lower-case start."""
    s = sentence.rstrip(".")
    return s[:1].lower() + s[1:]


def _combine(field, layers):
    """(verdict, guarantee, locally_iss) from the evidence of the layers."""
    box = " for every parameter in the box" if field.active else ""
    refuted = [ev for ev in layers if ev.result == "not ISS" and ev.kind != "evidence"]
    escapes = [ev for ev in layers if ev.result == "not ISS" and ev.kind == "evidence"]
    globals_ = sorted((ev for ev in layers if ev.result == "ISS"
                       and ev.kind != "evidence"), key=lambda ev: _RANK[ev.kind])
    # Among equally strong local results, the region check's explicit radii
    # say the most.
    locals_ = sorted((ev for ev in layers if ev.result == "locally ISS"
                      and ev.kind != "evidence"),
                     key=lambda ev: (_RANK[ev.kind], ev.layer != "region"))
    if refuted:
        ev = min(refuted, key=lambda ev: _RANK[ev.kind])
        return ("not ISS",
                f"Not ISS, {_KIND_PHRASE[ev.kind]} ({ev.layer}): {_lc(ev.summary)}.",
                False)
    if globals_:
        ev = globals_[0]
        if escapes and ev.kind == "numerical certificate":
            return ("inconclusive",
                    f"Inconclusive: an unverified certificate ({ev.layer}) says ISS "
                    f"but a simulation escapes ({_lc(escapes[0].summary)}).", None)
        return ("ISS", f"ISS{box}, {_KIND_PHRASE[ev.kind]} ({ev.layer}): "
                       f"{_lc(ev.summary)}.", True)
    if escapes:
        ev = escapes[0]
        tail = (f"; locally ISS is {_KIND_PHRASE[locals_[0].kind]} "
                f"({locals_[0].layer})" if locals_ else "")
        return ("not ISS", f"Not ISS, by simulation (evidence, not a proof): "
                           f"{_lc(ev.summary)}{tail}.", True if locals_ else None)
    if locals_:
        ev = locals_[0]
        return ("locally ISS",
                f"Locally ISS{box}, {_KIND_PHRASE[ev.kind]} ({ev.layer}): "
                f"{_lc(ev.summary)}; global ISS is neither established nor "
                "refuted.", True)
    ran = ", ".join(f"{ev.layer}: {ev.result}" for ev in layers) or "no layer ran"
    return ("inconclusive",
            f"Inconclusive: no layer established or refuted ISS ({ran}).", None)


def _layers_arg(caller, layers):
    if layers == "auto":
        return None
    if isinstance(layers, str):
        layers = (layers,)
    if not isinstance(layers, (list, tuple)) or not layers or any(
            name not in LAYERS for name in layers):
        fail(caller, "layers", f'"auto" or a non-empty sequence of names among '
             f"{list(LAYERS)}", layers,
             TypeError if not isinstance(layers, (list, tuple, str)) else ValueError)
    return tuple(name for name in LAYERS if name in layers)


def _run(field, layers, *, degrees, radii, falsify_options):
    runners = {
        "linearization": lambda: run_linearization(field),
        "lmi": lambda: run_lmi(field),
        "sos": lambda: run_sos(field, degrees=degrees),
        "region": lambda: run_region(field, radii=radii),
        "falsification": lambda: run_falsify(field, **falsify_options),
    }
    done = []
    if layers is not None:
        return [runners[name]() for name in layers]
    # auto: stop as soon as the global question is settled
    lin = runners["linearization"]()
    done.append(lin)
    if lin.result == "not ISS" or (lin.result == "ISS" and lin.kind == "proof"):
        return done
    if field.active and field.smooth:
        lmi = runners["lmi"]()
        done.append(lmi)
        if lmi.result == "ISS" and lmi.kind == "verified certificate":
            return done

    def settled():
        return any(ev.result == "ISS" and ev.kind in ("proof", "verified certificate")
                   for ev in done)

    if field.polynomial:
        done.append(runners["sos"]())
    if not settled() and field.smooth and (not field.polynomial or field.nz <= 4):
        done.append(runners["region"]())
    if not settled():
        done.append(runners["falsification"]())
    return done


def check_iss(f: Any, xi: Sequence[Any], x: Sequence[Any], a: Sequence[Any] | None = None,
              a_box: Sequence[tuple[float, float]] | None = None, *,
              equilibrium: Any = None, layers: str | Sequence[str] = "auto",
              degrees: Sequence[int] = (2, 4),
              radii: Sequence[float] = (math.inf, 1.0, 0.1), input_bound: float = 1.0,
              state_radius: float = 2.0, t_final: float = 20.0, seed: int = 0) -> ISSReport:
    r"""Is :math:`\dot\xi = f(\xi, x, a)` input-to-state stable with respect to :math:`x`?

    Runs the layers cheap to expensive and combines what they find into a
    verdict and a one-sentence guarantee that says what the verdict is worth:

    1. ``"linearization"`` -- the Jacobian at the equilibrium, decided in
       exact rational arithmetic where possible: **proof** of local ISS
       (Hurwitz, one parameter value) or of "not ISS" (an eigenvalue with
       positive real part); over a box the sampled values are **evidence**.
    2. ``"lmi"`` -- one Lyapunov matrix for the vertex Jacobians (cvxpy,
       Clarabel), checked exactly after rounding: **verified certificate**
       of local ISS on the whole box.
    3. ``"sos"`` -- a polynomial ISS-Lyapunov function in dissipation form,
       by increasing degree, for polynomial fields: **verified certificate**
       of ISS when the a-posteriori Gram check passes, **numerical
       certificate** otherwise; none found is "no certificate at this
       degree", never "not ISS".
    4. ``"region"`` -- contraction in a weighted max-norm, by interval
       arithmetic: **proof** of ISS with a linear gain (whole space) or of
       local ISS on an explicit region.
    5. ``"falsification"`` -- simulations with bounded adversarial inputs:
       a reproduced escape is **evidence** of "not ISS"; otherwise an
       estimated asymptotic gain, **evidence** only.

    Parameters
    ----------
    f : sympy expression or sequence of len(xi) expressions
        The field. Floats are read as the decimals they print as.
    xi : sequence of sympy.Symbol
        The state.
    x : sequence of sympy.Symbol
        The input (for zero dynamics, the chain states ``x_1 .. x_rho``).
    a : sequence of sympy.Symbol, default=None
        Uncertain parameters.
    a_box : sequence of len(a) (low, high) pairs, or dict, default=None
        Their box; required for every parameter ``f`` uses. A pair with
        ``low == high`` fixes the value.
    equilibrium : "auto" or sequence of len(xi) floats, default=zeros
        ``xi*`` with ``f(xi*, 0, a) = 0`` for every ``a`` in the box.
        ``"auto"`` takes the origin if it is one, else the real solution of
        ``f(xi, 0, a) = 0`` nearest to it that sympy finds exactly and that
        holds for every ``a`` in the box (a zero-dynamics field with an
        offset, or whose equilibrium moves with a fixed parameter).
    layers : "auto" or sequence of str, default="auto"
        ``"auto"`` runs what applies and stops once the answer is settled
        (linearisation; the LMI with a box; SOS for polynomial fields; the
        region check and falsification while ISS is not established).
        A sequence runs exactly those layers, in the order above.
    degrees : sequence of even int, default=(2, 4)
        Degrees of the SOS search.
    radii : sequence of float, default=(inf, 1.0, 0.1)
        Regions of the contraction test.
    input_bound, state_radius, t_final, seed
        Options of the falsification layer; see :func:`falsify`.

    Returns
    -------
    ISSReport

    Raises
    ------
    TypeError, ValueError
        For a field of the wrong shape, a symbol used but not declared, a
        box with ``low > high``, an equilibrium that is not one; the
        message names the parameter.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.iss import check_iss
    >>> xi, x = sp.symbols("xi x")
    >>> check_iss(-xi**3 + x, [xi], [x]).verdict
    'ISS'
    >>> report = check_iss(-xi + xi**2 * x, [xi], [x])
    >>> report.verdict, report.locally_iss
    ('not ISS', True)
    """
    start = time.perf_counter()
    caller = "check_iss"
    selected = _layers_arg(caller, layers)
    field = make_field(caller, f, xi, x, a, a_box, equilibrium)
    falsify_options = dict(
        input_bound=check_real(caller, "input_bound", input_bound, low=0.0),
        state_radius=check_real(caller, "state_radius", state_radius, low=0.0,
                                closed="neither"),
        t_final=check_real(caller, "t_final", t_final, low=0.0, closed="neither"),
        seed=check_int(caller, "seed", seed))
    degrees = _degrees(caller, degrees)
    radii = _radii(caller, radii)
    evidence = _run(field, selected, degrees=degrees, radii=radii,
                    falsify_options=falsify_options)
    verdict, guarantee, local = _combine(field, evidence)
    return ISSReport(verdict=verdict, guarantee=guarantee, locally_iss=local,
                     layers=tuple(evidence), wall_time=time.perf_counter() - start,
                     field=field)


def _degrees(caller, degrees):
    items = degrees if isinstance(degrees, (list, tuple)) else (degrees,)
    if not items or not all(isinstance(d, int) and not isinstance(d, bool)
                            and d >= 2 and d % 2 == 0 for d in items):
        fail(caller, "degrees", "a non-empty sequence of even integers >= 2", degrees)
    return tuple(items)


def _radii(caller, radii):
    items = radii if isinstance(radii, (list, tuple)) else (radii,)
    if not items or not all(isinstance(r, (int, float)) and not isinstance(r, bool)
                            and r > 0 for r in items):
        fail(caller, "radii", "a non-empty sequence of floats > 0 (inf allowed)",
             radii)
    return tuple(float(r) for r in items)


def _zero_dynamics(caller, model):
    from ..design import StrictFeedbackModel

    if not isinstance(model, StrictFeedbackModel):
        fail(caller, "model", "a StrictFeedbackModel", model, TypeError)
    if model.nz == 0:
        fail(caller, "model", "a model with zero dynamics (xi non-empty)", model)
    return model.zero_dynamics()


def check_zero_dynamics(model: Any, *, a_box: Sequence[tuple[float, float]] | None = None,
                        **options: Any) -> ISSReport:
    """:func:`check_iss` on the zero dynamics of Assumption 4 of a model.

    The field is ``psi(x, xi) + phi_xi(x, xi) a`` from
    :meth:`~hysteresis_ftc.StrictFeedbackModel.zero_dynamics`, with input ``x`` (the chain
    states) and parameters ``model.a_symbols``.

    Parameters
    ----------
    model : StrictFeedbackModel
        With at least one zero-dynamics state.
    a_box : sequence of q (low, high) pairs, or dict, default=None
        The box of the unknown ``a``; required for the parameters the zero
        dynamics use.
    **options
        Keywords of :func:`check_iss` (``layers``, ``degrees``, ...);
        ``equilibrium`` defaults to ``"auto"`` here.

    Returns
    -------
    ISSReport

    Examples
    --------
    >>> from hysteresis_ftc.iss import check_zero_dynamics
    >>> from hysteresis_ftc.systems import zero_dynamics_example as example
    >>> report = check_zero_dynamics(example.model(), a_box=example.A_BOX)
    >>> report.verdict, [layer.layer for layer in report.layers]
    ('ISS', ['linearization', 'lmi', 'sos'])
    """
    f, xi, x, a = _zero_dynamics("check_zero_dynamics", model)
    options.setdefault("equilibrium", "auto")
    return check_iss(f, xi, x, a, a_box, **options)


def quick_check(model: Any, *, a_box: Sequence[tuple[float, float]] | None = None,
                equilibrium: Any = "auto") -> ISSReport:
    """The cheap layers on a model's zero dynamics.

    Runs the linearisation, the robust LMI when ``a_box`` has a
    nondegenerate range, and the interval contraction test (no solver, a few
    milliseconds). They establish local ISS (a proof, or a verified
    certificate over the box) or refute ISS (a proof); global ISS only for
    a linear field or a globally contracting one, so the verdict is usually
    ``"locally ISS"`` at best. No SOS program and no simulation. Intended
    for :func:`hysteresis_ftc.systems.closed_loop`; use
    :func:`check_zero_dynamics` for the full report.

    Parameters
    ----------
    model : StrictFeedbackModel
    a_box : sequence of q (low, high) pairs, or dict, default=None
        A pair ``(v, v)`` fixes a parameter (for example the plant's true
        value).
    equilibrium : "auto" or sequence of nz floats, default="auto"
        As for :func:`check_iss`.

    Returns
    -------
    ISSReport

    Examples
    --------
    >>> from hysteresis_ftc.iss import quick_check
    >>> from hysteresis_ftc.systems import zero_dynamics_example as example
    >>> report = quick_check(example.model(), a_box=example.A_BOX)
    >>> report.verdict, [layer.layer for layer in report.layers]
    ('locally ISS', ['linearization', 'lmi', 'region'])
    """
    start = time.perf_counter()
    f, xi, x, a = _zero_dynamics("quick_check", model)
    field = make_field("quick_check", f, xi, x, a, a_box, equilibrium)
    evidence = [run_linearization(field)]
    if evidence[0].result not in ("not ISS", "ISS"):
        if field.active and field.smooth:
            evidence.append(run_lmi(field))
        if field.smooth:
            evidence.append(run_region(field))
    verdict, guarantee, local = _combine(field, evidence)
    return ISSReport(verdict=verdict, guarantee=guarantee, locally_iss=local,
                     layers=tuple(evidence), wall_time=time.perf_counter() - start,
                     field=field)


def _cvxpy_missing():
    import importlib.util

    return any(importlib.util.find_spec(name) is None for name in ("cvxpy", "clarabel"))


def budgeted_check(model: Any, *, a_box: Sequence[tuple[float, float]] | None = None,
                   equilibrium: Any = "auto", sos_budget: float = 2.0) -> ISSReport:
    r"""The quick layers, then the SOS layer within a time budget if they are not enough.

    What :func:`hysteresis_ftc.systems.closed_loop` runs by default. The
    quick layers (:func:`quick_check`) settle linear, globally contracting
    and unstable zero dynamics in milliseconds, but prove only local ISS of
    most nonlinear ones (:math:`\dot\xi = -\xi - \xi^3 / 3 + x_1 x_2 / 2`, say). When
    that is all they find and the field is polynomial, the SOS layer
    searches a certificate of global ISS for at most ``sos_budget`` seconds
    of solver time (a degree-2 certificate takes tenths of a second). Without
    cvxpy (the ``iss`` extra) the SOS layer is skipped, and
    :func:`warn_unless_iss` then says that the full check needs it.

    Parameters
    ----------
    model : StrictFeedbackModel
    a_box : sequence of q (low, high) pairs, or dict, default=None
        As for :func:`quick_check`.
    equilibrium : "auto" or sequence of nz floats, default="auto"
        As for :func:`check_iss`.
    sos_budget : float, > 0, default=2.0
        Seconds of solver time for the SOS search (degrees 2 then 4).

    Returns
    -------
    ISSReport
        The quick layers' evidence, and the SOS layer's when it ran.

    Examples
    --------
    >>> from hysteresis_ftc.iss import budgeted_check
    >>> from hysteresis_ftc.systems import zero_dynamics_example as example
    >>> report = budgeted_check(example.model(), a_box=example.A_BOX, sos_budget=2.0)
    >>> report.verdict, report.layers[-1].layer  # the SOS layer settles it
    ('ISS', 'sos')
    """
    sos_budget = check_real("budgeted_check", "sos_budget", sos_budget, low=0.0,
                            closed="neither")
    start = time.perf_counter()
    quick = quick_check(model, a_box=a_box, equilibrium=equilibrium)
    field = quick.field
    if quick.verdict in ("ISS", "not ISS") or not field.polynomial or _cvxpy_missing():
        return quick
    evidence = [*quick.layers, run_sos(field, degrees=(2, 4), time_budget=sos_budget)]
    verdict, guarantee, local = _combine(field, evidence)
    return ISSReport(verdict=verdict, guarantee=guarantee, locally_iss=local,
                     layers=tuple(evidence), wall_time=time.perf_counter() - start,
                     field=field)


def warn_unless_iss(report: ISSReport, *, name: str = "the zero dynamics",
                    stacklevel: int = 2) -> bool:
    """Issue an :class:`ISSWarning` naming the verdict unless it is ``"ISS"``.

    The message says whether ISS is refuted (verdict ``"not ISS"``) or
    still unproved (``"locally ISS"``, ``"inconclusive"``), with the
    report's guarantee, and, when the SOS layer did not run for want of
    cvxpy, that the full check needs the ``iss`` extra.

    Parameters
    ----------
    report : ISSReport
    name : str, default="the zero dynamics"
        What was checked, for the message.
    stacklevel : int, default=2
        As for :func:`warnings.warn`, counted from the caller of this
        function.

    Returns
    -------
    bool
        Whether a warning was issued.

    Examples
    --------
    >>> import warnings
    >>> from hysteresis_ftc.iss import ISSWarning, quick_check, warn_unless_iss
    >>> from hysteresis_ftc.systems import zero_dynamics_example as example
    >>> report = quick_check(example.model(), a_box=example.A_BOX)
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     warned = warn_unless_iss(report)
    >>> warned, caught[0].category is ISSWarning
    (True, True)
    """
    if not isinstance(report, ISSReport):
        fail("warn_unless_iss", "report", "an ISSReport", report, TypeError)
    if report.verdict == "ISS":
        return False
    if report.verdict == "not ISS":
        head = f"ISS of {name} is refuted (verdict: 'not ISS')."
        tail = ("Assumption 4 of the paper needs ISS, so the design's guarantees do "
                "not apply.")
    else:
        ran = ", ".join(ev.layer for ev in report.layers) or "none"
        head = (f"ISS of {name} is not proved (verdict: {report.verdict!r}; layers "
                f"run: {ran}).")
        tail = ("Assumption 4 of the paper needs ISS; "
                "hysteresis_ftc.iss.check_zero_dynamics(model, a_box=...) runs every "
                "layer.")
        field = report.field
        sos_ran = any(ev.layer == "sos" for ev in report.layers)
        if not sos_ran and field is not None and field.polynomial and _cvxpy_missing():
            tail += f" Here {_SOS_EXTRA}."
    warnings.warn(ISSWarning(f"{head} {report.guarantee} {tail}"),
                  stacklevel=stacklevel + 1)
    return True
