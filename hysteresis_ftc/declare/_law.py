"""Blocks declared by their equations, compiled once per structure.

A :class:`Law` declares a family of blocks: its numeric parameters with their
domains (:class:`~hysteresis_ftc.declare._params.Param`), its ports, and its
equations as sympy expressions,

.. math::

    \\dot x = f(t, x, u, p), \\qquad y = h(t, x, u, p).

Everything a block needs follows from that one declaration, in
:meth:`Law.build`:

* the factory's validation and messages (:func:`~hysteresis_ftc.declare._params.check_values`);
* the block's *stages*: its outputs grouped by the inputs they read, so a
  loop with feedthrough in both directions evaluates in one ordered pass;
* scalar code (``math``, common subexpressions shared) and vectorised code
  (``numpy``) of every stage and of the update;
* the Jacobian, derived by sympy, for the stiff solvers;
* the symbolic form, in canonical symbols, from which
  :func:`~hysteresis_ftc.codegen.generate_source` prints the whole loop as one function;
* which outputs equal the state derivative (a loop reuses them);
* the initial state and the event times;
* the record from which a study names the block's parameters and rebuilds
  the block with other values (:func:`declared`, :func:`rebuild`).

Parameters are arguments of the compiled code, never printed into it, so
every block of one structure (a study's every run) shares one compilation.
Symbols are real: ``Abs`` differentiates to ``sign``.
"""

from __future__ import annotations

import functools
import inspect
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp
from sympy.core.function import AppliedUndef

from ._kernel import Kernel, Stage, Symbolic, T, input_symbols, param_symbols, state_symbols
from ._params import check_values, document
from ._record import attach, block_info, rebuild
from ._system import DeclaredSystem

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence

    import control as ct

    from ._params import Constraint, F, Param

__all__ = ["Law", "BlockCode", "compile_equations", "declared", "factory", "rebuild", "real"]


def real(symbol: sp.Basic) -> sp.Basic:
    """``symbol`` as a real symbol of the same name (others pass unchanged).

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.declare import real
    >>> x = sp.Symbol("x")
    >>> real(x).is_real, real(x) == x, real(x).name
    (True, False, 'x')
    """
    if isinstance(symbol, sp.Symbol) and not symbol.is_real:
        return sp.Symbol(symbol.name, real=True)
    return symbol


def _stages(outputs, inputs):
    """Outputs grouped by the inputs they read: ``[(outputs, inputs)]``."""
    groups = {}
    for k, e in enumerate(outputs):
        reads = tuple(i for i, u in enumerate(inputs) if u in e.free_symbols)
        groups.setdefault(reads, []).append(k)
    return [(tuple(outs), reads) for reads, outs in sorted(groups.items())]


def _derivative_outputs(outputs, update):
    """Indices of outputs equal to the state derivative, in state order."""
    if not update:
        return None
    index = {}
    for k, e in enumerate(outputs):
        index.setdefault(e, k)
    hits = [index.get(e) for e in update]
    return None if any(h is None for h in hits) else tuple(hits)


