"""Code generation: a closed loop compiled into one function, a controller exported as C.

:func:`~hysteresis_ftc.compile_loop` orders the stages of a loop's blocks once
(:class:`CompiledLoop`) and, when every block states its equations
symbolically, prints the whole loop as the straight-line source of one
Python module that numba compiles (:func:`generate_source`, :func:`load`).

:func:`export_c` prints the loop's digital controller, the step
:func:`digital_step` declares as data (:class:`DigitalStep`), as portable
C99 for a real-time target (:class:`CExport`); :meth:`CExport.load` builds
it on this machine for processor-in-the-loop runs (:class:`CompiledStep`,
``simulate_sampled(..., computer=)``). :func:`loop_source_c` prints a whole
loop's equations in C (what a Model Exchange FMU evaluates,
:func:`hysteresis_ftc.fmi.export_fmu`).
"""

from ._c import CPrinter as CPrinter, c_lines as c_lines, loop_source_c as loop_source_c
from ._clock import CLOCK as CLOCK, now as clock_now
from ._export import (
    COMPILE_FLAGS as COMPILE_FLAGS,
    CExport as CExport,
    CompiledStep as CompiledStep,
    CompilerError as CompilerError,
    c_compiler as c_compiler,
    export_c as export_c,
    shared_library as shared_library,
)
from ._ffi import intrinsics as ffi_intrinsics
from ._loop import (
    BACKENDS as BACKENDS,
    AlgebraicLoopError as AlgebraicLoopError,
    CompiledLoop as CompiledLoop,
    compile_loop as compile_loop,
    first_nonfinite as first_nonfinite,
)
from ._python import (
    STOPS as STOPS,
    generate_source as generate_source,
    load as load,
    numba_available as numba_available,
    parameters as parameters,
)
from ._sampled import (
    SAMPLED_STOPS as SAMPLED_STOPS,
    SAMPLED_WORK as SAMPLED_WORK,
    TOO_SMALL_STEP as TOO_SMALL_STEP,
    SampledModule as SampledModule,
    sampled_module as sampled_module,
    step_source as step_source,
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
           "first_nonfinite", "STOPS", "generate_source", "parameters", "load",
           "numba_available", "CLOCK", "clock_now", "ffi_intrinsics", "export_c", "CExport",
           "CompiledStep",
           "CompilerError", "COMPILE_FLAGS", "c_compiler", "shared_library", "digital_step",
           "DigitalStep", "Quantity", "Assignment", "NotExportableError", "identifier",
           "CPrinter", "c_lines", "loop_source_c", "sampled_module", "SampledModule",
           "step_source", "SAMPLED_WORK", "SAMPLED_STOPS", "TOO_SMALL_STEP"]
