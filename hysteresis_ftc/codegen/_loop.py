"""Compile a block diagram into one system that evaluates each block once.

:func:`control.interconnect` evaluates a loop by sweeping over every block until
the signals stop changing, on every right-hand-side call. The loops of this
package have no algebraic loop at the level of signals, only at the level of
blocks (the controller's command drives the actuators, whose outputs drive the
plant, whose state derivative the controller needs for the command rate), so
one pass in a fixed order suffices once each block's outputs are split into
the *stages* of its :class:`~hysteresis_ftc.declare._kernel.Kernel`. That order is
computed once here. Two back ends then evaluate the pass:

``"numba"``
    When every block states its equations symbolically, the whole loop is
    printed as one straight-line function (:func:`~hysteresis_ftc.codegen.generate_source`)
    and compiled by numba, with a Jacobian by forward differences inside the
    compiled code.
``"python"``
    Generated glue code calls each stage's compiled scalar function in
    order, with the index maps baked in; the Jacobian is assembled from the
    blocks' own by the chain rule. It needs nothing beyond the package's
    dependencies and serves any block, including foreign ones.
"""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Any

import control as ct
import numpy as np

from ..declare import attach, block_info, fail, kernel_of
from . import _python as _codegen
from ._fragments import connection, output_rows

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    from collections.abc import Sequence

__all__ = ["compile_loop", "CompiledLoop", "AlgebraicLoopError", "BACKENDS",
           "first_nonfinite"]

#: Accepted values of the ``backend`` parameter.
BACKENDS = ("auto", "numba", "python")


class AlgebraicLoopError(ValueError):
    """The blocks' stages form a cycle: no evaluation order exists."""