class BlockCode:
    """The compiled functions of one structure of a law.

    Built from canonical expressions (:data:`~hysteresis_ftc.declare.T`,
    ``_X<i>``, ``_U<i>``, ``_P<i>``); every function takes the parameter
    values as trailing arguments. The Jacobian compiles on first use.

    Parameters
    ----------
    key : hashable
        Names the structure; blocks with equal keys have equal equations.
    outputs, update : sequence of sympy expressions
    n_states, n_inputs, n_params : int
    memory : (event, states), optional
    param_names : sequence of str, optional
        The parameters' names in the declaration (``Gamma[0,0]``, a user's
        ``tau``), for printed code (:meth:`labels`).

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.declare import BlockCode, compile_equations
    >>> t, w, uc, tau = sp.symbols("t w uc tau")
    >>> code = compile_equations("doc_lag", t, [w], [uc], [tau], [w], [(uc - w) / tau])
    >>> isinstance(code, BlockCode), code.update
    (True, ((_U0 - _X0)/_P0,))
    >>> kernel = code.kernel((0.1,), "lag")  # the functions at tau = 0.1
    >>> kernel.update(0.0, [0.0], [1.0])
    [10.0]
    """

    def __init__(self, key: Hashable, outputs: Sequence[sp.Expr], update: Sequence[sp.Expr],
                 n_states: int, n_inputs: int, n_params: int,
                 memory: tuple[sp.Expr, Sequence[sp.Expr]] | None = None,
                 param_names: Iterable[str] = ()) -> None:
        self.key = key
        self.param_names = tuple(param_names)
        self.outputs, self.update = tuple(outputs), tuple(update)
        self.memory = None if memory is None else (memory[0], tuple(memory[1]))
        self.n_x, self.n_u, self.n_p = n_states, n_inputs, n_params
        X, U, P = state_symbols(n_states), input_symbols(n_inputs), param_symbols(n_params)
        self.args = [T, *X, *U, *P]
        self.wrt = [*X, *U]
        self.stage_io = _stages(self.outputs, U)
        self.derivative_outputs = _derivative_outputs(self.outputs, self.update)
        every = [*self.outputs, *self.update]
        self.printable = not any(e.atoms(AppliedUndef) for e in every)
        self.stage_fns = [self._lambdify([self.outputs[k] for k in outs], "math")
                          for outs, _ in self.stage_io]
        self.update_fn = self._lambdify(self.update, "math") if n_states else None
        self.event_fn = self.memory_fn = None
        if self.memory is not None:
            self.event_fn = self._lambdify([self.memory[0]], "math")
            self.memory_fn = self._lambdify(self.memory[1], "math")

    def _lambdify(self, exprs, module):
        return sp.lambdify(self.args, list(exprs), modules=module, cse=True)

    @functools.cached_property
    def stage_vfns(self):
        return [self._lambdify([self.outputs[k] for k in outs], "numpy")
                for outs, _ in self.stage_io]

    @functools.cached_property
    def jacobian_fn(self):
        rows = [*self.update, *self.outputs]
        if not self.wrt or not rows:
            return None
        J = sp.Matrix(rows).jacobian(self.wrt)
        return sp.lambdify(self.args, list(J), modules="math", cse=True)

    def symbolic_form(self) -> tuple[list[sp.Expr], list[sp.Expr] | None]:
        """``(outputs, update)`` in canonical symbols, for code generation."""
        return list(self.outputs), list(self.update) if self.n_x else None

    def labels(self) -> dict[str, tuple[str, str]]:
        """The parameters' own names, ``{"_P<k>": (name, "")}``, for printed code."""
        return {f"_P{k}": (name, "") for k, name in enumerate(self.param_names)}

    def memory_form(self) -> tuple[sp.Expr, list[sp.Expr]]:
        """``(event, memory)`` in canonical symbols, for code generation."""
        return self.memory[0], list(self.memory[1])  # type: ignore[index]  # only with a memory

    def kernel(self, params: Iterable[float], name: str) -> Kernel:
        """The :class:`~hysteresis_ftc.declare._kernel.Kernel` of a block with ``params``."""
        p = tuple(float(v) for v in params)
        n_x, n_u, n_y = self.n_x, self.n_u, len(self.outputs)

        def bind(fn):
            return lambda t, xs, us: fn(t, *xs, *us, *p)

        def vbind(k):
            return lambda t, xs, us: self.stage_vfns[k](t, *xs, *us, *p)

        def jacobian(t, xs, us):
            fn = self.jacobian_fn
            if fn is None:
                J = np.zeros((n_x + n_y, n_x + n_u))
            else:
                J = np.array(fn(t, *xs, *us, *p), dtype=float).reshape(
                    n_x + n_y, n_x + n_u)
            return J[:n_x, :n_x], J[:n_x, n_x:], J[n_x:, :n_x], J[n_x:, n_x:]

        stages = tuple(Stage(outs, reads, bind(fn), vbind(k))
                       for k, ((outs, reads), fn) in enumerate(zip(self.stage_io,
                                                                   self.stage_fns)))
        memory = self.memory is not None
        symbolic = (Symbolic(key=self.key, params=p, build=self.symbolic_form,
                             memory_build=self.memory_form if memory else None,
                             labels=self.labels)
                    if self.printable else None)
        event = None
        if memory:
            def event(t, xs, us, _f=self.event_fn):
                return _f(t, *xs, *us, *p)[0]
        return Kernel(stages=stages, update=bind(self.update_fn) if n_x else None,
                      jacobian=jacobian if self.printable else None, name=name,
                      derivative_outputs=self.derivative_outputs, symbolic=symbolic,
                      event=event, memory=bind(self.memory_fn) if memory else None)


