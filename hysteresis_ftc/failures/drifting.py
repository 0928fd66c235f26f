"""An effectiveness that drifts in time, beyond Remark 1."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..declare import check_expr, fail
from ._base import AT, Failure

__all__ = ["Drifting", "EXAMPLE"]


@dataclass(frozen=True)
class Drifting(Failure):
    """An effectiveness that drifts in time from ``at`` on: ``u = rho(t) v``.

    Parameters
    ----------
    at : float, >= 0
        Instant the drift begins, in seconds.
    rho : sympy expression of ``t``
        The effectiveness ``rho(t)``; its values must stay in ``(0, 1]``,
        which :func:`hysteresis_ftc.simulate` checks on its horizon before
        the first step (for example ``1 - 0.6 * (1 - exp(-(t - 2)))``).
    t : sympy.Symbol, default=Symbol("t")
        The time symbol of ``rho``.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.failures import Drifting
    >>> t = sp.Symbol("t")
    >>> Drifting(at=2.0, rho=1 - (t - 2) / 20).describe()
    'drifting'
    """

    at: float
    rho: Any
    t: Any = None

    PARAMS: ClassVar = (AT,)

    def __post_init__(self) -> None:
        import sympy as sp

        self._check_fields()
        t = sp.Symbol("t") if self.t is None else self.t
        if not isinstance(t, sp.Symbol):
            fail("Drifting", "t", "a sympy Symbol", t, TypeError)
        rho = check_expr("Drifting", "rho", self.rho, "a sympy expression of t")
        if rho.free_symbols - {t}:
            fail("Drifting", "rho", f"an expression of {t} only", self.rho)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "rho", rho)

    @property
    def drift(self) -> tuple[Any, Any]:
        """``(rho, t)``: the effectiveness as an expression of time."""
        return self.rho, self.t

    def effectiveness_at(self, times: Any) -> np.ndarray:
        """``rho(t)`` at ``times`` (an array)."""
        import sympy as sp

        f = sp.lambdify(self.t, self.rho, modules="numpy")
        return np.broadcast_to(np.asarray(f(np.asarray(times, float)), float),
                               np.shape(times)).copy()

    def check_on(self, t0: float, t1: float, n: int = 2001) -> None:
        """Raise ``ValueError`` unless ``rho(t)`` stays in (0, 1] on ``[t0, t1]``."""
        if t1 <= t0:
            return
        times = np.linspace(t0, t1, n)
        r = self.effectiveness_at(times)
        bad = ~(np.isfinite(r) & (r > 0.0) & (r <= 1.0))
        if bad.any():
            k = int(np.argmax(bad))
            fail("Drifting", "rho", f"an effectiveness that stays in (0, 1] while the "
                 f"drift lasts; rho(t) = {self.rho} is {float(r[k])!r} at "
                 f"t = {times[k]:.6g} s", self.rho)

    def describe(self) -> str:
        """``"drifting"``."""
        return "drifting"

    @classmethod
    def from_spec(cls, fields: dict[str, Any], parse: Callable[[Any], Any]) -> Failure:
        """A study file gives ``rho`` as a string, an expression of ``t``."""
        import sympy as sp

        fields = dict(fields)
        if isinstance(fields.get("rho"), str):
            t = sp.Symbol("t")
            text = fields["rho"]
            try:
                fields["rho"] = sp.sympify(text, locals={"t": t})
            except (sp.SympifyError, SyntaxError, TypeError, ValueError) as exc:
                cause = getattr(exc, "base_exc", None) or exc  # sympify wraps the parser's
                why = " ".join(str(cause).split())
                raise ValueError(f"the drifting effectiveness rho = {text!r} is not an "
                                 f"expression of t ({type(cause).__name__}: {why})") from None
            fields["t"] = t
        return cls(**fields)


#: A typical failure as a study file writes it (its table without ``kind``):
#: ``Drifting.from_spec(EXAMPLE, ...)``.
EXAMPLE = {"at": 1.0, "rho": "1 - 0.3 * (1 - exp(-(t - 1)))"}
