"""Symbolic declaration of the plant class (1) of the paper."""

from __future__ import annotations

import functools
import hashlib
import json
import warnings
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from ..declare import check_expr, fail

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Sequence

    from ..declare import Guard

__all__ = ["StrictFeedbackModel", "BETA_FLOOR", "require_known_signs"]

_CALLER = "StrictFeedbackModel"

#: Smallest ``|beta_j(x)|`` a run accepts: below it (or when ``beta_j``
#: changes sign between two solver steps) :func:`hysteresis_ftc.simulate`
#: stops with a :class:`~hysteresis_ftc.SimulationError` naming ``beta_j``,
#: since the controller divides by it.
BETA_FLOOR = 1e-6


def _symbols(name, value, *, allow_empty=False):
    if isinstance(value, sp.Symbol):
        value = [value]
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple, sp.Matrix)):
        fail(_CALLER, name, "a sequence of sympy Symbols", value, TypeError)
    items = tuple(value)
    if not items and not allow_empty:
        fail(_CALLER, name, "a non-empty sequence of sympy Symbols", value)
    if not all(isinstance(s, sp.Symbol) for s in items):
        fail(_CALLER, name, "a sequence of sympy Symbols", value, TypeError)
    if len(set(items)) != len(items):
        fail(_CALLER, name, "a sequence of distinct sympy Symbols", value)
    return items


def _expr(name, value):
    return check_expr(_CALLER, name, value)


def _matrix(name, value, rows, cols=None):
    """Parse ``value`` as a ``rows x cols`` matrix of expressions.

    Each row may be a scalar when ``cols`` is 1 or unknown (then q = 1).
    """
    if isinstance(value, sp.MatrixBase):
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        fail(_CALLER, name, f"a sequence of {rows} rows of expressions", value,
             TypeError)
    if len(value) != rows:
        fail(_CALLER, name, f"a sequence of {rows} rows (got {len(value)})"
             + (", one per state in 'x'" if name == "phi" else ""), value)
    parsed = []
    for i, row in enumerate(value):
        if isinstance(row, (list, tuple, sp.MatrixBase)):
            row = list(row)
        else:
            row = [row]
        parsed.append([_expr(f"{name}[{i}]", e) for e in row])
    widths = {len(r) for r in parsed}
    if len(widths) > 1:
        fail(_CALLER, name, "rows of equal length", value)
    width = widths.pop() if widths else (cols or 1)
    if cols is not None and width != cols:
        fail(_CALLER, name, f"rows of length q = {cols}", value)
    return sp.Matrix(rows, width, lambda i, j: parsed[i][j])


@functools.lru_cache(maxsize=64)
def _beta_function(model):
    """``beta_j(x)`` of ``model`` as one compiled function (kept per model)."""
    return sp.lambdify(model.x, list(model.beta), modules="math")


@functools.lru_cache(maxsize=64)
def _beta_arrays(model):
    """``beta_j`` of ``model`` over arrays of states, as rows of one array."""
    fun = sp.lambdify(model.x, list(model.beta), modules="numpy")

    def rows(X):
        with np.errstate(all="ignore"):
            return np.array(np.broadcast_arrays(*fun(*X), X[0])[:-1], dtype=float)

    return rows


def _sample(points):
    """One point of a sympy set of real solutions, or ``None`` if it has none."""
    if points is sp.S.EmptySet:
        return None
    if isinstance(points, sp.FiniteSet):
        real = [p for p in points.args if p.is_real]
        return min(real, key=lambda p: (abs(float(p)), float(p))) if real else None
    if isinstance(points, sp.Union):
        found = [p for p in map(_sample, points.args) if p is not None]
        return min(found, key=lambda p: abs(float(p))) if found else None
    if isinstance(points, sp.ImageSet):
        try:
            return points.lamda(0)
        except Exception:  # noqa: BLE001 - a set sympy cannot sample
            return None
    if isinstance(points, sp.Interval):
        for end in (points.inf, points.sup):
            if end.is_finite:
                return end
        return sp.Integer(0)
    return None  # a ConditionSet: sympy cannot tell


