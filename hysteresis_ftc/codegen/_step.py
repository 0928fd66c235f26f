"""The digital controller's step, declared once as data for every printer.

A computer that runs the loop's controller at the period ``Ts`` does the
same thing at every sampling instant ``t_k``: from the measured signals and
its current estimates it computes the command (5)-(11), then it advances
the estimates one period by the forward Euler rule applied to the update
laws (12)-(13). :class:`DigitalStep` holds that step as a straight-line
program of sympy assignments with readable names (``z2``, ``alpha1``,
``dalpha1_dx1``), made by :func:`digital_step` from the blocks' symbolic
forms (:class:`~hysteresis_ftc.declare.Symbolic`) in the loop's own
evaluation order; printers consume it (C for targets,
:func:`~hysteresis_ftc.codegen.export_c`). Nothing in it depends on a
printer or a precision.
"""

from __future__ import annotations

import hashlib
import keyword
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from ..declare import block_info, check_real, fail
from ..errors import ParameterError, parameter_error
from ._fragments import block_lines

if TYPE_CHECKING:  # pragma: no cover - for the annotations only
    import control as ct

__all__ = ["DigitalStep", "Quantity", "Assignment", "digital_step", "identifier",
           "NotExportableError", "REFERENCES", "RESERVED", "DERIVED"]

#: Accepted values of the ``reference`` parameter: the reference printed from
#: its expression of ``t``, or its derivatives read as inputs of the step.
REFERENCES = ("expression", "input")

#: Names a step never gives a quantity: the arguments and locals of a printed
#: step (``t``, ``x``, ``yr``, ``u``, ``s``, ``finite_inputs``, ...), C99's and
#: Python's keywords and the functions of C99's ``<math.h>``, so that every
#: name is an identifier in both languages.
RESERVED = frozenset("""
    t x yr u s status ok finite_inputs finite_results
    auto break case char const continue default do double else enum extern float
    for goto if inline int long register restrict return short signed sizeof static
    struct switch typedef union unsigned void volatile while _Bool _Complex _Imaginary
    acos asin atan atan2 cos sin tan acosh asinh atanh cosh sinh tanh exp exp2 expm1
    log log10 log1p log2 logb pow sqrt cbrt hypot erf erfc lgamma tgamma ceil floor
    fmod remainder round trunc fabs fmin fmax fma copysign nan isfinite isnan isinf
    signbit frexp ldexp modf scalbn ilogb nearbyint rint lrint lround
    """.split()) | frozenset(keyword.kwlist) | frozenset(
    f"{f}f" for f in "acos asin atan atan2 cos sin tan acosh asinh atanh cosh sinh "
                     "tanh exp exp2 expm1 log log10 log1p log2 pow sqrt cbrt hypot "
                     "fabs fmod floor ceil".split())

_CALLER = "export_c"
_INDEX = re.compile(r"^(?P<base>[^\[\]]+)\[(?P<i>\d+)(?:,\s*(?P<j>\d+))?\]$")
#: The update law of each estimate that closed_loop wires: (12) and (13).
_UPDATE_LAWS = {"a_hat": "(12)", "k_hat": "(13)"}
#: The controller's inputs that are rates: a sampled controller has none.
_RATES = ("x_dot", "xi_dot", "a_hat_dot", "k_hat_dot")


class NotExportableError(ParameterError):
    """A loop whose controller cannot be printed: the message names the block, and why.

    A :class:`~hysteresis_ftc.errors.ParameterError` of the ``loop`` parameter.

    Parameters
    ----------
    caller : str
    block : str
        The loop's block that cannot be printed (``"controller"``).
    why : str
        What it is that keeps it from being printed, as the end of "the
        block ... " (``"is a plain control.nlsys (only callables)"``).

    Attributes
    ----------
    block, why
        As given.
    """

    EXPECTED = "a loop whose controller is declared by equations"

    def __init__(self, caller: str, block: str, why: str):
        self.block, self.why = block, why
        super().__init__(caller, "loop", self.EXPECTED, f"block {block!r} {why}")

    def message(self) -> str:
        return (f"The 'loop' parameter of {self.caller} must be {self.expected}. Got a "
                f"loop whose block {self.block!r} {self.why} instead.")

    def renamed(self, caller: str, parameter: str | None = None) -> NotExportableError:
        return type(self)(caller, self.block, self.why)

    def __reduce__(self):
        return (type(self), (self.caller, self.block, self.why))