class CompiledLoop:
    """Evaluation plan of an interconnected system (see :func:`~hysteresis_ftc.compile_loop`).

    Parameters
    ----------
    loop : control.InterconnectedSystem
    backend : {"auto", "numba", "python"}, default="auto"
        See :func:`~hysteresis_ftc.compile_loop`.

    Attributes
    ----------
    backend : str
        The back end in use, ``"numba"`` or ``"python"``.
    order : list of (str, int)
        Block names and stage numbers in evaluation order.
    source : str or None
        With the ``"numba"`` back end, the generated module's source.
    params : numpy.ndarray or None
        With the ``"numba"`` back end, the block parameters the generated
        functions read.
    rhs : callable
        ``rhs(t, x)`` with ``x`` a numpy array, returning the derivative.
    outputs : callable
        ``outputs(t, x)`` returning the loop outputs.
    outputs_vectorized : callable
        ``outputs_vectorized(t, X)`` for ``t`` of shape ``(N,)`` and ``X`` of
        shape ``(nstates, N)``, returning ``(noutputs, N)``.
    jacobian : callable or None
        ``jacobian(t, x)`` of the loop's right-hand side: assembled from the
        blocks' Jacobians (``"python"``; ``None`` if a block has none), or
        forward differences in compiled code (``"numba"``).
    events, memory : callable or None
        For a loop with memory blocks (see
        :class:`~hysteresis_ftc.declare._kernel.Kernel`): ``events(t, x)``, their
        event signals, and ``memory(t, x)``, the state with every memory
        projected; ``None`` otherwise.
    memory_index : numpy.ndarray
        The indices of the memory blocks' states.

    Examples
    --------
    >>> import numpy as np
    >>> from hysteresis_ftc.codegen import CompiledLoop
    >>> from hysteresis_ftc.systems import paper
    >>> loop = paper.closed_loop_case(1)
    >>> plan = CompiledLoop(loop, "python")
    >>> plan.backend, plan.order[:3]
    ('python', [('plant', 0), ('reference', 0), ('adaptation', 0)])
    >>> plan.rhs(0.0, np.zeros(loop.nstates))[:2].tolist()
    [2.0, 2.0]
    """

    def __init__(self, loop: ct.InterconnectedSystem, backend: str = "auto") -> None:
        if backend not in BACKENDS:
            fail("compile_loop", "backend", f"one of {list(BACKENDS)}", backend)
        if not isinstance(loop, ct.InterconnectedSystem):
            fail("compile_loop", "loop", "a control.InterconnectedSystem", loop, TypeError)
        if loop.ninputs:
            fail("compile_loop", "loop", "a system without external inputs (a closed loop)",
                 f"a system with {loop.ninputs} inputs")
        self.loop = loop
        subs = loop.syslist
        self.kernels = [kernel_of(s) for s in subs]
        x_off, u_off, y_off = [0], [0], [0]
        for s in subs:
            x_off.append(x_off[-1] + s.nstates)
            u_off.append(u_off[-1] + s.ninputs)
            y_off.append(y_off[-1] + s.noutputs)
        self.x_off, self.u_off, self.y_off = x_off, u_off, y_off
        C = loop.connect_map
        self.C = C
        # a study rebuilds the same structure for every run: what depends on
        # the structure only (the order, the generated source) is made once
        self.structure = _structure_key(loop, self.kernels)
        known = _STRUCTURES.get(self.structure) if self.structure is not None else None
        if known is not None:
            self.nodes, self.order_nodes = known["nodes"], known["order_nodes"]
            self.order = [(subs[self.nodes[n][0]].name, self.nodes[n][1])
                          for n in self.order_nodes]
            self.backend, self.source, self.params = "python", None, None
            self._finish(backend)
            return

        producer = {}
        nodes: list[tuple[int, int]] = []
        for b, (s, k) in enumerate(zip(subs, self.kernels)):
            covered = sorted(o for st in k.stages for o in st.outputs)
            if covered != list(range(s.noutputs)):
                raise ValueError(f"the kernel of block {s.name!r} does not compute "
                                 "each of its outputs exactly once")
            for si, st in enumerate(k.stages):
                node = len(nodes)
                nodes.append((b, si))
                for o in st.outputs:
                    producer[y_off[b] + o] = node
        deps = []
        for b, si in nodes:
            st = self.kernels[b].stages[si]
            need = set()
            for i in st.inputs:
                row = C[u_off[b] + i]
                need |= {producer[j] for j in np.flatnonzero(row)}
            deps.append(need)
        self.order_nodes = self._toposort(nodes, deps, subs)
        self.order = [(subs[nodes[n][0]].name, nodes[n][1]) for n in self.order_nodes]
        self.nodes = nodes
        if self.structure is not None:
            _STRUCTURES[self.structure] = {"nodes": nodes, "order_nodes": self.order_nodes}
        self.backend, self.source, self.params = "python", None, None
        self._finish(backend)

    def _finish(self, backend):
        """Resolve the back end; the glue of the ``"python"`` one only if it is used."""
        self.memory_index = np.array(
            [i for b, k in enumerate(self.kernels) if k.event is not None
             for i in range(self.x_off[b], self.x_off[b + 1])], dtype=int)
        if not self._resolve_backend(backend):
            self._build()

    def __getattr__(self, name):
        # the "python" glue of a plan that runs on numba, built when first asked for
        if name in ("glue_source", "_signals") and "backend" in self.__dict__:
            self.__dict__["_python"] = python = CompiledLoop(self.loop, "python")
            for key in ("glue_source", "_signals"):
                if key in python.__dict__:
                    self.__dict__[key] = python.__dict__[key]
            if name in self.__dict__:
                return self.__dict__[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def _resolve_backend(self, backend):
        """Set up the ``"numba"`` back end if ``backend`` asks for it and it can
        be had; whether it was."""
        if backend == "python":
            return False
        plain = [s.name for s, k in zip(self.loop.syslist, self.kernels)
                 if k.symbolic is None]
        if backend == "auto" and (plain or not _codegen.numba_available()):
            return False
        if plain:
            raise ValueError(
                "The 'backend' parameter of compile_loop is 'numba', which needs "
                "every block's equations in symbolic form, but the blocks "
                f"{plain} have only callables (a foreign block, or a plant with a "
                "callable eta or d). Use backend='python' or 'auto'.")
        if not _codegen.numba_available():
            raise ImportError(
                "The 'backend' parameter of compile_loop is 'numba', but numba "
                "cannot be imported; install it with pip install "
                "'hysteresis-ftc[fast]', or use backend='python' or 'auto'.")
        known = _STRUCTURES.get(self.structure, {})
        try:
            if "source" in known:
                source, params = known["source"], _codegen.parameters(self)
            else:
                source, params = _codegen.generate_source(self)
                if self.structure is not None:
                    known["source"] = source
            fns = _codegen.load(source, "numba")
        except Exception as exc:
            if backend == "numba":
                raise
            warnings.warn(
                f"The numba back end could not compile {self.loop.name!r} "
                f"({type(exc).__name__}: {exc}); the loop runs on the 'python' "
                "back end instead.", RuntimeWarning, stacklevel=3)
            return False
        rhs, out, grid, jac = (fns["rhs"], fns["outputs"], fns["outputs_grid"],
                               fns["jacobian"])
        self.events = self.memory = None
        if fns["events"] is not None:
            ev, mem = fns["events"], fns["memory"]
            self.events = lambda t, x: ev(float(t), np.asarray(x, dtype=float), params)
            self.memory = lambda t, x: mem(float(t), np.asarray(x, dtype=float), params)
        self.rhs = lambda t, x: rhs(float(t), x, params)
        self.outputs = lambda t, x: out(float(t), np.asarray(x, dtype=float), params)
        self.outputs_vectorized = lambda t, X: grid(
            np.asarray(t, dtype=float), np.ascontiguousarray(X, dtype=float), params)
        self.jacobian = lambda t, x: jac(float(t), x, params)
        self.functions = fns
        self.backend, self.source, self.params = "numba", source, params
        return True

    @staticmethod
    def _toposort(nodes, deps, subs):
        remaining = {n: set(d) for n, d in enumerate(deps)}
        order = []
        while remaining:
            ready = sorted(n for n, d in remaining.items() if not d)
            if not ready:
                cycle = sorted({subs[nodes[n][0]].name for n in remaining})
                raise AlgebraicLoopError(
                    "The block diagram has an algebraic loop through the blocks "
                    f"{cycle}: each needs an output of another in the same pass. "
                    "Break it with a state (for example actuator_lag) or give the "
                    "blocks kernels whose stages separate the feedthrough.")
            for n in ready:
                order.append(n)
                del remaining[n]
            for d in remaining.values():
                d.difference_update(ready)
        return order

    def _build(self):
        subs, ns = self.loop.syslist, {}
        n_y, n_x = self.y_off[-1], self.x_off[-1]
        xname = [f"x{i}" for i in range(n_x)]
        body = [", ".join(xname) + ("," if n_x == 1 else "") + " = x" if n_x else "pass"]
        done = set()

        def inputs_of(b, available):
            exprs = []
            for i in range(subs[b].ninputs):
                row = self.C[self.u_off[b] + i]
                src = np.flatnonzero(row)
                if not all(j in available for j in src):
                    exprs.append("0.0")  # not read by this stage
                else:
                    exprs.append(connection(row))
            return "(" + ", ".join(exprs) + ("," if len(exprs) == 1 else "") + ")"

        def states_of(b):
            names = xname[self.x_off[b]:self.x_off[b + 1]]
            return "(" + ", ".join(names) + ("," if len(names) == 1 else "") + ")"

        for n in self.order_nodes:
            b, si = self.nodes[n]
            st = self.kernels[b].stages[si]
            ns[f"f{b}_{si}"] = st.fn
            ns[f"v{b}_{si}"] = st.vfn
            targets = [f"o{self.y_off[b] + o}" for o in st.outputs]
            lhs = ", ".join(targets) + ("," if len(targets) == 1 else "")
            body.append(f"{lhs} = F{b}_{si}(t, {states_of(b)}, {inputs_of(b, done)})")
            done |= {self.y_off[b] + o for o in st.outputs}
        out_rows = output_rows(self)
        derivs, events, memory = [], [], []
        for b, (s, k) in enumerate(zip(subs, self.kernels)):
            if not s.nstates:
                continue
            if k.derivative_outputs is not None:
                derivs += [f"o{self.y_off[b] + o}" for o in k.derivative_outputs]
            else:
                ns[f"u{b}"] = k.update
                derivs.append(f"*U{b}(t, {states_of(b)}, {inputs_of(b, done)})")
            if k.event is not None:
                ns[f"e{b}"], ns[f"m{b}"] = k.event, k.memory
                events.append(f"e{b}(t, {states_of(b)}, {inputs_of(b, done)})")
                memory.append((self.x_off[b], self.x_off[b + 1],
                               f"m{b}(t, {states_of(b)}, {inputs_of(b, done)})"))
        glue = "\n    ".join(body)

        def make(kind, src):
            code = src.replace(" F", " f" if kind == "scalar" else " v").replace(
                "*U", "*u")
            env = dict(ns, np=np)
            exec(code, env)
            return env

        signals = "[" + ", ".join(f"o{j}" for j in range(n_y)) + "]"
        rhs_src = ("def rhs(t, x):\n    x = x.tolist()\n    " + glue
                   + "\n    return np.array([" + ", ".join(derivs) + "])\n")
        out_src = ("def outputs(t, x):\n    x = x.tolist()\n    " + glue
                   + "\n    return np.array([" + ", ".join(out_rows) + "])\n")
        vout_src = ("def outputs_vectorized(t, x):\n    x = list(x)\n    "
                    + glue + "\n    return np.array(np.broadcast_arrays("
                    + ", ".join(out_rows) + ", t)[:-1], dtype=float)\n")
        self.glue_source = rhs_src
        self.rhs = make("scalar", rhs_src)["rhs"]
        self.events = self.memory = None
        self.memory_index = np.array([i for b, k in enumerate(self.kernels) if k.event is not None
                                      for i in range(self.x_off[b], self.x_off[b + 1])],
                                     dtype=int)
        if events:
            self.events = make("scalar", "def events(t, x):\n    x = x.tolist()\n    "
                               + glue + "\n    return np.array([" + ", ".join(events)
                               + "])\n")["events"]
            mem_lines = "".join(f"\n    xm[{a}:{e}] = {call}" for a, e, call in memory)
            self.memory = make("scalar", "def memory(t, x):\n    xm = np.array(x, dtype=float)"
                               "\n    x = x.tolist()\n    " + glue + mem_lines
                               + "\n    return xm\n")["memory"]
        self.outputs = make("scalar", out_src)["outputs"]
        if all(self.kernels[b].stages[si].vfn is not None for b, si in self.nodes):
            self.outputs_vectorized = make("vector", vout_src)["outputs_vectorized"]
        else:
            self.outputs_vectorized = self._outputs_pointwise
        if all(k.jacobian is not None for k in self.kernels):
            self.jacobian = self._jacobian
            sig_src = ("def signals(t, x):\n    x = x.tolist()\n    " + glue
                       + "\n    return " + signals + "\n")
            self._signals = make("scalar", sig_src)["signals"]
        else:
            self.jacobian = None

    def _outputs_pointwise(self, t, X):
        return np.column_stack([self.outputs(tk, X[:, k]) for k, tk in enumerate(t)])

    def _jacobian(self, t, x):
        """``d f / d x`` of the loop by the chain rule through the connections.

        With block Jacobians ``Fx, Fu, Hx, Hu`` stacked block-diagonally and
        the connection map ``C`` (``u = C y``, restricted to the outputs that
        feed an input), the outputs satisfy
        ``dy = Hx dx + Hu C dy``, so ``dy/dx = (I - Hu C)^-1 Hx`` (the matrix
        is invertible: the stages are ordered, so ``Hu C`` is nilpotent), and
        ``J = Fx + Fu C dy/dx``.
        """
        if not hasattr(self, "_jac_buffers"):
            self._prepare_jacobian()
        Fx, Fu, Hx, Hu, eye, C, slices = self._jac_buffers
        o = np.asarray(self._signals(t, x), dtype=float)
        u_all = (self.C @ o).tolist()
        xl = x.tolist()
        for k, (xsl, usl, yrows, yloc, has_state) in zip(self.kernels, slices):
            fx, fu, hx, hu = k.jacobian(t, xl[xsl], u_all[usl])
            if has_state:
                Fx[xsl, xsl] = fx
                Fu[xsl, usl] = fu
                if yrows.size:
                    Hx[yrows, xsl] = hx[yloc]
            if yrows.size:
                Hu[yrows, usl] = hu[yloc]
        dy_dx = np.linalg.solve(eye - Hu @ C, Hx)
        return Fx + Fu @ (C @ dy_dx)

    def _prepare_jacobian(self):
        """Buffers and index maps of :meth:`_jacobian`, made once.

        Only the outputs that feed some block input enter the chain rule, so
        the linear system is as small as the connections allow.
        """
        nx, nu = self.x_off[-1], self.u_off[-1]
        used = np.flatnonzero(np.any(self.C != 0, axis=0))
        pos = {j: k for k, j in enumerate(used)}
        ny = used.size
        slices = []
        for b, s in enumerate(self.loop.syslist):
            local = [o for o in range(s.noutputs) if self.y_off[b] + o in pos]
            rows = np.array([pos[self.y_off[b] + o] for o in local], dtype=int)
            slices.append((slice(self.x_off[b], self.x_off[b + 1]),
                           slice(self.u_off[b], self.u_off[b + 1]),
                           rows, np.array(local, dtype=int), s.nstates > 0))
        self._jac_buffers = (np.zeros((nx, nx)), np.zeros((nx, nu)),
                             np.zeros((ny, nx)), np.zeros((ny, nu)), np.eye(ny),
                             np.ascontiguousarray(self.C[:, used]), slices)


#: What depends on a loop's structure only, by :func:`_structure_key`: the
#: evaluation order and, with numba, the generated source.
_STRUCTURES: dict[Any, Any] = {}


def _structure_key(loop, kernels):
    """A key equal for two loops whose generated code is the same, or ``None``.

    The blocks' names, symbolic keys (equal keys build equal expressions,
    see :class:`~hysteresis_ftc.declare._kernel.Symbolic`), stages and sizes, and
    the connection and output maps. ``None`` when a block has no symbolic
    form (its callables are its own, so nothing can be shared).
    """
    blocks = []
    for s, k in zip(loop.syslist, kernels):
        sym = k.symbolic
        if sym is None:
            return None
        stages = tuple((tuple(st.outputs), tuple(st.inputs)) for st in k.stages)
        deriv = None if k.derivative_outputs is None else tuple(k.derivative_outputs)
        blocks.append((s.name, sym.key, stages, s.nstates, s.ninputs, s.noutputs,
                       len(sym.params), deriv, sym.memory_build is not None,
                       k.event is not None))
    C, D = np.asarray(loop.connect_map, float), np.asarray(loop.output_map, float)
    try:
        key = (tuple(blocks), C.shape, C.tobytes(), D.shape, D.tobytes())
        hash(key)
    except TypeError:  # a key that cannot be hashed: nothing shared
        return None
    return key


def compile_loop(loop: ct.InterconnectedSystem, *,
                 backend: str = "auto") -> ct.NonlinearIOSystem:
    """Compile an interconnected closed loop into a single fast system.

    The result has the same (no) inputs, outputs, states and signal names as
    ``loop``; its update and output functions evaluate every block stage
    once, in a topological order computed here, with index maps fixed at
    compile time, instead of python-control's fixed-point sweep. It is
    simulated with :func:`control.input_output_response` like any system.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        A loop without external inputs, for example from
        :func:`hysteresis_ftc.systems.closed_loop`. Blocks from outside the
        package are evaluated through their python-control functions (one
        stage reading all inputs).
    backend : {"auto", "numba", "python"}, default="auto"
        ``"numba"`` generates the whole loop as one function from the
        blocks' symbolic equations and compiles it with numba (the ``fast``
        extra). The source depends only on the loop's structure, the
        parameters being passed at run time, and the machine code is cached
        on disk (see :func:`hysteresis_ftc.cache.cache_dir`), so a
        parameter study compiles once: the first compile of the paper's loop
        takes about 6 s, a cached load under 1 s. ``"python"`` calls the
        blocks' compiled scalar functions from generated glue code and
        needs no compiler. ``"auto"`` takes ``"numba"`` when numba is
        installed and every block is symbolic, else ``"python"``.

    Returns
    -------
    control.NonlinearIOSystem
        The compiled loop. Its ``compiled`` attribute is the
        :class:`~hysteresis_ftc.codegen.CompiledLoop` plan (order, Jacobian, vectorised outputs).

    Raises
    ------
    AlgebraicLoopError
        If the stages form a cycle; the message names the blocks.
    ValueError, ImportError
        If ``backend="numba"`` cannot be honoured; the message says why.

    Examples
    --------
    >>> from hysteresis_ftc.systems import paper
    >>> from hysteresis_ftc import compile_loop
    >>> fast = compile_loop(paper.closed_loop_case(1))
    >>> fast.state_labels == paper.closed_loop_case(1).state_labels
    True
    """
    plan = CompiledLoop(loop, backend)
    rhs, out = plan.rhs, plan.outputs

    sys = ct.nlsys(lambda t, x, u, params: rhs(t, x),
                   lambda t, x, u, params: out(t, x),
                   name=loop.name, inputs=0, outputs=list(loop.output_labels),
                   states=list(loop.state_labels))
    sys.compiled = plan
    info = block_info(loop)
    if info is not None:
        attach(sys, factory="compile_loop", params=dict(info.params),
               x0=info.x0, events=info.events)
    return sys


def first_nonfinite(
        plan: CompiledLoop, t: float,
        x: Sequence[float] | np.ndarray) -> tuple[str, str, Exception | None] | None:
    """Where the loop's evaluation at ``(t, x)`` first raises or turns non-finite.

    Evaluates the blocks' stages one at a time in the plan's order (their
    scalar Python functions, whatever the back end), then the state
    derivatives of the blocks that compute them apart.

    Returns
    -------
    tuple or None
        ``(block, signal, exception)``: the block's name, the output (or
        ``d/dt`` of the state) that raised (``exception`` set) or first came
        out NaN or infinite (``exception`` is ``None``); ``None`` when every
        signal is finite.

    Examples
    --------
    >>> import numpy as np
    >>> from hysteresis_ftc.codegen import CompiledLoop, first_nonfinite
    >>> from hysteresis_ftc.systems import paper
    >>> loop = paper.closed_loop_case(1)
    >>> plan = CompiledLoop(loop, "python")
    >>> x = np.zeros(loop.nstates)
    >>> first_nonfinite(plan, 0.0, x) is None
    True
    >>> x[0] = np.nan
    >>> first_nonfinite(plan, 0.0, x)
    ('plant', 'x[0]', None)
    """
    import math

    subs = plan.loop.syslist
    xl = [float(v) for v in x]
    o = np.zeros(plan.y_off[-1])

    def finite(values):
        return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)

    def ins(b):
        return tuple((plan.C[plan.u_off[b]:plan.u_off[b + 1]] @ o).tolist())

    for n in plan.order_nodes:
        b, si = plan.nodes[n]
        st = plan.kernels[b].stages[si]
        xs = tuple(xl[plan.x_off[b]:plan.x_off[b + 1]])
        labels = [subs[b].output_labels[k] for k in st.outputs]
        try:
            out = [float(v) for v in st.fn(t, xs, ins(b))]
        except Exception as exc:  # noqa: BLE001 - reported, not handled
            return subs[b].name, labels[0] if len(labels) == 1 else ", ".join(labels), exc
        for k, label, v in zip(st.outputs, labels, out):
            if not math.isfinite(v):
                return subs[b].name, label, None
            o[plan.y_off[b] + k] = v
    for b, (s, k) in enumerate(zip(subs, plan.kernels)):
        if not s.nstates or k.derivative_outputs is not None:
            continue
        xs = tuple(xl[plan.x_off[b]:plan.x_off[b + 1]])
        try:
            # Kernel.update is declared an object (a callable, or None without states)
            dx = [float(v) for v in k.update(t, xs, ins(b))]  # type: ignore[operator]
        except Exception as exc:  # noqa: BLE001
            return s.name, f"d/dt {', '.join(s.state_labels)}", exc
        for label, v in zip(s.state_labels, dx):
            if not finite([v]):
                return s.name, f"d/dt {label}", None
    return None