def _real_zero(expr, xs):
    """``"x1 = 0"``-like text of a real zero of ``expr`` that sympy finds, or ``None``.

    Along each axis through the origin (the other states at 0), with
    ``solveset`` over the reals; a zero elsewhere is left to the run-time
    guard (:meth:`StrictFeedbackModel.beta_guard`).
    """
    free = [s for s in xs if s in expr.free_symbols]
    for s in free:
        others = {o: 0 for o in free if o is not s}
        axis = expr.subs(others)
        try:
            if axis.is_zero:
                point = sp.Integer(0)
            else:
                point = _sample(sp.solveset(axis, s, domain=sp.S.Reals))
        except Exception:  # noqa: BLE001 - sympy cannot solve it: no warning
            continue
        if point is not None:
            return ", ".join(f"{v} = {val}" for v, val in [(s, point), *others.items()])
    return None


def _check_depends(name, expr, allowed, what):
    extra = expr.free_symbols - set(allowed)
    if extra:
        names = ", ".join(sorted(str(s) for s in extra))
        fail(_CALLER, name, f"an expression of {what} only (it depends on {names})", expr)


def structure_digest(text: str) -> str:
    """The :meth:`StrictFeedbackModel.structure_key` of a model whose
    :meth:`~StrictFeedbackModel.structure_text` is ``text``."""
    return hashlib.sha256(text.encode()).hexdigest()[:32]