def identifier(label: str) -> str:
    """An identifier for the signal or parameter ``label``, in the paper's style.

    Indices count from 1, as the paper's symbols do (``x[0]`` is ``x1``,
    ``Gamma[0,0]`` is ``Gamma_11``), except the reference's, which are its
    derivatives' orders (``yr[2]`` is ``yr2``, the second derivative).

    Examples
    --------
    >>> from hysteresis_ftc.codegen import identifier
    >>> identifier("x[0]"), identifier("Gamma_k[1,2]"), identifier("yr[0]")
    ('x1', 'Gamma_k_23', 'yr0')
    """
    m = _INDEX.match(label.replace(" ", ""))
    if m is not None:
        base, i, j = m.group("base"), int(m.group("i")), m.group("j")
        if j is not None:
            j = int(j)
            sep = "" if i < 9 and j < 9 else "_"
            label = f"{base}_{i + 1}{sep}{j + 1}"
        else:
            label = f"{base}{i if base == 'yr' else i + 1}"
    name = re.sub(r"\W", "_", label, flags=re.ASCII).strip("_") or "q"
    return f"q{name}" if name[0].isdigit() else name


@dataclass(frozen=True)
class Quantity:
    """A named value of the step.

    Attributes
    ----------
    name : str
        What the loop calls it: a signal (``"x[0]"``, ``"a_hat[0]"``,
        ``"uc[1]"``) or a parameter (``"c1"``, ``"Gamma_k[0,0]"``).
    symbol : sympy.Symbol
        Its symbol in ``DigitalStep.program``, named by :func:`identifier`.
    note : str
        What it is, with the paper's equation when there is one.

    Examples
    --------
    >>> from hysteresis_ftc.codegen import Quantity, digital_step
    >>> from hysteresis_ftc.systems import paper
    >>> quantity = digital_step(paper.closed_loop_case(1), Ts=1e-3).inputs[0]
    >>> quantity
    Quantity(name='x[0]', symbol=x1, note='measured')
    """

    name: str
    symbol: sp.Symbol
    note: str = ""


@dataclass(frozen=True)
class Assignment:
    """One line of the step's program: ``target = expr``.

    Attributes
    ----------
    target : sympy.Symbol
    expr : sympy.Expr
    note : str
        The paper's equation the quantity comes from, or ``""``.
    block : str
        The loop's block the line belongs to (``"reference"``,
        ``"controller"``, ``"adaptation"``).

    Examples
    --------
    >>> from hysteresis_ftc.codegen import Assignment, digital_step
    >>> from hysteresis_ftc.systems import paper
    >>> step = digital_step(paper.closed_loop_case(1), Ts=1e-3)
    >>> sorted({line.block for line in step.program})
    ['adaptation', 'controller', 'reference']
    >>> next(line for line in step.program if line.note == "(8)")
    Assignment(target=g, expr=exp(2.5*atan(t)), note='(8)', block='controller')
    """

    target: sp.Symbol
    expr: sp.Expr
    note: str
    block: str


