"""A clock that compiled code reads: ``clock_gettime`` from numba, cacheable.

The right-hand side that CVODE calls (see :mod:`~hysteresis_ftc.simulation.drivers.cvode`)
checks the wall-clock ``timeout`` itself, since no Python runs during a
segment. ``numba.objmode`` could read Python's clock, but its block is
compiled again in every process (1.7 s measured), which a study's workers
would pay each; this intrinsic calls the C library's ``clock_gettime``
directly, so the generated module stays cached whole. Only where
:func:`time.clock_gettime` exists (Linux, macOS): elsewhere the generated
code checks no clock and the driver checks the time limit at the end of
each segment.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Callable

__all__ = ["CLOCK", "now", "monotonic_for"]

#: The clock's id, or ``None`` where ``clock_gettime`` is missing.
CLOCK = getattr(time, "CLOCK_MONOTONIC", None) if hasattr(time, "clock_gettime") else None


def now() -> float:
    """The time in seconds on the clock compiled code reads.

    Examples
    --------
    >>> from hysteresis_ftc.codegen import clock_now
    >>> start = clock_now()
    >>> clock_now() >= start
    True
    """
    # CLOCK is None only on a platform without clock_gettime (or CLOCK_MONOTONIC)
    return time.clock_gettime(CLOCK)  # type: ignore[arg-type]


def _intrinsic():
    from llvmlite import ir
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def monotonic(typingctx, clock_id):
        """``clock_gettime(clock_id)`` in seconds, as a float."""
        sig = types.float64(types.int64)

        def codegen(context, builder, signature, args):
            i64, i32, dbl = ir.IntType(64), ir.IntType(32), ir.DoubleType()
            timespec = ir.LiteralStructType([i64, i64])  # time_t, long on LP64
            ts = cgutils.alloca_once(builder, timespec)
            fnty = ir.FunctionType(i32, [i32, timespec.as_pointer()])
            fn = cgutils.get_or_insert_function(builder.module, fnty, "clock_gettime")
            builder.call(fn, [builder.trunc(args[0], i32), ts])
            sec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 0))
            nsec = builder.load(cgutils.gep_inbounds(builder, ts, 0, 1))
            return builder.fadd(builder.sitofp(sec, dbl),
                                builder.fmul(builder.sitofp(nsec, dbl), ir.Constant(dbl, 1e-9)))

        return sig, codegen

    return monotonic


def monotonic_for(backend: str) -> Callable[[int], float]:
    """``monotonic(clock_id)`` for the generated module run by ``backend``."""
    if backend == "numba":
        return _intrinsic()
    return lambda clock_id: time.clock_gettime(clock_id)