def compile_equations(key: Hashable, t: sp.Symbol, states: Sequence[sp.Symbol],
                      inputs: Sequence[sp.Symbol], params: Sequence[sp.Symbol],
                      outputs: Iterable[sp.Expr | float], update: Iterable[sp.Expr | float],
                      memory: tuple[sp.Expr | float, Iterable[sp.Expr | float]] | None = None
                      ) -> BlockCode:
    """A :class:`BlockCode` from equations in the block's own symbols.

    ``t``, ``states``, ``inputs`` and ``params`` (flat, in the order of the
    parameter vector) are sympy Symbols; ``outputs`` and ``update`` sympy
    expressions of them, and ``memory`` an optional ``(event, projected
    states)`` pair (see :class:`~hysteresis_ftc.declare._kernel.Kernel`). They are
    rewritten in canonical real symbols, so
    two blocks of one structure compile once whatever their symbols'
    names (the result is cached by ``key``).

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.declare import compile_equations
    >>> t, w, uc, tau = sp.symbols("t w uc tau")
    >>> code = compile_equations("doc_lag", t, [w], [uc], [tau], [w], [(uc - w) / tau])
    >>> code.outputs, code.update  # in the canonical symbols
    ((_X0,), ((_U0 - _X0)/_P0,))
    >>> code.update_fn(0.0, 0.0, 1.0, 0.1)  # t, w, uc, tau
    [10.0]
    """
    hit = _CODE.get(key)
    if hit is not None:
        return hit
    canon = dict(zip([real(s) for s in (t, *states, *inputs, *params)],
                     [T, *state_symbols(len(states)), *input_symbols(len(inputs)),
                      *param_symbols(len(params))]))

    def to_canon(e):
        return _as_real(sp.sympify(e)).xreplace(canon)

    if memory is not None:
        memory = (to_canon(memory[0]), [to_canon(e) for e in memory[1]])
    code = BlockCode(key, [to_canon(e) for e in outputs], [to_canon(e) for e in update],
                     len(states), len(inputs), len(params), memory,
                     param_names=[str(s) for s in params])
    _CODE[key] = code
    return code


_CODE: dict[Any, Any] = {}


def _as_real(expr):
    """``expr`` with every free symbol replaced by its real namesake."""
    subs = {s: real(s) for s in expr.free_symbols if isinstance(s, sp.Symbol)
            and not s.is_real}
    return expr.xreplace(subs) if subs else expr


def _param_symbols(param, value):
    """The sympy symbols of one parameter: a Symbol, a tuple, or a Matrix."""
    if param.kind == "real":
        return sp.Symbol(param.name, real=True)
    arr = np.asarray(value)
    if param.kind == "vector":
        return tuple(sp.Symbol(f"{param.name}[{i}]", real=True) for i in range(arr.size))
    n = arr.shape[0]
    return sp.Matrix(n, n, lambda i, j: sp.Symbol(f"{param.name}[{i},{j}]", real=True))


def _flat(symbols):
    if isinstance(symbols, sp.Symbol):
        return [symbols]
    if isinstance(symbols, sp.MatrixBase):
        return list(symbols)
    return list(symbols)