@dataclass(frozen=True, eq=False)
class DigitalStep:
    """The digital controller of a loop, one sampling instant of it, as data.

    At the instant ``t`` (``time``), the ``program`` computes, in
    order, every quantity the ``commands``, the ``errors`` and the
    ``rates`` need from the ``inputs`` (the measured signals), the
    ``references`` (with ``reference="input"``), the ``estimates``
    and the ``constants``. The estimates then advance one period by
    forward Euler: the next value of ``estimates[i]`` is
    ``estimates[i] + Ts * rates[i]`` (``next_estimates``), exactly what
    :func:`~hysteresis_ftc.sensing.simulate_sampled`'s computer does.

    Attributes
    ----------
    loop : str
        The loop's name.
    key : str
        The model's structure key (:meth:`~hysteresis_ftc.StrictFeedbackModel.structure_key`).
    controller : str
        The factory of the loop's controller block.
    Ts : float
        The sample period in seconds.
    time : sympy.Symbol
        ``t``, in seconds.
    inputs : tuple of Quantity
        The measured signals (``x[i]``, ``xi[i]``), in the order a step reads them.
    references : tuple of Quantity
        ``yr[0] .. yr[rho]``, the reference and its derivatives, when they
        are inputs of the step; empty when it computes them from
        ``reference``.
    estimates : tuple of Quantity
        The step's state: ``a_hat[i]`` then ``k_hat[i]`` (empty for a
        controller that does not adapt).
    initial : tuple of float
        The estimates' initial values (the loop's ``a_hat0``, ``k_hat0``).
    constants : tuple of (Quantity, float)
        The named constants and their values (the design gains, the
        adaptation gains, ``Ts``).
    program : tuple of Assignment
        The straight-line program, each line reading only earlier targets,
        inputs, references, estimates, constants and ``time``.
    commands : tuple of Quantity
        ``uc[j]``, the command of each actuator (11).
    errors : tuple of Quantity
        ``z[i]``, the error coordinates (5), when the controller gives them.
    rates : tuple of sympy.Expr
        The derivative of each estimate by the update laws (12)-(13).
    reference : sympy.Expr or None
        The reference ``y_r`` as an expression of ``time`` (``None``
        with ``reference="input"``).
    gain : sympy.Expr or None
        The high-gain function of (8), for the record.
    sizes : dict
        ``{"x": .., "yr": .., "u": .., "a_hat": .., "k_hat": .., "z": ..}``.

    Examples
    --------
    >>> from hysteresis_ftc.codegen import DigitalStep, digital_step
    >>> from hysteresis_ftc.systems import paper
    >>> step = digital_step(paper.closed_loop_case(1), Ts=1e-3)
    >>> isinstance(step, DigitalStep), [q.name for q in step.estimates][:2]
    (True, ['a_hat[0]', 'k_hat[0]'])
    """

    loop: str
    key: str
    controller: str
    Ts: float
    time: sp.Symbol
    inputs: tuple
    references: tuple
    estimates: tuple
    initial: tuple
    constants: tuple
    program: tuple
    commands: tuple
    errors: tuple
    rates: tuple
    reference: object
    gain: object
    sizes: dict

    @property
    def Ts_symbol(self) -> sp.Symbol:
        """The constant that holds ``Ts`` in the program (a step without
        estimates has none, and needs none)."""
        return next((q.symbol for q, _ in self.constants if q.name == "Ts"),
                    sp.Symbol("Ts", real=True))

    @property
    def next_estimates(self) -> tuple:
        """``estimates[i] + Ts * rates[i]``: the estimates one period later."""
        Ts = self.Ts_symbol
        return tuple(e.symbol + Ts * r for e, r in zip(self.estimates, self.rates))

    def fingerprint(self) -> str:
        """A digest of what the step computes: equal for equal programs,
        constants (except the initial estimates) and periods."""
        text = repr((self.inputs, self.references, self.estimates, self.constants,
                     [(a.target, sp.srepr(a.expr)) for a in self.program],
                     self.commands, self.errors, [sp.srepr(r) for r in self.rates],
                     self.Ts))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


#: What a printer may append to a quantity's name for a local of its own:
#: the estimate one period later, its increment, a function of time in double.
DERIVED = ("_next", "_inc", "_d")


class _Names:
    """Identifiers for the quantities of one step, each used once, and none
    equal to a name a printer derives from another (:data:`DERIVED`)."""

    def __init__(self):
        self.used = set(RESERVED)

    def _free(self, name):
        return name not in self.used and not any(name + d in self.used for d in DERIVED)

    def take(self, wanted, block=""):
        base = identifier(wanted)
        name = base
        if not self._free(name) and block:
            name = f"{identifier(block)}_{base}"
        k = 2
        while not self._free(name):
            name, k = f"{base}_{k}", k + 1
        self.used |= {name, *(name + d for d in DERIVED)}
        return sp.Symbol(name, real=True)