class StrictFeedbackModel:
    """A plant of the strict-feedback class (1), declared once in sympy.

    .. math::

        \\dot x_i &= x_{i+1} + a^T \\varphi_i(\\bar x_i), \\quad i < \\rho \\\\
        \\dot x_\\rho &= \\varphi_0(x, \\xi) + a^T \\varphi_\\rho(\\bar x_\\rho)
            + \\sum_j b_j \\beta_j(x) u_j + d(t) + \\eta(x, t) \\\\
        \\dot \\xi &= \\psi(x, \\xi) + \\Phi(x, \\xi)\\, a, \\qquad y = x_1

    The declaration holds only what the paper lets the controller know:
    the regressors, the input gains ``beta_j``, the signs of ``b_j``, the
    bound ``delta`` on the modelling error and the zero dynamics. The true
    ``a``, ``b``, ``eta`` and ``d`` are given to the plant block only.

    Parameters
    ----------
    x : sequence of sympy.Symbol, length rho >= 1
        The chain states ``x_1 .. x_rho``.
    phi : sequence of rho rows, each q expressions (or one expression if q = 1)
        Row ``i`` is ``phi_(i+1)^T``; it may depend on ``x_1 .. x_(i+1)``
        only (the strict-feedback structure, checked).
    beta : sequence of m expressions of ``x``
        The known input gains ``beta_j(x)``, which must not vanish: the
        controller divides by them. A ``beta_j`` in which sympy finds a
        real zero (along the axes through the origin) gives a
        ``UserWarning``, and a run stops with a
        :class:`~hysteresis_ftc.SimulationError` naming ``beta_j`` when
        ``|beta_j(x)|`` falls below :data:`~hysteresis_ftc.design.BETA_FLOOR` (``1e-6``) or changes
        sign between two solver steps (:meth:`beta_guard`, which the plant
        block records).
    b_sign : sequence of m values in {-1, +1}, or None
        The known signs of the unknown ``b_j`` (the plant class (1) assumes them).
        ``None`` declares the control directions unknown: the controllers
        that divide by a known sign refuse such a model, and
        :func:`~hysteresis_ftc.blocks.nussbaum_controller`, whose Nussbaum
        gain finds the direction, takes it.
    phi0 : expression of ``x`` and ``xi``, default=0
        The known drift ``phi_0`` of the last equation.
    delta : expression of ``x`` and ``t``, >= 0, default=0
        The known bound ``|eta(x, t)| <= delta(x, t)`` (a negative constant
        is refused).
    xi : sequence of sympy.Symbol, default=()
        Zero-dynamics states.
    psi : sequence of len(xi) expressions of ``x, xi``, default=()
        Known part of the zero dynamics.
    phi_xi : len(xi) rows of q expressions of ``x, xi``, default=zeros
        Regressor of the zero dynamics, ``xi' = psi + phi_xi a``.
    t : sympy.Symbol, default=Symbol("t")
        The time symbol used in ``delta`` (and in the plant's ``eta``).
    name : str, default="model"
        A label used in messages and plots.

    Examples
    --------
    The plant (25) of Section 5:

    >>> import sympy as sp
    >>> from hysteresis_ftc import StrictFeedbackModel
    >>> x1, x2 = sp.symbols("x1 x2")
    >>> model = StrictFeedbackModel(
    ...     x=[x1, x2], phi=[1 + x1**2, 1 + sp.sin(x1)],
    ...     beta=[1.9 + 0.1 * sp.sin(x1), sp.exp(x1)], b_sign=[1, 1],
    ...     delta=0.4 * x1**2)
    >>> model.rho, model.q, model.m
    (2, 1, 2)
    """

    def __init__(self, *, x: sp.Symbol | Sequence[sp.Symbol],
                 phi: (sp.Expr | float | Sequence[sp.Expr | float | Sequence[sp.Expr | float]]
                       | sp.MatrixBase),
                 beta: Sequence[sp.Expr | float], b_sign: Sequence[int] | None,
                 phi0: sp.Expr | float = 0, delta: sp.Expr | float = 0,
                 xi: sp.Symbol | Sequence[sp.Symbol] = (),
                 psi: Sequence[sp.Expr | float] | sp.MatrixBase = (),
                 phi_xi: (Sequence[sp.Expr | float | Sequence[sp.Expr | float]]
                          | sp.MatrixBase | None) = None,
                 t: sp.Symbol | None = None, name: str = "model") -> None:
        if not isinstance(name, str) or not name:
            fail(_CALLER, "name", "a non-empty string", name, TypeError)
        self.name = name
        self.x = _symbols("x", x)
        self.xi = _symbols("xi", xi, allow_empty=True)
        if t is None:
            t = sp.Symbol("t")
        if not isinstance(t, sp.Symbol):
            fail(_CALLER, "t", "a sympy Symbol", t, TypeError)
        self.t = t
        clash = (set(self.x) & set(self.xi)) | ({t} & (set(self.x) | set(self.xi)))
        if clash:
            fail(_CALLER, "xi", "symbols distinct from x and t", xi)
        self.rho = len(self.x)
        rows = (phi.rows if isinstance(phi, sp.MatrixBase) else
                len(phi) if isinstance(phi, (list, tuple)) else 1)
        if isinstance(x, sp.Symbol) and rows > 1:
            fail(_CALLER, "x", f"a sequence of {rows} sympy Symbols, one per row of "
                 "'phi' (a single Symbol declares one state)", x)

        self.phi = _matrix("phi", phi, self.rho)
        self.q = self.phi.shape[1]
        for i in range(self.rho):
            for j in range(self.q):
                _check_depends(f"phi[{i}]", self.phi[i, j], self.x[: i + 1],
                               f"x_1 .. x_{i + 1} (strict feedback)")

        if isinstance(beta, (str, bytes)) or not isinstance(beta, (list, tuple)):
            fail(_CALLER, "beta", "a sequence of m >= 1 expressions of x", beta,
                 TypeError)
        if not beta:
            fail(_CALLER, "beta", "a sequence of m >= 1 expressions of x", beta)
        self.beta = tuple(_expr(f"beta[{j}]", b) for j, b in enumerate(beta))
        for j, b in enumerate(self.beta):
            _check_depends(f"beta[{j}]", b, self.x, "x")
            if b.is_zero:
                fail(_CALLER, f"beta[{j}]", "a nonvanishing function of x", b)
        self.m = len(self.beta)
        for j, b in enumerate(self.beta):
            where = _real_zero(b, self.x)
            if where is not None:
                warnings.warn(
                    f"The 'beta[{j}]' parameter of {_CALLER} can vanish: {b} is 0 at "
                    f"{where}. The controller divides by it; a run stops with a "
                    f"SimulationError when |beta[{j}]| falls below BETA_FLOOR = "
                    f"{BETA_FLOOR:g} or changes sign.", UserWarning, stacklevel=2)

        signs = (f"a sequence of {self.m} values in {{-1, +1}}, or None (unknown "
                 "control directions)")
        if b_sign is not None and (isinstance(b_sign, (str, bytes))
                                   or not isinstance(b_sign, (list, tuple))):
            fail(_CALLER, "b_sign", signs, b_sign, TypeError)
        if b_sign is not None and (len(b_sign) != self.m or any(
                isinstance(s, bool) or s not in (-1, 1) for s in b_sign)):
            fail(_CALLER, "b_sign", signs, b_sign)
        self.b_sign = None if b_sign is None else tuple(int(s) for s in b_sign)

        self.phi0 = _expr("phi0", phi0)
        _check_depends("phi0", self.phi0, self.x + self.xi, "x and xi")
        self.delta = _expr("delta", delta)
        _check_depends("delta", self.delta, self.x + (t,), "x and t")
        if self.delta.is_extended_negative or (
                self.delta.is_number and self.delta.is_comparable and self.delta < 0):
            fail(_CALLER, "delta", "a bound >= 0 (|eta(x, t)| <= delta(x, t))", delta)

        nz = len(self.xi)
        if isinstance(psi, (str, bytes)) or not isinstance(psi, (list, tuple, sp.MatrixBase)):
            fail(_CALLER, "psi", f"a sequence of {nz} expressions", psi, TypeError)
        if len(psi) != nz:
            fail(_CALLER, "psi", f"a sequence of len(xi) = {nz} expressions", psi)
        self.psi = sp.Matrix(nz, 1, [_expr(f"psi[{i}]", p) for i, p in enumerate(psi)])
        if phi_xi is None:
            self.phi_xi = sp.zeros(nz, self.q)
        elif nz == 0:
            fail(_CALLER, "phi_xi", "None when there are no zero-dynamics states",
                 phi_xi)
        else:
            self.phi_xi = _matrix("phi_xi", phi_xi, nz, self.q)
        for i in range(nz):
            _check_depends(f"psi[{i}]", self.psi[i], self.x + self.xi, "x and xi")
            for j in range(self.q):
                _check_depends(f"phi_xi[{i}]", self.phi_xi[i, j],
                               self.x + self.xi, "x and xi")
        self.a_symbols = tuple(sp.symbols(f"a1:{self.q + 1}"))

    @property
    def known_signs(self) -> bool:
        """Whether the signs of ``b_j`` are declared (``b_sign`` is not ``None``)."""
        return self.b_sign is not None

    @property
    def nz(self) -> int:
        """Number of zero-dynamics states."""
        return len(self.xi)

    @property
    def n(self) -> int:
        """Plant order, ``rho + nz``."""
        return self.rho + self.nz

    def zero_dynamics(self) -> tuple[sp.Matrix, tuple[sp.Symbol, ...],
                                     tuple[sp.Symbol, ...], tuple[sp.Symbol, ...]]:
        """The zero-dynamics field of Assumption 4.

        Returns
        -------
        f : sympy.Matrix, shape (nz, 1)
            ``psi(x, xi) + phi_xi(x, xi) a`` with ``a`` as ``a_symbols``.
        xi, x, a : tuple of sympy.Symbol
            The state, the input (the chain states) and the parameters.
        """
        a = sp.Matrix(self.a_symbols)
        return self.psi + self.phi_xi * a, self.xi, self.x, self.a_symbols

    def beta_guard(self, floor: float | None = None) -> Guard:
        """A guard for :func:`hysteresis_ftc.declare.attach`: ``beta_j`` must not vanish.

        ``guard(t, x, x_prev)`` on the plant's states (``x_1 .. x_rho``
        first) returns a message when some ``|beta_j(x)|`` is below
        ``floor`` (:data:`~hysteresis_ftc.design.BETA_FLOOR` by default) or ``beta_j`` has changed
        sign since ``x_prev`` (it crossed zero within the step), else
        ``None``.
        """
        floor = BETA_FLOOR if floor is None else float(floor)
        rho = self.rho
        fun = _beta_function(self)

        def guard(t, x, x_prev):
            now = fun(*x[:rho])
            before = fun(*x_prev[:rho]) if x_prev is not None else now
            for j, (b, b0) in enumerate(zip(now, before)):
                if not abs(b) >= floor:
                    return (f"|beta[{j}]| = |{self.beta[j]}| = {abs(b):.3g} fell below "
                            f"the floor {floor:g} (the controller divides by beta[{j}])")
                if (b > 0) != (b0 > 0):
                    return (f"beta[{j}] = {self.beta[j]} changed sign (from {b0:.3g} to "
                            f"{b:.3g}): it vanished within the step (the controller "
                            f"divides by beta[{j}])")
            return None

        rows = _beta_arrays(self)

        def first_trip(t, X, x_before):
            """The first column of ``X`` (states over time, ``x_before`` the one
            before) at which ``guard`` trips, or ``None``: the same tests at
            once over an array."""
            B = rows(np.asarray(X, dtype=float)[:rho])
            B0 = np.column_stack([rows(np.asarray(x_before, dtype=float)[:rho, None]),
                                  B[:, :-1]])
            bad = ~(np.abs(B) >= floor) | ((B > 0) != (B0 > 0))
            hits = np.flatnonzero(bad.any(axis=0))
            return int(hits[0]) if hits.size else None

        guard.first_trip = first_trip  # type: ignore[attr-defined]  # see Guard
        return guard

    def describe(self) -> dict[str, str | list[str] | list[int] | None]:
        """The declaration as a JSON-ready dict of strings (``sympy.srepr``).

        Two models with the same description are the same model; a study's
        fingerprint uses it.
        """
        def text(e):
            return sp.srepr(e)

        return {"name": self.name, "x": [text(s) for s in self.x],
                "xi": [text(s) for s in self.xi], "t": text(self.t),
                "phi": text(self.phi), "beta": [text(b) for b in self.beta],
                "b_sign": None if self.b_sign is None else list(self.b_sign),
                "phi0": text(self.phi0),
                "delta": text(self.delta), "psi": text(self.psi),
                "phi_xi": text(self.phi_xi)}

    def structure_text(self) -> str:
        """The model's structure as canonical text: what :meth:`structure_key` digests.

        :meth:`describe` (every symbol, with its assumptions, and every
        expression of the declaration, by ``sympy.srepr``) without the
        ``name``, a label, as JSON with sorted keys.
        """
        described = {k: v for k, v in self.describe().items() if k != "name"}
        return json.dumps({"StrictFeedbackModel": 1, **described}, sort_keys=True)

    def structure_key(self) -> str:
        """A digest of the model's structure, the same in every process.

        Two models have the same key exactly when their declarations are
        equal (symbols, assumptions, expressions, signs; the ``name`` aside),
        whatever the objects. The design's disk cache, the generated code
        of the controller and the studies' fingerprints are keyed by it, so
        a changed model never meets a design derived for another.

        Returns
        -------
        str
            32 hexadecimal digits (a truncated SHA-256 of
            :meth:`structure_text`).
        """
        return structure_digest(self.structure_text())

    def __repr__(self):
        return (f"StrictFeedbackModel(name={self.name!r}, rho={self.rho}, "
                f"q={self.q}, m={self.m}, nz={self.nz})")


