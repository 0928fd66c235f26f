"""Code generation: a closed loop compiled into one function, a controller exported as C.

:func:`~hysteresis_ftc.compile_loop` orders the stages of a loop's blocks once
(:class:`CompiledLoop`) and, when every block states its equations
symbolically, prints the whole loop as the straight-line source of one
Python module that numba compiles (:func:`generate_source`, :func:`load`).

:func:`export_c` prints the loop's digital controller, the step
:func:`digital_step` declares as data (:class:`DigitalStep`), as portable
C99 for a real-time target (:class:`CExport`); :meth:`CExport.load` builds
it on this machine for processor-in-the-loop runs (:class:`CompiledStep`,
``simulate_sampled(..., computer=)``).
"""

from ._c import CPrinter as CPrinter, c_lines as c_lines
from ._clock import CLOCK as CLOCK, now as clock_now
from ._export import (
    COMPILE_FLAGS as COMPILE_FLAGS,
    CExport as CExport,
    CompiledStep as CompiledStep,
    CompilerError as CompilerError,
    c_compiler as c_compiler,
    export_c as export_c,
)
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
from ._step import (
    Assignment as Assignment,
    DigitalStep as DigitalStep,
    NotExportableError as NotExportableError,
    Quantity as Quantity,
    digital_step as digital_step,
    identifier as identifier,
)

__all__ = ["compile_loop", "CompiledLoop", "AlgebraicLoopError", "BACKENDS",
           "first_nonfinite", "generate_source", "parameters", "load", "numba_available",
           "CLOCK", "clock_now", "export_c", "CExport", "CompiledStep", "CompilerError",
           "COMPILE_FLAGS", "c_compiler", "digital_step", "DigitalStep", "Quantity",
           "Assignment", "NotExportableError", "identifier", "CPrinter", "c_lines"]