def _refuse(block, why):
    raise NotExportableError(_CALLER, block, why)


def _symbolic(block, kernel, role):
    """The block's symbolic form, or the one clear refusal."""
    sym = kernel.symbolic
    if sym is None:
        info = block_info(block)
        what = ("is a plain control.nlsys (only callables)" if info is None else
                f"(from {info.factory}) has no symbolic form on its kernel")
        _refuse(block.name, f"{what}: the {role} cannot be printed. Declare it with "
                "blocks.equations_block")
    return sym


def digital_step(loop: ct.InterconnectedSystem, *, Ts: float,
                 reference: str = "expression") -> DigitalStep:
    """The digital controller of ``loop`` at period ``Ts``, as a :class:`DigitalStep`.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From :func:`hysteresis_ftc.systems.closed_loop`. Its controller
        block, reference and update laws must be declared by equations (a
        :class:`~hysteresis_ftc.declare.Symbolic` form on their kernels: the
        paper's controller, the baselines and a
        :func:`~hysteresis_ftc.blocks.equations_block` are), the controller
        without states, and its command must not read a rate (``x_dot``
        and the like), which a sampled controller does not have.
    Ts : float, > 0
        The sample period in seconds.
    reference : {"expression", "input"}, default="expression"
        ``"expression"`` prints the reference ``y_r(t)`` and the
        derivatives the controller reads from its expression;
        ``"input"`` makes them inputs of the step.

    Returns
    -------
    DigitalStep

    Raises
    ------
    NotExportableError
        (a ``ValueError``) naming the block that cannot be printed, and why.

    Examples
    --------
    >>> from hysteresis_ftc.codegen import digital_step
    >>> from hysteresis_ftc.systems import paper
    >>> step = digital_step(paper.closed_loop_case(1), Ts=1e-3)
    >>> [q.name for q in step.inputs], [q.name for q in step.commands], step.Ts
    (['x[0]', 'x[1]'], ['uc[0]', 'uc[1]'], 0.001)
    >>> len(step.program) > 0
    True
    """
    from ._loop import CompiledLoop

    Ts = check_real(_CALLER, "Ts", Ts, low=0.0, closed="neither")
    if not isinstance(reference, str) or reference not in REFERENCES:
        fail(_CALLER, "reference", f"one of {list(REFERENCES)}", reference)
    info = block_info(loop)
    if info is None or info.factory != "closed_loop":
        raise parameter_error(_CALLER, "loop", "a loop from hysteresis_ftc.systems."
                              "closed_loop", loop, TypeError)
    model = info.params["model"]
    plan = CompiledLoop(loop, "python")
    return _Builder(loop, plan, model, Ts, reference).build()


