"""Fast evaluation protocol of a block, used by :func:`~hysteresis_ftc.compile_loop`.

A python-control system evaluates its outputs as one function of numpy
arrays. A :class:`Kernel` says more about a block of this package:

* its outputs come in *stages*, each a function of some of the inputs
  only (the controller's command ``uc`` does not depend on the plant's
  ``x_dot``; only its rate ``uc_dot`` does), which lets a loop with
  feedthrough in both directions be evaluated in one ordered pass;
* every function takes and returns plain Python lists of floats, with no
  per-call numpy overhead on scalars;
* optional vectorised variants evaluate all time points at once, and an
  optional Jacobian serves the stiff solvers;
* a :class:`~hysteresis_ftc.declare.Symbolic` form gives the block's equations as sympy
  expressions in canonical symbols (:data:`T`, :func:`state_symbols`,
  :func:`input_symbols`, :func:`param_symbols`), from which
  :func:`~hysteresis_ftc.codegen.generate_source` prints the whole loop as one function.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

__all__ = ["Kernel", "Stage", "Symbolic", "T", "state_symbols", "input_symbols",
           "param_symbols", "generic_kernel", "kernel_of"]


#: The time symbol of every :class:`~hysteresis_ftc.declare.Symbolic` block.
T = sp.Symbol("_T", real=True)


def state_symbols(n: int) -> tuple[sp.Symbol, ...]:
    """Canonical symbols ``_X0 .. _X{n-1}`` of a block's states.

    Examples
    --------
    >>> from hysteresis_ftc.declare import state_symbols
    >>> state_symbols(2)
    (_X0, _X1)
    """
    return tuple(sp.Symbol(f"_X{i}", real=True) for i in range(n))


def input_symbols(n: int) -> tuple[sp.Symbol, ...]:
    """Canonical symbols ``_U0 .. _U{n-1}`` of a block's inputs.

    Examples
    --------
    >>> from hysteresis_ftc.declare import input_symbols
    >>> input_symbols(2)
    (_U0, _U1)
    """
    return tuple(sp.Symbol(f"_U{i}", real=True) for i in range(n))


def param_symbols(n: int) -> tuple[sp.Symbol, ...]:
    """Canonical symbols ``_P0 .. _P{n-1}`` of a block's parameters.

    Examples
    --------
    >>> from hysteresis_ftc.declare import param_symbols
    >>> param_symbols(3)
    (_P0, _P1, _P2)
    """
    return tuple(sp.Symbol(f"_P{i}", real=True) for i in range(n))


@dataclass(frozen=True)
class Symbolic:
    """A block's equations in canonical symbols, for code generation.

    Attributes
    ----------
    key : hashable
        Identifies the expressions up to the parameter values: two blocks
        with equal keys must build equal expressions. Generated code is
        cached by it, so a study that rebuilds its loop for every run
        generates and compiles once.
    params : tuple of float
        Values of ``_P0, _P1, ...`` for this block.
    build : callable
        ``build() -> (outputs, update)``: sympy expressions of the block
        outputs (all of them, in output order) and of the state derivative
        (``None`` without states), in :data:`T`, :func:`state_symbols`,
        :func:`input_symbols` and :func:`param_symbols`. Called once per key.
        A third item, when present, is the block's own straight-line
        program, ``(_C<k>, expression)`` assignments in order, in which the
        outputs are written (the controller's design).
    memory_build : callable or None
        ``memory_build() -> (event, memory)`` for a block with a memory
        (see :class:`Kernel`): the event signal and the projected states,
        in the same symbols.
    labels : callable or None
        ``labels() -> dict``: readable names for printed code, mapping the
        name of a parameter ``_P<k>`` or of a temporary ``_C<k>`` of the
        block's program to ``(name, note)``: the quantity's name
        (``"z2"``, ``"Gamma[0,0]"``) and what it is (the paper's equation
        number, or ``""``). Printers for people (C for targets, see
        :func:`hysteresis_ftc.codegen.export_c`) make identifiers of them;
        symbols without a label keep a generic name.

    Examples
    --------
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> from hysteresis_ftc.declare import Symbolic, kernel_of
    >>> symbolic = kernel_of(bouc_wen_actuator(name="actuator1")).symbolic
    >>> isinstance(symbolic, Symbolic), symbolic.params
    (True, (1.0, 1.0, 1.0, 0.0, 1.0))
    >>> symbolic.build()  # outputs and update in the canonical symbols
    ([_P0*_U0 + _P1*_X0], [-_P2*_X0*Abs(_U1) - _P3*_U1*Abs(_X0) + _U1])
    """

    key: object
    params: tuple
    build: object
    memory_build: object = None
    labels: object = None


@dataclass(frozen=True)
class Stage:
    """Some outputs of a block as a function of some of its inputs.

    Attributes
    ----------
    outputs : tuple of int
        Indices of the block outputs this stage computes, in the order the
        function returns them.
    inputs : tuple of int
        Indices of the block inputs the stage reads (others may be stale).
    fn : callable
        ``fn(t, xs, us) -> list`` on Python floats.
    vfn : callable or None
        ``vfn(t, xs, us) -> list`` where ``t`` and every entry of ``xs``,
        ``us`` are 1-D arrays over time points; entries of the result may be
        scalars (broadcast).

    Examples
    --------
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> from hysteresis_ftc.declare import Stage, kernel_of
    >>> stage = kernel_of(bouc_wen_actuator(name="actuator1")).stages[0]
    >>> isinstance(stage, Stage), stage.outputs, stage.inputs
    (True, (0,), (0,))
    >>> stage.fn(0.0, [0.0], [1.0, 2.0])  # v = mu1 uc + mu2 zeta at zeta = 0, uc = 1
    [1.0]
    """

    outputs: tuple
    inputs: tuple
    fn: object
    vfn: object = None


@dataclass(frozen=True)
class Kernel:
    """Fast functions of one block.

    Attributes
    ----------
    stages : tuple of Stage
        Together they compute every output exactly once.
    update : callable or None
        ``update(t, xs, us) -> list`` state derivative; ``None`` if no state.
    jacobian : callable or None
        ``jacobian(t, xs, us) -> (Fx, Fu, Hx, Hu)``: derivatives of the
        update and of all outputs with respect to the states and inputs, as
        numpy arrays.
    derivative_outputs : tuple of int or None
        Indices of outputs that equal the state derivative (the plant's
        ``x_dot``, the update laws' rates), so a compiled loop reuses them
        instead of calling ``update`` again.
    event, memory : callable or None
        A block with a *memory* (the plays of a Prandtl-Ishlinskii model)
        holds states that change only when its input reverses:
        ``event(t, xs, us) -> float`` is the input whose local extrema are
        the reversals, and ``memory(t, xs, us) -> list`` the states
        projected at such an instant. The projection is exact at any
        instant since which the input has been monotone, so
        :func:`hysteresis_ftc.simulate` applies it at every extremum of the
        input it finds and at every segment's start (see
        the memories of :doc:`/user_guide/hysteresis`).
    symbolic : Symbolic or None
        The block's equations as sympy expressions, from which
        :func:`~hysteresis_ftc.codegen.generate_source` generates the whole loop as one
        function; ``None`` for a block that has only callables.

    Examples
    --------
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> from hysteresis_ftc.declare import Kernel, kernel_of
    >>> kernel = kernel_of(bouc_wen_actuator(name="actuator1"))
    >>> isinstance(kernel, Kernel), kernel.name, len(kernel.stages)
    (True, 'actuator1', 1)
    >>> kernel.update(0.0, [0.0], [1.0, 2.0])  # zeta' at zeta = 0, uc' = 2
    [2.0]
    """

    stages: tuple
    update: object = None
    jacobian: object = None
    name: str = field(default="")
    derivative_outputs: tuple | None = None
    symbolic: object = None
    event: object = None
    memory: object = None


def _has_feedthrough(sys, trials=5):
    """Whether the outputs of ``sys`` change with its inputs.

    A block with states whose outputs do not move when its inputs are
    varied at several random points is taken to be strictly proper (its
    output function ignores the inputs); any change, error or static block
    counts as feedthrough, the safe answer.
    """
    if sys.ninputs == 0:
        return False
    if sys.nstates == 0:
        return True
    rng = np.random.default_rng(20260101)
    for _ in range(trials):
        t = float(rng.uniform(0.0, 10.0))
        x = rng.normal(size=sys.nstates)
        try:
            y1 = np.asarray(sys._out(t, x, rng.normal(size=sys.ninputs)), dtype=float)
            y2 = np.asarray(sys._out(t, x, 10.0 * rng.normal(size=sys.ninputs)),
                            dtype=float)
        except Exception:
            return True
        if not np.array_equal(y1, y2):
            return True
    return False


def generic_kernel(sys: Any) -> Kernel:
    """A kernel for any python-control system: one stage for all outputs.

    Used for blocks from outside the package; correct, not fast, and
    without a Jacobian (the compiled loop then lets the solver estimate it).
    The stage reads all inputs, unless probing shows the outputs do not
    depend on them (a strictly proper block), which keeps a loop of such
    blocks free of false algebraic loops.

    Examples
    --------
    >>> import control as ct
    >>> from hysteresis_ftc.declare import generic_kernel
    >>> block = ct.nlsys(lambda t, x, u, p: -x + u, lambda t, x, u, p: 2 * x, inputs=1,
    ...                  outputs=1, states=1, name="mine")
    >>> kernel = generic_kernel(block)
    >>> stage = kernel.stages[0]  # reads no input: the block is strictly proper
    >>> stage.inputs, stage.fn(0.0, [1.0], [0.5]), kernel.update(0.0, [1.0], [0.5])
    ((), [2.0], [-0.5])
    """
    nin, nout = sys.ninputs, sys.noutputs

    def fn(t, xs, us):
        return np.asarray(sys._out(t, np.asarray(xs, float), np.asarray(us, float)),
                          dtype=float).reshape(-1).tolist()

    update = None
    if sys.nstates:
        def update(t, xs, us):
            return np.asarray(sys._rhs(t, np.asarray(xs, float), np.asarray(us, float)),
                              dtype=float).reshape(-1).tolist()

    reads = tuple(range(nin)) if _has_feedthrough(sys) else ()
    return Kernel(stages=(Stage(tuple(range(nout)), reads, fn),),
                  update=update, name=sys.name)


def kernel_of(sys: Any) -> Kernel:
    """The kernel a block recorded with :func:`~hysteresis_ftc.declare.attach`,
    or a :func:`generic_kernel` for a block from outside the package.

    Examples
    --------
    >>> import control as ct
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> from hysteresis_ftc.declare import kernel_of
    >>> kernel_of(bouc_wen_actuator()).symbolic is not None  # declared: symbolic equations
    True
    >>> foreign = ct.nlsys(lambda t, x, u, p: -x, None, states=1, outputs=1, name="foreign")
    >>> kernel_of(foreign).symbolic is None  # a generic kernel
    True
    """
    from ._record import block_info

    info = block_info(sys)
    if info is not None and info.kernel is not None:
        return info.kernel
    return generic_kernel(sys)