class Law:
    """A family of blocks declared once, by their parameters and equations.

    Parameters
    ----------
    factory : str
        Name of the public factory, used in messages and records.
    params : sequence of Param
        The numeric parameters, in the order the factory takes them.
        Parameters declared ``initial=True`` give the initial state, in
        declaration order; the others are constants of the equations.
    ports : callable
        ``ports(structure) -> (states, inputs, outputs)``, each a list of
        signal names.
    equations : callable
        ``equations(t, x, u, p, structure) -> (outputs, update)``: sympy
        expressions of the time ``t``, the state and input symbols ``x``,
        ``u`` (tuples, in port order) and the parameter symbols ``p`` (a
        dict: a Symbol per float, a tuple per vector, a Matrix per matrix).
        ``update`` is ``()`` for a block without state.
    constraints : sequence of Constraint, default=()
        Conditions between parameters, checked after their domains.
    events : callable, optional
        ``events(values) -> sequence of float``: instants of discontinuity.
    memory : callable, optional
        ``memory(t, x, u, p, structure) -> (signal, states)`` for a block
        whose states change only when its input reverses (a memory): the
        input whose extrema are the reversals, and the states projected at
        such an instant (see :class:`~hysteresis_ftc.declare._kernel.Kernel`).
        The ``update`` of such a block is still the states' rate (the
        rate form of its memories, which python-control integrates);
        :func:`hysteresis_ftc.simulate` holds the memories beside its
        solver instead and projects them.
    describing : callable, optional
        ``describing(values) -> N``, with ``N(A) -> complex`` the describing
        function of the block's law in closed form, for a hysteresis model
        that has one (see
        :func:`hysteresis_ftc.blocks.describing_function`).

    Notes
    -----
    Adding a block is one module: its :class:`Law`, and a factory whose
    docstring's parameter entries :func:`~hysteresis_ftc.declare.document`
    writes from the declarations and that returns :meth:`build`.

    Examples
    --------
    >>> from hysteresis_ftc.declare import Law, Param
    >>> law = Law("my_lag", params=[Param("tau", "Time constant in seconds.", low=0.0,
    ...                                   closed="neither"),
    ...                             Param("w0", "Initial state.", initial=True)],
    ...           ports=lambda structure: (["w"], ["uc"], ["y"]),
    ...           equations=lambda t, x, u, p, structure: ([x[0]], [(u[0] - x[0]) / p["tau"]]))
    >>> block = law.build("lag", law.check({"tau": 0.1, "w0": 0.0}))
    >>> block.state_labels, block.input_labels, block.output_labels
    (['w'], ['uc'], ['y'])
    """

    def __init__(self, factory: str, *, params: Iterable[Param],
                 ports: Callable[[Any], tuple[Sequence[str], Sequence[str], Sequence[str]]],
                 equations: Callable[..., tuple[Iterable[sp.Expr | float],
                                                Iterable[sp.Expr | float]]],
                 constraints: Iterable[Constraint] = (),
                 events: Callable[[Mapping[str, Any]], Iterable[float]] | None = None,
                 memory: Callable[..., tuple[sp.Expr | float,
                                             Iterable[sp.Expr | float]]] | None = None,
                 describing: Callable[[Mapping[str, Any]],
                                      Callable[[float], complex]] | None = None) -> None:
        self.factory = factory
        self.memory = memory
        self.describing = describing
        self.params = tuple(params)
        self.ports = ports
        self.equations = equations
        self.constraints = tuple(constraints)
        self.events = events

    def __repr__(self):
        return f"Law({self.factory!r})"

    def check(self, values: dict[str, Any], structure: Any = None, *, caller: str | None = None,
              labels: dict[str, str] | None = None) -> dict[str, Any]:
        """The declared parameters of ``values`` checked; see :func:`check_values`."""
        return check_values(caller or self.factory, self.params, values, structure,
                            self.constraints, labels)

    def code(self, values: Mapping[str, Any], structure: Any = None) -> BlockCode:
        """The :class:`BlockCode` of this structure (compiled once)."""
        runtime = [p for p in self.params if not p.initial]
        shapes = tuple(np.shape(values[p.name]) for p in runtime)
        key = (self.factory, structure, shapes)
        hit = _CODE.get(key)
        if hit is not None:
            return hit
        states, inputs, _ = self.ports(structure)
        t = sp.Symbol("t", real=True)
        x = tuple(sp.Symbol(s, real=True) for s in states)
        u = tuple(sp.Symbol(s, real=True) for s in inputs)
        p = {q.name: _param_symbols(q, values[q.name]) for q in runtime}
        outputs, update = self.equations(t, x, u, p, structure)
        memory = None if self.memory is None else self.memory(t, x, u, p, structure)
        flat = [s for q in runtime for s in _flat(p[q.name])]
        return compile_equations(key, t, x, u, flat, outputs, update, memory)

    def build(self, name: str, values: Mapping[str, Any], structure: Any = None, *,
              info: Mapping[str, Any] | None = None, declared: Sequence[Param] | None = None,
              checks: Sequence[Callable[[float], None]] = ()) -> DeclaredSystem:
        """The block ``name`` with checked ``values``.

        Parameters
        ----------
        name : str
        values : dict
            Checked values of every declared parameter (:meth:`check`).
        structure : hashable, optional
            What the equations depend on beyond the values.
        info : dict, optional
            More entries for the block's recorded parameters.
        declared : sequence of Param, optional
            The parameters a study may vary, when they are not those of the
            factory's decorator (:func:`factory`).
        checks : sequence of callable, optional
            Checks of the horizon, ``check(t_final)``, that
            :func:`hysteresis_ftc.simulate` runs before the first step.

        Returns
        -------
        DeclaredSystem
            A ``control.NonlinearIOSystem`` whose python-control ``params``
            are its declared parameters (see
            :class:`~hysteresis_ftc.declare.DeclaredSystem`).
        """
        code = self.code(values, structure)
        states, inputs, outputs = self.ports(structure)
        runtime = [v for p in self.params if not p.initial
                   for v in np.ravel(values[p.name])]
        x0 = [v for p in self.params if p.initial for v in np.ravel(values[p.name])]
        kernel = code.kernel(runtime, name)
        sys = DeclaredSystem(kernel, name=name, inputs=inputs, outputs=outputs,
                             states=states)
        events = tuple(self.events(values)) if self.events is not None else ()
        describing = self.describing(values) if self.describing is not None else None
        return attach(sys, factory=self.factory, params={**values, **(info or {})},
                      x0=x0, events=events, kernel=kernel, declared=declared,
                      checks=checks, describing=describing)