def require_known_signs(caller: str, model: StrictFeedbackModel) -> StrictFeedbackModel:
    """``model``, if it declares the signs of ``b_j``; else the house error.

    The paper's law (11) multiplies by ``sign(b_j)``, and so do the designs
    built on it; a model declared with ``b_sign=None`` (unknown control
    directions) is refused by them, naming ``caller`` and the one
    controller that takes it.

    Parameters
    ----------
    caller : str
        The function the user called (named in the message).
    model : StrictFeedbackModel

    Returns
    -------
    StrictFeedbackModel
        ``model`` itself.

    Raises
    ------
    hysteresis_ftc.errors.ParameterError
        If ``model.b_sign`` is ``None``.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.design import StrictFeedbackModel, require_known_signs
    >>> x1 = sp.Symbol("x1")
    >>> model = StrictFeedbackModel(x=[x1], phi=[x1], beta=[1], b_sign=None)
    >>> try:
    ...     require_known_signs("backstepping_controller", model)
    ... except ValueError as exc:
    ...     print(exc.caller, exc.parameter)
    backstepping_controller model
    """
    if model.b_sign is None:
        fail(caller, "model", "a StrictFeedbackModel with known control directions "
             "(b_sign): its law multiplies by sign(b_j), and this model declares them "
             "unknown (b_sign=None); nussbaum_controller does not need them", model)
    return model
