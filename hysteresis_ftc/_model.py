"""Symbolic declaration of the plant class (1) of the paper."""

from __future__ import annotations

import hashlib

import sympy as sp

from ._validation import check_expr, fail

__all__ = ["StrictFeedbackModel"]

_CALLER = "StrictFeedbackModel"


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
        fail(_CALLER, name, f"a sequence of {rows} rows (got {len(value)})", value)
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


def _check_depends(name, expr, allowed, what):
    extra = expr.free_symbols - set(allowed)
    if extra:
        names = ", ".join(sorted(str(s) for s in extra))
        raise ValueError(
            f"The {name!r} parameter of {_CALLER} may depend on {what} only; "
            f"it depends on {names}. Got {expr!r} instead.")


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
        The known input gains ``beta_j(x)``, which must not vanish.
    b_sign : sequence of m values in {-1, +1}
        The known signs of the unknown ``b_j``.
    phi0 : expression of ``x`` and ``xi``, default=0
        The known drift ``phi_0`` of the last equation.
    delta : expression of ``x`` and ``t``, default=0
        The known bound ``|eta(x, t)| <= delta(x, t)``.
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

    def __init__(self, *, x, phi, beta, b_sign, phi0=0, delta=0, xi=(),
                 psi=(), phi_xi=None, t=None, name="model"):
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

        self.phi = _matrix("phi", phi, self.rho)
        self.q = self.phi.shape[1]
        for i in range(self.rho):
            for j in range(self.q):
                _check_depends(f"phi[{i}]", self.phi[i, j], self.x[: i + 1],
                               "x_1 .. x_%d (strict feedback)" % (i + 1))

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

        if isinstance(b_sign, (str, bytes)) or not isinstance(b_sign, (list, tuple)):
            fail(_CALLER, "b_sign", f"a sequence of {self.m} values in {{-1, +1}}",
                 b_sign, TypeError)
        if len(b_sign) != self.m or any(
                isinstance(s, bool) or s not in (-1, 1) for s in b_sign):
            fail(_CALLER, "b_sign", f"a sequence of {self.m} values in {{-1, +1}}",
                 b_sign)
        self.b_sign = tuple(int(s) for s in b_sign)

        self.phi0 = _expr("phi0", phi0)
        _check_depends("phi0", self.phi0, self.x + self.xi, "x and xi")
        self.delta = _expr("delta", delta)
        _check_depends("delta", self.delta, self.x + (t,), "x and t")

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
    def nz(self):
        """Number of zero-dynamics states."""
        return len(self.xi)

    @property
    def n(self):
        """Plant order, ``rho + nz``."""
        return self.rho + self.nz

    def zero_dynamics(self):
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

    def structure_text(self):
        """The model's structure as canonical text: what :meth:`structure_key` digests.

        Every symbol (with its assumptions) and expression of the
        declaration, by ``sympy.srepr``, in a fixed order; the ``name``
        (a label) is left out.
        """
        parts = [("x", self.x), ("xi", self.xi), ("t", self.t),
                 ("phi", self.phi), ("beta", self.beta), ("b_sign", self.b_sign),
                 ("phi0", self.phi0), ("delta", self.delta), ("psi", self.psi),
                 ("phi_xi", self.phi_xi)]
        return "\n".join(["StrictFeedbackModel 1"]
                         + [f"{k}: {sp.srepr(v)}" for k, v in parts])

    def structure_key(self):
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
        return hashlib.sha256(self.structure_text().encode()).hexdigest()[:32]

    def __repr__(self):
        return (f"StrictFeedbackModel(name={self.name!r}, rho={self.rho}, "
                f"q={self.q}, m={self.m}, nz={self.nz})")