class _Builder:
    """Makes one :class:`DigitalStep` (see :func:`digital_step`)."""

    def __init__(self, loop, plan, model, Ts, reference):
        self.loop, self.plan, self.model, self.Ts = loop, plan, model, Ts
        self.by_input = reference == "input"
        subs = loop.syslist
        index = {s.name: b for b, s in enumerate(subs)}
        for name in ("controller", "reference", "plant"):
            if name not in index:
                fail(_CALLER, "loop", f"a closed loop with a block named {name!r}", loop)
        self.b_ctrl, self.b_ref = index["controller"], index["reference"]
        self.b_adapt, self.b_plant = index.get("adaptation"), index["plant"]
        ctrl = subs[self.b_ctrl]
        if ctrl.nstates:
            _refuse(ctrl.name, f"has states ({', '.join(ctrl.state_labels)}): the digital "
                    "step holds only the estimates of the update laws")
        self.ours = {self.b_ctrl, self.b_ref} | ({self.b_adapt} - {None})
        self.names = _Names()
        self.t = sp.Symbol("t", real=True)
        self.out = {}        # the loop's output index -> its expression in the step
        self.maps = {}       # block -> canonical name -> expression in the step
        self.labels = {}     # block -> its Symbolic's labels
        self.inputs, self.references, self.estimates, self.initial = [], [], [], ()
        self.constants, self.const_by_name, self.program = [], {}, []
        self.rates_by_state = {}

    # -- which stages, in the loop's order ------------------------------------
    def _needed_nodes(self):
        """The loop's nodes ``(block, stage)`` the step evaluates, in the loop's order:
        those the commands, the error coordinates and the update laws need."""
        plan, subs = self.plan, self.loop.syslist
        node_of = {}
        for n, (b, si) in enumerate(plan.nodes):
            for o in plan.kernels[b].stages[si].outputs:
                node_of[plan.y_off[b] + o] = n
        ctrl = subs[self.b_ctrl]
        targets = {node_of[plan.y_off[self.b_ctrl] + o]
                   for o, lab in enumerate(ctrl.output_labels)
                   if lab.split("[")[0] in ("uc", "z")}
        if self.b_adapt is not None:
            k = plan.kernels[self.b_adapt]
            if k.derivative_outputs is not None:
                targets |= {node_of[plan.y_off[self.b_adapt] + o]
                            for o in k.derivative_outputs}
            else:  # its update reads every input: every stage feeding it
                targets |= {node_of[j] for i in range(subs[self.b_adapt].ninputs)
                            for j in np.flatnonzero(plan.C[plan.u_off[self.b_adapt] + i])
                            if plan.nodes[node_of[j]][0] in self.ours}
        need, stack = set(), list(targets)
        while stack:
            n = stack.pop()
            if n in need:
                continue
            need.add(n)
            b, si = plan.nodes[n]
            for i in plan.kernels[b].stages[si].inputs:
                for j in np.flatnonzero(plan.C[plan.u_off[b] + i]):
                    src = node_of[j]
                    if self._computed(plan.nodes[src][0]):
                        stack.append(src)
        return [plan.nodes[n] for n in plan.order_nodes if n in need]

    def _computed(self, b):
        """Whether the step computes block ``b``'s outputs (else reads them)."""
        return b in self.ours and not (b == self.b_ref and self.by_input)

    # -- names ------------------------------------------------------------------
    def _source(self, j, reader, label):
        """The step's expression of the loop's output ``j``, read by block ``reader``."""
        hit = self.out.get(j)
        if hit is not None:
            return hit
        plan, subs = self.plan, self.loop.syslist
        b = int(np.searchsorted(plan.y_off, j, side="right") - 1)
        out_label = subs[b].output_labels[j - plan.y_off[b]]
        if b == self.b_plant and out_label.split("[")[0] in ("x", "xi"):
            q = Quantity(out_label, self.names.take(out_label), "measured")
            self.inputs.append(q)
        elif b == self.b_ref and self.by_input:
            q = Quantity(out_label, self.names.take(out_label),
                         "the reference's derivative of this order")
            self.references.append(q)
        else:
            why = (f"reads the rate {label!r}, which a sampled controller does not have"
                   if label.split("[")[0] in _RATES else
                   f"reads {label!r} from block {subs[b].name!r}, which is not measured")
            _refuse(subs[reader].name, why)
        self.out[j] = q.symbol
        return q.symbol

    def _constant(self, name, value, note, block):
        """The symbol of a named constant: one per name and value, whichever
        blocks use it (the controller's tuning functions and the update law
        (12) share ``Gamma``)."""
        ident = identifier(name)
        hit = self.const_by_name.get(ident)
        if hit is not None and hit[1] == value:
            k = next(i for i, (q, _) in enumerate(self.constants) if q.symbol == hit[0])
            q = self.constants[k][0]
            if block and block not in q.note:
                self.constants[k] = (Quantity(q.name, q.symbol, f"{q.note}; {block}"),
                                     value)
            return hit[0]
        sym = self.names.take(name, block)
        self.constants.append((Quantity(name, sym, f"{block}: {note}" if note else block),
                               value))
        self.const_by_name.setdefault(ident, (sym, value))
        return sym

    def _estimates(self, adapt):
        x0 = block_info(adapt).x0
        for label in adapt.state_labels:
            base = label.split("[")[0]
            note = {"a_hat": "estimate of a", "k_hat": "estimate of k"}.get(base, "")
            law = _UPDATE_LAWS.get(base)
            self.estimates.append(Quantity(label, self.names.take(label),
                                           f"{note}, {law}" if law else note))
        self.initial = tuple(float(v) for v in x0)

    def _rate_note(self, i):
        """The update law of estimate ``i``."""
        return _UPDATE_LAWS.get(self.estimates[i].name.split("[")[0], "")

    def _start(self, b):
        """The canonical names of block ``b`` that do not change: time, states,
        parameters."""
        s, k = self.loop.syslist[b], self.plan.kernels[b]
        role = {self.b_ctrl: "controller", self.b_ref: "reference"}.get(b, "update laws")
        sym = _symbolic(s, k, role)
        labels = self.labels[b] = sym.labels() if sym.labels is not None else {}
        mapping = self.maps[b] = {"_T": self.t}
        if s.nstates:
            if b != self.b_adapt:
                _refuse(s.name, "has states the digital step does not hold")
            mapping.update((f"_X{i}", q.symbol) for i, q in enumerate(self.estimates))
        for p, value in enumerate(sym.params):
            name, note = labels.get(f"_P{p}", (f"{s.name}_p{p}", ""))
            value = float(value)
            # a zero constant (an off-diagonal entry of Gamma_k) is printed as
            # 0: exact for finite values, and no multiplication by it is left
            mapping[f"_P{p}"] = (sp.Integer(0) if value == 0.0
                                 else self._constant(name, value, note, s.name))
        return sym

    def _stage(self, b, si):
        """The lines of stage ``si`` of block ``b`` (``len(stages)``: its update)."""
        plan, s, k = self.plan, self.loop.syslist[b], self.plan.kernels[b]
        sym = self._start(b) if b not in self.maps else k.symbolic
        mapping, labels = self.maps[b], self.labels[b]
        reads = k.stages[si].inputs if si < len(k.stages) else range(s.ninputs)
        for i in reads:
            row = plan.C[plan.u_off[b] + i]
            terms = [_times(float(row[j]), self._source(j, b, s.input_labels[i]))
                     for j in np.flatnonzero(row)]
            mapping[f"_U{i}"] = sp.Add(*terms)
        stage_io = tuple((tuple(st.outputs), tuple(st.inputs)) for st in k.stages)
        deriv = None if k.derivative_outputs is None else tuple(k.derivative_outputs)
        groups = block_lines((s.name, sym.key), stage_io, s.nstates, s.ninputs,
                             len(sym.params), deriv, sym.build, sym.memory_build)
        # an output that is a nameless temporary of this group names it
        named = {str(e): s.output_labels[int(target[2:])] for target, e in groups[si]
                 if target.startswith("_Y") and e.is_Symbol and str(e) not in labels
                 and str(e) not in mapping}
        for target, expr in groups[si]:
            expr = expr.xreplace({v: mapping[v.name] for v in expr.free_symbols
                                  if v.name in mapping})
            note = ""
            if target.startswith("_Y"):
                o = int(target[2:])
                if expr.is_Symbol or expr.is_Number:  # a copy: no line of its own
                    self.out[plan.y_off[b] + o] = mapping[target] = expr
                    continue
                new = self.names.take(s.output_labels[o], s.name)
                self.out[plan.y_off[b] + o] = new
                if b == self.b_adapt and o in (k.derivative_outputs or ()):
                    note = self._rate_note(k.derivative_outputs.index(o))
            elif target.startswith("_D"):
                i = int(target[2:])
                new = self.names.take(f"{s.state_labels[i]}_dot", s.name)
                self.rates_by_state[i] = new
                note = self._rate_note(i) if b == self.b_adapt else ""
            else:
                if expr.is_Number:  # a constant (a design with Gamma = 0): no line
                    mapping[target] = expr
                    continue
                name, note = labels.get(target, (named.get(target, f"tmp{target[2:]}"), ""))
                new = self.names.take(name, s.name)
            mapping[target] = new
            self.program.append(Assignment(new, expr, note, s.name))

    # -- the step -------------------------------------------------------------
    def build(self):
        plan, subs = self.plan, self.loop.syslist
        ctrl = subs[self.b_ctrl]
        adapt = None if self.b_adapt is None else subs[self.b_adapt]
        if adapt is not None:
            self._estimates(adapt)
        Ts_sym = self._constant("Ts", self.Ts, "", "the sample period, s")
        for b, si in self._needed_nodes():
            self._stage(b, si)
        rates = ()
        if adapt is not None:
            k = plan.kernels[self.b_adapt]
            if k.derivative_outputs is not None:
                rates = tuple(self.out[plan.y_off[self.b_adapt] + o]
                              for o in k.derivative_outputs)
            else:
                self._stage(self.b_adapt, len(k.stages))
                rates = tuple(self.rates_by_state[i] for i in range(adapt.nstates))
        commands = self._outputs(ctrl, "uc", "the command (11)")
        errors = self._outputs(ctrl, "z", "the error coordinate (5)")
        program = _live(self.program, [q.symbol for q in commands + errors] + list(rates))
        used = set().union(set(), *(a.expr.free_symbols for a in program),
                           *(sp.sympify(r).free_symbols for r in rates),
                           *(sp.sympify(q.symbol).free_symbols for q in commands + errors))
        constants = tuple((q, v) for q, v in self.constants
                          if q.symbol in used or (q.symbol == Ts_sym and self.estimates))
        inputs = tuple(sorted((q for q in self.inputs if q.symbol in used),
                              key=lambda q: _signal_order(q.name)))
        references = self._references(ctrl, used)
        ref_info = block_info(subs[self.b_ref]).params
        ctrl_info = block_info(ctrl)
        gain = None if ctrl_info is None else ctrl_info.params.get("gain")
        n_a = sum(1 for q in self.estimates if q.name.startswith("a_hat"))
        return DigitalStep(
            loop=self.loop.name, key=self.model.structure_key(),
            controller="controller" if ctrl_info is None else ctrl_info.factory,
            Ts=self.Ts, time=self.t,
            inputs=inputs, references=references, estimates=tuple(self.estimates),
            initial=tuple(self.initial), constants=constants, program=tuple(program),
            commands=commands, errors=errors, rates=rates,
            reference=None if self.by_input else ref_info["expr"].xreplace(
                {ref_info["t"]: self.t}),
            gain=None if gain is None else getattr(gain, "expr", None),
            sizes=dict(x=len(inputs), yr=len(references), u=len(commands), a_hat=n_a,
                       k_hat=len(self.estimates) - n_a, z=len(errors)))

    def _references(self, ctrl, used):
        """``yr[0] .. yr[rho]`` as inputs (``reference="input"``), or none."""
        if not self.by_input:
            return ()
        order = [f"yr[{k}]" for k in range(self.model.rho + 1)]
        extra = sorted({q.name for q in self.references if q.symbol in used} - set(order))
        if extra:
            _refuse(ctrl.name, f"reads {extra}, derivatives of the reference beyond "
                    f"y_r^({self.model.rho}) that reference='input' gives")
        by_name = {q.name: q for q in self.references}
        return tuple(by_name.get(lab) or Quantity(
            lab, self.names.take(lab), "the reference's derivative of this order")
            for lab in order)

    def _outputs(self, ctrl, base, note):
        plan = self.plan
        return tuple(Quantity(lab, self.out[plan.y_off[self.b_ctrl] + o], note)
                     for o, lab in enumerate(ctrl.output_labels)
                     if lab.split("[")[0] == base)


def _times(gain, expr):
    """``gain * expr`` without a factor of 1."""
    if gain == 1.0:
        return expr
    if gain == -1.0:
        return -expr
    return sp.Float(gain) * expr


def _signal_order(name):
    """``x[i]`` before ``xi[i]``, each by index."""
    m = _INDEX.match(name)
    return (0 if m.group("base") == "x" else 1, int(m.group("i")))


def _live(program, results):
    """The assignments the results depend on, in order."""
    need = set()
    for r in results:
        need |= sp.sympify(r).free_symbols
    kept = []
    for a in reversed(program):
        if a.target in need:
            kept.append(a)
            need |= a.expr.free_symbols
    return kept[::-1]