def factory(params: Sequence[Param] | None, *, before: Sequence[tuple[str, str, str]] = (),
            after: Sequence[tuple[str, str, str]] = ()) -> Callable[[F], F]:
    """Decorate a block factory: its documentation and its record, derived.

    The ``Parameters`` entries of the docstring are written from
    ``params``, the numeric parameters a study may vary (``None`` when the
    factory records its own, as :func:`~hysteresis_ftc.blocks.equations_block`
    does; see :func:`~hysteresis_ftc.declare.document`, which also
    checks that the signature and the declarations agree), and every block
    the factory returns records the factory, the arguments of the call and
    the declarations, from which a study names its parameters
    (:func:`declared`) and makes it again with other values
    (:func:`rebuild`).

    Examples
    --------
    >>> from hysteresis_ftc.declare import Law, Param, declared, factory
    >>> law = Law("my_lag", params=[Param("tau", "Time constant in seconds.", low=0.0,
    ...                                   closed="neither")],
    ...           ports=lambda structure: (["w"], ["uc"], ["y"]),
    ...           equations=lambda t, x, u, p, structure: ([x[0]], [(u[0] - x[0]) / p["tau"]]))
    >>> @factory(law.params, before=[("name", "str", "Block name.")])
    ... def my_lag(*, name="lag", tau=0.1):
    ...     '''A first-order lag.
    ...
    ...     Parameters
    ...     ----------
    ...     {parameters}
    ...     '''
    ...     return law.build(name, law.check(locals()))
    >>> print(my_lag.__doc__.split("----------")[1].strip())
    name : str, default='lag'
            Block name.
        tau : float, > 0, default=0.1
            Time constant in seconds.
    >>> [(p.name, value) for p, value in declared(my_lag(tau=0.2))]
    [('tau', 0.2)]
    """
    def decorate(fn):
        fn = document(params or (), before=before, after=after)(fn)
        sig = inspect.signature(fn)

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            sys = fn(*args, **kwargs)
            bound = sig.bind(*args, **kwargs)
            info = block_info(sys)
            info.call = (wrapper, bound.args, dict(bound.kwargs))
            if params is not None:
                info.declared = tuple(params)
            return sys

        wrapper.__signature__ = sig
        return wrapper

    return decorate


def declared(block: ct.InputOutputSystem) -> list[tuple[Param, Any]]:
    """``[(param, value)]``: the declared numeric parameters of ``block``.

    Empty for a block without declarations (a foreign :func:`control.nlsys`).

    Examples
    --------
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> from hysteresis_ftc.declare import declared
    >>> [(p.name, value) for p, value in declared(bouc_wen_actuator(chi1=2.0))][:3]
    [('mu1', 1.0), ('mu2', 1.0), ('chi1', 2.0)]
    """
    info = block_info(block)
    if info is None or info.declared is None:
        return []
    return [(p, info.params[p.name]) for p in info.declared]
