"""Pointers and C calls for compiled code: what lets numba drive SUNDIALS.

The direct CVODE path (:mod:`~hysteresis_ftc.simulation.drivers._sundials`)
hands CVODE the loop's right-hand side and Jacobian as C functions
(``numba.cfunc``) and steps it to the output times from compiled code, so
that no Python runs per solver step, not even the call back. The compiled
code holds the addresses of the SUNDIALS functions it calls as integers
passed in at run time, never as constants: a function that embedded an
address would differ from one process to the next and could not be cached,
and these are (the loop's module like the rest of it, the stepping loop in
the toolbox's own cache). The intrinsics are built when numba is first
needed and given to the generated module by
:func:`~hysteresis_ftc.codegen.load`, as :mod:`~hysteresis_ftc.codegen._clock`'s
clock is.
"""

from __future__ import annotations

import functools
from typing import Any

__all__ = ["intrinsics"]


@functools.lru_cache(maxsize=1)
def intrinsics() -> dict[str, Any]:
    """The numba intrinsics through which compiled code follows pointers and calls C.

    Returns
    -------
    dict
        ``"pointer"``: ``pointer(address)``, the ``void*`` at the integer
        ``address``; ``"call_pointer"``: ``call_pointer(function, argument)``
        calls the C function at the integer ``function`` that takes one
        pointer and returns one (``N_VGetArrayPointer``,
        ``SUNDenseMatrix_Data``); ``"call_cvode"``: ``call_cvode(function,
        mem, tout, yout, tret, itask)`` calls ``CVode``. Usable in
        ``numba.njit`` and ``numba.cfunc`` code only (numba is imported
        on the first call).

    Examples
    --------
    >>> from hysteresis_ftc.codegen import ffi_intrinsics
    >>> sorted(ffi_intrinsics())
    ['call_cvode', 'call_pointer', 'pointer']
    """
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    void_p = ir.IntType(8).as_pointer()

    @intrinsic
    def pointer(typingctx, address):
        sig = types.voidptr(types.int64)

        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], void_p)
        return sig, codegen

    @intrinsic
    def call_pointer(typingctx, function, argument):
        sig = types.voidptr(types.int64, types.voidptr)

        def codegen(context, builder, signature, args):
            fnty = ir.FunctionType(void_p, [void_p])
            fn = builder.inttoptr(args[0], fnty.as_pointer())
            return builder.call(fn, [args[1]])
        return sig, codegen

    @intrinsic
    def call_cvode(typingctx, function, mem, tout, yout, tret, itask):
        sig = types.int32(types.int64, types.voidptr, types.float64, types.voidptr,
                          types.voidptr, types.int32)

        def codegen(context, builder, signature, args):
            fnty = ir.FunctionType(ir.IntType(32), [void_p, ir.DoubleType(), void_p,
                                                    ir.DoubleType().as_pointer(),
                                                    ir.IntType(32)])
            fn = builder.inttoptr(args[0], fnty.as_pointer())
            tret_p = builder.bitcast(args[4], ir.DoubleType().as_pointer())
            return builder.call(fn, [args[1], args[2], args[3], tret_p, args[5]])
        return sig, codegen

    return {"pointer": pointer, "call_pointer": call_pointer, "call_cvode": call_cvode}
