"""A declared block as a python-control system: its kernel evaluated, its ``params``.

python-control varies a system's parameters without rebuilding it: a
system carries a dict ``params`` of default values, and
``input_output_response(sys, T, U, params=...)``, ``linearize``,
``find_eqpt`` and the system's own ``dynamics`` and ``output`` take new
values in the same shape. An interconnection merges the dicts of its
blocks into one (``interconnect``: ``params = params | sys.params``) and
hands every block the whole merged dict, so that two blocks with a key of
the same name share one value.

This toolbox names a block's parameters after the block, as python-control
names a block's signals in an interconnection (``"actuator1.v"``): the key
of the parameter ``mu1`` of the block ``actuator1`` is ``"actuator1.mu1"``.
A loop's ``params`` are then unambiguous, two actuators with their own
``mu1`` do not collide, and the keys are the names a study varies
(:mod:`hysteresis_ftc.systems`). The values are those of the block's
declarations (:class:`~hysteresis_ftc.declare.Param`: floats, vectors,
matrices); initial states are not parameters (python-control takes them as
``X0``).

:class:`DeclaredSystem` is the ``control.NonlinearIOSystem`` every declared
block is. Given new values it makes the block again with its own factory
(:func:`~hysteresis_ftc.declare.rebuild`), which checks them against the
same declarations, with the same messages, and evaluates that block's
kernel: the equations' compiled code is shared (the parameters are its
arguments), so nothing is compiled again. :func:`with_params` does the same
for a whole loop, for :func:`hysteresis_ftc.simulate`.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import control as ct
import numpy as np

from ..errors import ParameterError
from ._kernel import Kernel
from ._record import attach, block_info, rebuild
from ._validation import as_caller, fail

__all__ = ["DeclaredSystem", "block_params", "with_params", "param_key"]

#: Rebuilt kernels kept per block (a sweep's values change at every run).
_CACHE_SIZE = 8


def param_key(block: str, name: str) -> str:
    """The python-control key of the parameter ``name`` of the block ``block``.

    Examples
    --------
    >>> from hysteresis_ftc.declare import param_key
    >>> param_key("actuator1", "mu1")
    'actuator1.mu1'
    """
    return f"{block}.{name}"


def block_params(block: Any) -> dict[str, Any]:
    """The parameters of ``block`` by their own names, with their values.

    The declared numeric parameters of the block that are not initial
    states (the ``declared`` of its
    :class:`~hysteresis_ftc.declare.BlockRecord`), or, for a block whose
    parameters are not its declarations (the failure switch, whose
    parameters are its pattern's fields), what its record's ``entries``
    gives. Empty for a
    block without a record.

    Parameters
    ----------
    block : control.NonlinearIOSystem

    Returns
    -------
    dict
        Name to value (a float, an array, or ``None`` for an optional
        parameter switched off).

    Examples
    --------
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> from hysteresis_ftc.declare import block_params
    >>> block_params(bouc_wen_actuator(chi1=2.0))
    {'mu1': 1.0, 'mu2': 1.0, 'chi1': 2.0, 'chi2': 0.0, 'L': 1.0}
    """
    record = block_info(block)
    if record is None:
        return {}
    if record.entries is not None:
        return {name: _copy(value) for name, value in record.entries()}
    if record.declared is None:
        return {}
    return {p.name: _copy(record.params[p.name]) for p in record.declared if not p.initial}


def _copy(value):
    if value is None or isinstance(value, (int, float)):
        return None if value is None else float(value)
    return np.array(value, dtype=float)


def _same(a, b):
    """Whether two parameter values are equal (``False`` for what cannot be compared)."""
    if a is None or b is None:
        return a is b
    try:
        return bool(np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float)))
    except (TypeError, ValueError):
        return False


def _frozen(changes):
    """A hashable key of ``changes``, or ``None`` when a value is not numeric."""
    try:
        return tuple(sorted((k, None if v is None else
                             tuple(np.asarray(v, dtype=float).reshape(-1).tolist()),
                             np.shape(v)) for k, v in changes.items()))
    except (TypeError, ValueError):
        return None


class DeclaredSystem(ct.NonlinearIOSystem):
    """A block of this package as a python-control system.

    Its update and output are its :class:`~hysteresis_ftc.declare.Kernel`'s
    scalar functions, and its ``params`` are its parameters under keys that
    carry its name (:func:`param_key`): ``{"actuator1.mu1": 1.0, ...}``.
    Values given to python-control (``input_output_response(...,
    params=...)``, ``linearize``, ``find_eqpt``, ``dynamics``, an
    interconnection's ``params``) make the block again with its own factory,
    checked against its declarations with their messages, and the block
    then evaluates the kernel of those values (compiled code is shared:
    nothing is compiled again).

    Parameters
    ----------
    kernel : Kernel
        The block's kernel, for its recorded parameter values.
    name : str
    inputs, outputs, states : sequence of str
        The signal names (``states`` empty for a block without state).

    Notes
    -----
    python-control hands every block of an interconnection the whole merged
    dict of the loop's parameters, so a block takes the keys that carry its
    name and leaves the others to their blocks. Called directly (the block
    alone, not inside an interconnection), it refuses any key that is not
    one of its own, a bare ``"mu1"`` included, naming the key it expected;
    inside an interconnection a key that names the block but none of its
    parameters (``"actuator1.mu3"``) is refused, and a key that names no
    block at all is python-control's to ignore (as it ignores any unknown
    key): :func:`hysteresis_ftc.simulate` refuses those too. A block tells
    the two calls apart by the keys it receives: an interconnection always
    passes the block's own keys along (python-control starts every block's
    dict from the block's ``params``).

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> act = bouc_wen_actuator(name="actuator1")
    >>> act.params["actuator1.chi1"]
    1.0
    >>> T = np.linspace(0.0, 2.0, 201)
    >>> U = [2.0 * np.sin(T), 2.0 * np.cos(T)]
    >>> soft = ct.input_output_response(act, T, U, params={"actuator1.chi1": 0.5})
    >>> stiff = ct.input_output_response(act, T, U)
    >>> bool(np.max(np.abs(soft.outputs - stiff.outputs)) > 0.1)
    True
    """

    def __init__(self, kernel: Kernel, *, name: str, inputs: Sequence[str],
                 outputs: Sequence[str], states: Sequence[str] = ()) -> None:
        self._default_kernel = kernel
        self._rebuilt: dict[Any, Kernel] = {}
        self._assigned: dict[str, Any] = {}
        self._bind(kernel)
        states = list(states)
        super().__init__(self._updfcn if states else None, self._outfcn, name=name,
                         inputs=list(inputs), outputs=list(outputs),
                         states=states or None)

    # -- python-control's params -----------------------------------------------
    @property
    def params(self) -> dict[str, Any]:
        """The block's parameters by python-control key (``"<block>.<name>"``)."""
        own = {param_key(self.name, k): v for k, v in block_params(self).items()}
        own.update(self._assigned)
        return own

    @params.setter
    def params(self, values):
        # python-control's constructor assigns the params it was given (none);
        # assigned values are defaults of the block's evaluation from then on
        self._assigned = dict(values or {})

    def _update_params(self, params):
        incoming = dict(params or {})
        own = self.params
        self._current_params = {**own, **incoming}
        self._bind(self._kernel_for(incoming, own))
        # python-control calls this before it integrates, linearizes or
        # searches from a state: the first evaluation is at that state
        self._start_unchecked = self._kernel.memory is not None

    def _kernel_for(self, incoming, own, *, caller=None, label=None):
        """The kernel of this block with the values of ``incoming`` (python-control keys)."""
        prefix = param_key(self.name, "")
        alone = not own.keys() <= incoming.keys()  # see Notes: a loop passes every own key
        unknown = [k for k in incoming if k not in own
                   and (alone or (isinstance(k, str) and k.startswith(prefix)))]
        if unknown:
            self._refuse_keys(unknown, own, incoming, caller)
        base = block_params(self)
        wanted = {**own, **{k: v for k, v in incoming.items() if k in own}}
        changes = {k[len(prefix):]: v for k, v in wanted.items()
                   if not _same(v, base.get(k[len(prefix):]))}
        if not changes:
            return self._default_kernel
        key = _frozen(changes)
        hit = self._rebuilt.get(key) if key is not None else None
        if hit is not None:
            return hit
        kernel = block_info(self.rebuilt(changes, caller=caller, label=label)).kernel
        if key is not None:
            if len(self._rebuilt) >= _CACHE_SIZE:
                self._rebuilt.pop(next(iter(self._rebuilt)))
            self._rebuilt[key] = kernel
        return kernel

    def rebuilt(self, changes: Mapping[str, Any], *, caller: str | None = None,
                label: Callable[[str], str] | None = None) -> DeclaredSystem:
        """This block made again by its factory with some parameters changed.

        Parameters
        ----------
        changes : dict
            Parameter names (the block's own, ``"mu1"``) to new values.
        caller : str, optional
            Who reports a bad value (default: the block's factory).
        label : callable, optional
            ``label(key) -> str``: how a bad value's parameter is named
            (default: its python-control key, ``"actuator1.mu1"``).

        Returns
        -------
        DeclaredSystem
            The new block, with the same name and signals.

        Raises
        ------
        hysteresis_ftc.errors.ParameterError
            For a value outside the parameter's domain, with the factory's
            message naming the key, or a value that changes the block's
            signals (the number of plays of a Prandtl-Ishlinskii actuator).
        """
        record = block_info(self)
        caller = caller or (record.factory if record is not None else self.name)
        label = label or (lambda key: key)
        names = {name: label(param_key(self.name, name))
                 for name in {*block_params(self), *changes}}
        renames = {**names, **{f"params[{n}]": lab for n, lab in names.items()}}
        try:
            with as_caller(caller, renames):
                new = rebuild(self, **dict(changes))
        except ParameterError:
            raise
        except (TypeError, ValueError) as exc:  # a pattern's own check, say
            name = next(iter(changes))
            fail(caller, names[name], f"a value the block {self.name!r} accepts ({exc})",
                 changes[name], type(exc))
        for what in ("input_labels", "output_labels", "state_labels"):
            if list(getattr(new, what)) != list(getattr(self, what)):
                name = next(iter(changes))
                signal = what.split("_")[0]
                fail(caller, names[name], f"a value that keeps the {signal}s of the block "
                     f"{self.name!r} ({list(getattr(self, what))}; it gives "
                     f"{list(getattr(new, what))}: build the block again instead)",
                     changes[name])
        return new

    def _refuse_keys(self, unknown, own, incoming, caller):
        record = block_info(self)
        who = caller or (f"the block {self.name!r}" + (
            f" ({record.factory})" if record is not None else ""))
        hints = [f"{k!r} is {param_key(self.name, k)!r}" for k in unknown
                 if isinstance(k, str) and param_key(self.name, k) in own]
        if own:
            expected = (f"a dict whose keys are among {sorted(own)} (a block's parameters "
                        "carry its name" + (f": {', '.join(hints)}" if hints else "") + ")")
        else:
            expected = f"empty or None (the block {self.name!r} has no parameters)"
        fail(who, "params", expected, incoming)

    # -- python-control's evaluation ---------------------------------------------
    def _bind(self, kernel):
        self._kernel = kernel
        self._stages = [(np.array(st.outputs, dtype=int), st.fn) for st in kernel.stages]

    @property
    def kernel(self) -> Kernel:
        """The kernel python-control evaluates now (that of the last ``params``)."""
        return self._kernel

    def _rhs(self, t, x, u):
        xs, us = np.asarray(x, dtype=float).tolist(), np.asarray(u, dtype=float).tolist()
        if getattr(self, "_start_unchecked", False):
            self._check_start(t, xs, us)
        return np.array(self._kernel.update(t, xs, us), dtype=float)

    def _check_start(self, t, xs, us):
        """A memory block starts python-control's integration from its own memory.

        python-control integrates a memory block's rate form (the plays of
        a Prandtl-Ishlinskii model), which follows the operator only from a
        state its memory would keep: the state must equal its projection
        (each play's memory within its band around the input). Anything
        else would give a wrong answer without a word.
        """
        self._start_unchecked = False
        projected = np.asarray(self._kernel.memory(t, xs, us), dtype=float)
        off = np.abs(np.asarray(xs) - projected) > 1e-12 * (1.0 + np.abs(projected))
        if np.any(off):
            record = block_info(self)
            who = f"the block {self.name!r}" + (f" ({record.factory})" if record else "")
            fail(who, "X0", "a state its memory keeps at the start, here "
                 f"{projected.tolist()} for the input {us} (python-control integrates "
                 "the plays' rate form, which follows the operator only from memories "
                 "within their bands; hysteresis_ftc.initial_state gives such a state, "
                 "and hysteresis_ftc.simulate projects any state itself)", xs)

    def _out(self, t, x, u):
        xs = np.asarray(x, dtype=float).tolist()
        us = np.asarray(u, dtype=float).tolist()
        y = np.empty(self.noutputs)
        for outs, fn in self._stages:
            y[outs] = fn(t, xs, us)
        return y

    def _updfcn(self, t, x, u, params):
        kernel = self._kernel_for(dict(params or {}), self.params)
        return np.array(kernel.update(t, np.asarray(x, dtype=float).tolist(),
                                      np.asarray(u, dtype=float).tolist()), dtype=float)

    def _outfcn(self, t, x, u, params):
        kernel = self._kernel_for(dict(params or {}), self.params)
        xs, us = np.asarray(x, dtype=float).tolist(), np.asarray(u, dtype=float).tolist()
        y = np.empty(self.noutputs)
        for st in kernel.stages:
            y[list(st.outputs)] = st.fn(t, xs, us)
        return y


def with_params(system: Any, params: Mapping[str, Any] | None, *,
                caller: str = "with_params") -> Any:
    """``system`` with the python-control ``params`` applied, its blocks made again.

    What ``control.input_output_response(system, ..., params=params)``
    evaluates, as a system of its own: each block of this package whose
    keys appear is made again by its factory with those values (checked
    against its declarations), so that everything derived from the block
    (its compiled kernel, the instants of its failures, its checks of the
    horizon) follows the values; a block from outside the package keeps
    its python-control ``params``, updated. The compiled code of the
    equations is shared: a loop whose blocks keep their structure compiles
    nothing again.

    Parameters
    ----------
    system : control.NonlinearIOSystem
        A block of this package, an interconnection of blocks, or a loop
        from :func:`~hysteresis_ftc.compile_loop` (its loop is used).
    params : dict or None
        python-control keys (``"actuator1.mu1"``, see :func:`param_key`) to
        values; every key must be one of ``system.params``.
    caller : str, default="with_params"
        The function named in the messages.

    Returns
    -------
    control.NonlinearIOSystem
        ``system`` itself when ``params`` is empty, else a new system with
        the same signals and states.

    Raises
    ------
    hysteresis_ftc.errors.ParameterError
        For a key ``system`` does not have (naming it and listing the
        system's keys), or a value its block's declaration refuses (the
        factory's message, naming ``params['<key>']``).

    Examples
    --------
    >>> from hysteresis_ftc.systems import paper
    >>> from hysteresis_ftc.declare import with_params
    >>> loop = paper.closed_loop_case(1)
    >>> soft = with_params(loop, {"actuator1.chi1": 0.5})
    >>> soft.params["actuator1.chi1"], soft.params["actuator2.chi1"]
    (0.5, 1.0)
    """
    if params is None:
        return system
    if not isinstance(params, Mapping):
        fail(caller, "params", "a dict of python-control parameter keys to values", params,
             TypeError)
    if not params:
        return system
    compiled = getattr(system, "compiled", None)
    if compiled is not None:
        system = compiled.loop
    known = system.params
    unknown = [k for k in params if k not in known]
    if unknown:
        hints = [f"{k!r} names no block's parameter" for k in unknown]
        fail(caller, "params", f"a dict whose keys are among {sorted(known)} (a block's "
             f"parameters carry its name, 'actuator1.mu1'; {', '.join(hints)})",
             dict(params))

    def label(key):
        return f"params[{key!r}]"

    def remade(block):
        if not isinstance(block, DeclaredSystem):
            return block
        prefix = param_key(block.name, "")
        changes = {k[len(prefix):]: v for k, v in params.items()
                   if k in block.params and not _same(v, block.params[k])}
        return block.rebuilt(changes, caller=caller, label=label) if changes else block

    if isinstance(system, DeclaredSystem):
        return remade(system)
    if not isinstance(system, ct.InterconnectedSystem):  # a foreign block
        new = copy.copy(system)
        new.params = {**system.params, **params}
        new._update_params(None)
        return new
    subs = [remade(s) for s in system.syslist]
    new = ct.InterconnectedSystem(
        subs, inputs=list(system.input_labels), outputs=list(system.output_labels),
        states=list(system.state_labels), name=system.name,
        params={**system.params, **{k: v for k, v in params.items()}})
    new.set_connect_map(system.connect_map)
    new.set_input_map(system.input_map)
    new.set_output_map(system.output_map)
    new._update_params(None)
    record = block_info(system)
    if record is not None:
        attach(new, factory=record.factory, params=record.params, x0=record.x0,
               kernel=record.kernel, declared=record.declared, call=record.call,
               rebuild=record.rebuild, checks=record.checks, guards=record.guards)
        # the instants of the failures are the blocks' own, made again
        made = block_info(new)
        assert made is not None  # attached just above
        made.events = ()
    return new

