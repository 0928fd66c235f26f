"""What a block knows about itself beyond its signals: its :class:`BlockRecord`.

python-control systems carry signals and states, not initial values, the
instants of their discontinuities, their parameters' declarations or how
they were made. Each factory records those in a :class:`BlockRecord`
attached to the block it returns (:func:`attach`), so that
:func:`hysteresis_ftc.initial_state`, :func:`hysteresis_ftc.simulate`, the
loop compiler and the studies can read them off any block diagram built
from the blocks (:func:`block_info`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    import control as ct

    from ._kernel import Kernel
    from ._params import Param

__all__ = ["BlockRecord", "Guard", "attach", "block_info", "record_of", "rebuild",
           "discontinuous_blocks"]

#: The attribute of a python-control system that holds its record.
_ATTR = "_hysteresis_ftc_record"


class Guard(Protocol):
    """A check of a block's states after every accepted solver step.

    ``guard(t, x, x_prev)`` receives the block's states now and at the
    step before and returns a message that stops the run (a
    :class:`~hysteresis_ftc.SimulationError` with reason ``"guard"``), or
    ``None``. A guard may carry ``first_trip(t, X, x_before)``, a
    vectorised search over output times that returns the index of its
    first suspect or ``None``.

    Examples
    --------
    >>> import numpy as np
    >>> def no_sign_change(t, x, x_prev):  # a guard: a message stops the run
    ...     if np.any(np.sign(x) != np.sign(x_prev)):
    ...         return f"a state changed sign at t = {t:g} s"
    ...     return None
    >>> no_sign_change(0.1, np.array([1.0]), np.array([2.0])) is None
    True
    >>> no_sign_change(0.2, np.array([-1.0]), np.array([1.0]))
    'a state changed sign at t = 0.2 s'
    """

    def __call__(self, t: float, x: np.ndarray, x_prev: np.ndarray) -> str | None: ...


@dataclass(eq=False)
class BlockRecord:
    """What a block of this package knows about itself.

    Attributes
    ----------
    factory : str
        The public factory that made the block (``"bouc_wen_actuator"``).
    params : dict
        Its parameters, checked, by name (and whatever else the factory
        records: the model, the failure pattern, the ISS report of a loop).
    x0 : numpy.ndarray
        The initial state, in the block's state order.
    events : tuple of float
        Instants where the block's equations are discontinuous (a failure
        begins or ends); :func:`hysteresis_ftc.simulate` integrates across
        them segment by segment.
    kernel : Kernel or None
        The fast evaluation of the block (:class:`~hysteresis_ftc.declare.Kernel`),
        which :func:`hysteresis_ftc.compile_loop` uses.
    declared : tuple of Param or None
        The declarations of the numeric entries of ``params`` (the names
        a study varies); ``None`` for a block without declarations.
    call : tuple or None
        ``(factory function, args, kwargs)`` of the call that made the block,
        from which :func:`~hysteresis_ftc.declare.rebuild` makes it again.
    rebuild : callable or None
        ``rebuild(**changes)`` when the block is not made again by calling
        its factory with changed arguments (the failure switch, whose
        parameters are its pattern's fields).
    checks : tuple of callable
        ``check(t_final)`` run by :func:`hysteresis_ftc.simulate` before
        the first step; each raises ``ValueError`` naming what fails (a
        drifting effectiveness that leaves ``(0, 1]`` within the horizon).
    guards : tuple of Guard
        Checks of the block's states after every accepted step (the plant's
        floor on ``|beta_j(x)|``).
    entries : callable or None
        ``entries() -> [(name, value)]``: the block's parameters when they are
        not its :attr:`declared` ones (the failure switch's are its pattern's
        fields, ``at``, ``value``), which :meth:`rebuild` takes by the same
        names; they are the block's python-control ``params`` (see
        :func:`~hysteresis_ftc.declare.block_params`).
    describing : callable or None
        ``describing(A) -> complex``: the describing function of a
        hysteresis model in closed form (a Prandtl-Ishlinskii actuator's,
        a weighted sum of backlash describing functions), which
        :func:`hysteresis_ftc.blocks.describing_function` uses instead of
        computing it on the steady cycle.
    plans : dict
        For a closed loop: its compiled evaluation plans
        (:class:`~hysteresis_ftc.codegen.CompiledLoop`), by back end, made
        once by :func:`hysteresis_ftc.simulate` and kept with the loop.

    Examples
    --------
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> from hysteresis_ftc.declare import BlockRecord, block_info
    >>> record = block_info(bouc_wen_actuator(name="actuator1", chi1=2.0))
    >>> isinstance(record, BlockRecord), record.factory, record.params["chi1"], record.x0.tolist()
    (True, 'bouc_wen_actuator', 2.0, [0.0])
    """

    factory: str
    params: dict[str, Any] = field(default_factory=dict)
    x0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    events: tuple[float, ...] = ()
    kernel: Kernel | None = None
    declared: tuple[Param, ...] | None = None
    call: tuple[Callable[..., Any], tuple[Any, ...], dict[str, Any]] | None = None
    rebuild: Callable[..., Any] | None = None
    checks: tuple[Callable[[float], None], ...] = ()
    guards: tuple[Guard, ...] = ()
    entries: Callable[[], list[tuple[str, Any]]] | None = None
    describing: Callable[[float], complex] | None = None
    plans: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def discontinuous(self) -> bool:
        """Whether the block's output jumps with its inputs (a pure sign)."""
        return bool(self.params.get("discontinuous"))


