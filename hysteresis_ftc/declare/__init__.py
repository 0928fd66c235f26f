"""Declare a block once: the toolbox's extension API.

A block of this toolbox is a :class:`control.NonlinearIOSystem` declared once,
by its parameters (with their domains) and its equations (sympy
expressions). Everything else is derived from that one declaration: the
factory's validation and messages, the ``Parameters`` section of its
docstring, scalar and vectorised code, the Jacobian, the source the loop
generator prints, the initial state, the events, and the names a study
varies. The Extending page of the user guide walks through a complete new
actuator model.

Declaring
    :class:`Law` (a family of blocks: parameters, ports, equations),
    :class:`Param` (one numeric parameter and its domain),
    :class:`Constraint` (a condition between parameters) and the decorator
    :func:`factory` (a factory's docstring and record, derived).
The block record
    the block record (:func:`block_info`), what a block knows about itself beyond its
    signals, read with :func:`block_info`; :func:`declared` and
    :func:`rebuild` read and remake a block from it.
python-control's ``params``
    :class:`DeclaredSystem`, the python-control system every declared block
    is, whose ``params`` are its parameters under keys that carry its name
    (:func:`param_key`: ``"actuator1.mu1"``; :func:`block_params`), and
    :func:`with_params`, a block or loop with new values.
The fast path
    :class:`Kernel`, :class:`Stage` and :class:`Symbolic`, what a block
    gives the loop compiler; :func:`kernel_of` reads it off any block.
Validation
    :func:`fail` and the ``check_*`` functions raise
    :class:`~hysteresis_ftc.errors.ParameterError` with the house message,
    so that a block of one's own reports bad input as the toolbox does.
"""

from ._kernel import (
    Kernel as Kernel,
    Stage as Stage,
    Symbolic as Symbolic,
    T as T,
    generic_kernel as generic_kernel,
    input_symbols as input_symbols,
    kernel_of as kernel_of,
    param_symbols as param_symbols,
    state_symbols as state_symbols,
)
from ._law import (
    BlockCode as BlockCode,
    Law as Law,
    compile_equations as compile_equations,
    declared as declared,
    factory as factory,
    real as real,
    rebuild as rebuild,
)
from ._params import (
    Constraint as Constraint,
    Param as Param,
    check_values as check_values,
    document as document,
)
from ._record import (
    BlockRecord as BlockRecord,
    Guard as Guard,
    attach as attach,
    block_info as block_info,
    discontinuous_blocks as discontinuous_blocks,
    record_of as record_of,
)
from ._system import (
    DeclaredSystem as DeclaredSystem,
    block_params as block_params,
    param_key as param_key,
    with_params as with_params,
)
from ._validation import (
    as_caller as as_caller,
    check_callable as check_callable,
    check_expr as check_expr,
    check_finite_expr as check_finite_expr,
    check_int as check_int,
    check_name as check_name,
    check_real as check_real,
    check_regular_at as check_regular_at,
    check_spd as check_spd,
    check_vector as check_vector,
    fail as fail,
)

__all__ = [
    "Law", "Param", "Constraint", "factory", "declared", "rebuild", "check_values",
    "document", "real", "BlockCode", "compile_equations",
    "BlockRecord", "Guard", "attach", "block_info", "record_of", "discontinuous_blocks",
    "DeclaredSystem", "block_params", "param_key", "with_params",
    "Kernel", "Stage", "Symbolic", "T", "state_symbols", "input_symbols",
    "param_symbols", "generic_kernel", "kernel_of",
    "fail", "as_caller", "check_real", "check_int", "check_vector", "check_spd",
    "check_name", "check_expr", "check_finite_expr", "check_callable",
    "check_regular_at",
]
