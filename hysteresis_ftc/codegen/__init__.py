"""Code generation: a closed loop compiled into one function.

:func:`~hysteresis_ftc.compile_loop` orders the stages of a loop's blocks once
(:class:`CompiledLoop`) and, when every block states its equations
symbolically, prints the whole loop as the straight-line source of one
Python module that numba compiles (:func:`generate_source`, :func:`load`).
"""

from ._clock import CLOCK as CLOCK, now as clock_now
from ._loop import (
    BACKENDS as BACKENDS,
    AlgebraicLoopError as AlgebraicLoopError,
    CompiledLoop as CompiledLoop,
    compile_loop as compile_loop,
    first_nonfinite as first_nonfinite,
)
from ._python import (
    generate_source as generate_source,
    load as load,
    numba_available as numba_available,
    parameters as parameters,
)

__all__ = ["compile_loop", "CompiledLoop", "AlgebraicLoopError", "BACKENDS",
           "first_nonfinite", "generate_source", "parameters", "load", "numba_available",
           "CLOCK", "clock_now"]
