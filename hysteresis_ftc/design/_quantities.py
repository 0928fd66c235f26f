"""Which equation of the paper each named quantity of the design comes from.

The design's program (:func:`~hysteresis_ftc.design_backstepping`) names its
quantities after the paper's symbols (``z2``, ``alpha1``, ``dalpha1_dx1``,
``omega2_1``, ``tau2_1``, ``uc1``); :func:`equation_of` says where each is
defined, so that printed code can cite it.
"""

from __future__ import annotations

import re

__all__ = ["equation_of"]

_NUMBERED = re.compile(r"^(phi|beta|z|alpha|omega|tau|uc|uc_dot|dalpha)(\d+)")


def equation_of(name: str, rho: int) -> str:
    """The equation of the paper (or the Theory page's item) defining ``name``.

    Parameters
    ----------
    name : str
        A quantity of the design's program, without the leading underscore
        (``"z2"``, ``"dalpha1_dx1"``, ``"beta_sq"``).
    rho : int
        The relative degree: the last step's quantities come from (8) and
        (9), the others' from (6).

    Returns
    -------
    str
        For example ``"(5)"``, ``"(8)"``, ``"Theory, item 5"``; ``""`` for an
        intermediate without a name of its own (``v17``).

    Examples
    --------
    >>> from hysteresis_ftc.design import equation_of
    >>> equation_of("z2", 2), equation_of("alpha1", 2), equation_of("alpha2", 2)
    ('(5)', '(6)', '(8)')
    """
    fixed = {"delta": "(8)", "beta_sq": "(8)", "phi0": "(8)", "g": "(8)",
             "g_dot": "(8)", "k_omega": "(10)-(11)",
             "K_robust": "(8), sign-robust variant", "switch": "(8), sign-robust variant"}
    base = re.sub(r"_\d+$", "", name) if name not in fixed else name
    if base in fixed:
        return fixed[base]
    m = _NUMBERED.match(name)
    if m is None:
        return ""
    kind, i = m.group(1), int(m.group(2))
    if kind in ("phi", "beta"):
        return "(1)"
    if kind == "z":
        return "(5)"
    if kind == "uc":
        return "(11)"
    if kind == "uc_dot":
        return "Theory, item 5"
    if kind == "dalpha":  # the partials of alpha_i serve step i + 1
        return "(8)" if i + 1 == rho else "(6)"
    if kind == "alpha":
        return "(8)" if i == rho else "(6)"
    return "(9)" if i == rho else "(6)"  # omega_i, tau_i