def attach(sys: ct.NonlinearIOSystem, *, factory: str, params: dict[str, Any] | None = None,
           x0: Sequence[float] | np.ndarray = (), events: Sequence[float] = (),
           kernel: Kernel | None = None, declared: Sequence[Param] | None = None,
           call: tuple[Callable[..., Any], tuple[Any, ...], dict[str, Any]] | None = None,
           rebuild: Callable[..., Any] | None = None,
           checks: Sequence[Callable[[float], None]] = (),
           guards: Sequence[Guard] = (),
           entries: Callable[[], list[tuple[str, Any]]] | None = None,
           describing: Callable[[float], complex] | None = None) -> ct.NonlinearIOSystem:
    """Attach a :class:`BlockRecord` to ``sys`` and return ``sys``.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        The block.
    factory, params, x0, events, kernel, declared, call, rebuild, checks, guards
    entries, describing
        The fields of :class:`BlockRecord`.

    Returns
    -------
    control.NonlinearIOSystem
        ``sys`` itself, with its record.

    Examples
    --------
    >>> import control as ct
    >>> from hysteresis_ftc.declare import attach, block_info
    >>> block = ct.nlsys(lambda t, x, u, p: -x + u, lambda t, x, u, p: 2 * x, inputs=1,
    ...                  outputs=1, states=1, name="mine")
    >>> block = attach(block, factory="mine", params={"k": 2.0}, x0=[1.0])
    >>> block_info(block).factory, block_info(block).x0.tolist()
    ('mine', [1.0])
    """
    setattr(sys, _ATTR, BlockRecord(
        factory=factory, params=dict(params or {}),
        x0=np.asarray(x0, dtype=float).reshape(-1),
        events=tuple(float(e) for e in events), kernel=kernel,
        declared=None if declared is None else tuple(declared), call=call,
        rebuild=rebuild, checks=tuple(checks), guards=tuple(guards), entries=entries,
        describing=describing))
    return sys


def block_info(sys: Any) -> BlockRecord | None:
    """The :class:`BlockRecord` of ``sys``, or ``None`` for a foreign system.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        Any system; blocks of this package and the loops made from them
        carry a record.

    Returns
    -------
    BlockRecord or None

    Examples
    --------
    >>> import control as ct
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> from hysteresis_ftc.declare import block_info
    >>> block_info(bouc_wen_actuator()).factory
    'bouc_wen_actuator'
    >>> block_info(ct.nlsys(lambda t, x, u, p: -x, None, states=1, outputs=1)) is None
    True
    """
    record = getattr(sys, _ATTR, None)
    return record if isinstance(record, BlockRecord) else None


def record_of(sys: Any) -> BlockRecord:
    """The :class:`BlockRecord` of a block that must have one.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        A block or loop made by this package.

    Returns
    -------
    BlockRecord

    Raises
    ------
    TypeError
        For a system made elsewhere, naming it.

    Examples
    --------
    >>> import control as ct
    >>> from hysteresis_ftc.declare import record_of
    >>> from hysteresis_ftc.systems import paper
    >>> record_of(paper.closed_loop_case(1)).factory
    'closed_loop'
    >>> record_of(ct.nlsys(lambda t, x, u, p: -x, None, states=1, outputs=1, name="foreign"))
    Traceback (most recent call last):
        ...
    TypeError: The system 'foreign' has no record of how it was made: ...
    """
    record = block_info(sys)
    if record is None:
        raise TypeError(f"The system {getattr(sys, 'name', sys)!r} has no record of how it "
                        "was made: it is not a block of hysteresis_ftc (build it with a "
                        "factory of hysteresis_ftc.blocks, equations_block, or closed_loop).")
    return record


def discontinuous_blocks(sys: Any) -> list[str]:
    """The names of the blocks of ``sys`` (itself included) whose output jumps.

    A block records ``discontinuous=True`` among its parameters when its
    output is a discontinuous function of its inputs (the pure sign of
    :func:`~hysteresis_ftc.blocks.sign_robust_controller`).

    Parameters
    ----------
    sys : control.NonlinearIOSystem

    Returns
    -------
    list of str

    Examples
    --------
    >>> from hysteresis_ftc import blocks
    >>> from hysteresis_ftc.declare import discontinuous_blocks
    >>> from hysteresis_ftc.systems import paper
    >>> discontinuous_blocks(paper.closed_loop_case(1))
    []
    >>> discontinuous_blocks(blocks.sign_robust_controller(paper.model()))
    ['controller']
    """
    info = block_info(sys)
    own = [sys.name] if info is not None and info.discontinuous else []
    return own + [name for sub in getattr(sys, "syslist", ())
                  for name in discontinuous_blocks(sub)]


def rebuild(block: Any, **changes: Any) -> Any:
    """``block`` made again by its factory, with some parameters changed.

    Raises
    ------
    ValueError
        If ``block`` did not record how it was made (a foreign block).

    Examples
    --------
    >>> from hysteresis_ftc.blocks import bouc_wen_actuator
    >>> from hysteresis_ftc.declare import rebuild
    >>> actuator = bouc_wen_actuator(name="actuator1")
    >>> rebuild(actuator, chi1=2.0).params["actuator1.chi1"], actuator.params["actuator1.chi1"]
    (2.0, 1.0)
    """
    info = block_info(block)
    if info is None or info.call is None:
        raise ValueError(f"The block {block.name!r} cannot be rebuilt: it did not "
                         "record its factory (build it with a factory of "
                         "hysteresis_ftc.blocks or equations_block).")
    if info.rebuild is not None:
        return info.rebuild(**changes)
    fn, args, kwargs = info.call
    return fn(*args, **{**kwargs, **changes})
