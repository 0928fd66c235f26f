"""C99 for targets: a printer of straight-line programs, and the controller's step.

:class:`CPrinter` prints sympy expressions as C99 in double or single
precision: floats printed to round-trip (with ``f`` in single precision),
the ``f`` variants of ``<math.h>`` in single precision, small integer powers
as products, a ``Piecewise`` as one conditional expression. :func:`c_lines`
prints any straight-line program, one ``const`` declaration a line, so the
printer serves any program of a loop (the blocks' groups of
:func:`~hysteresis_ftc.codegen._fragments.block_lines` as well as a
:class:`~hysteresis_ftc.codegen.DigitalStep`).

:func:`step_sources` prints a digital step as a header and a source that
follow the habits of generated code for targets: every name prefixed, the
state in a struct the caller owns, no globals, no allocation, no loop, sizes
as ``#define``, ``const`` inputs, ``<math.h>`` only, and a header that says
what each function does and which signal each index is.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp
from sympy.codegen.ast import float32, real
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import precedence

from ._fragments import block_lines, live, loop_lines

if TYPE_CHECKING:
    from collections.abc import Iterable

    from ._loop import CompiledLoop

__all__ = ["CPrinter", "c_lines", "step_sources", "state_fields", "PRECISIONS",
           "Field", "STATUS", "loop_source_c"]

#: Accepted values of the ``precision`` parameter, with their C types.
PRECISIONS = {"double": "double", "float": "float"}

#: What a step returns: 0, or why it changed nothing.
STATUS = {0: "OK", 1: "INPUT_NOT_FINITE", 2: "RESULT_NOT_FINITE"}


class CPrinter(C99CodePrinter):
    """sympy's C99 printer, for code a target compiles as it is.

    Parameters
    ----------
    precision : {"double", "float"}
        ``"float"`` prints every literal with ``f`` and calls the ``f``
        variants of ``<math.h>`` (``sinf``, ``expf``), so that the code
        builds with ``-Wdouble-promotion`` as an error.

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.codegen import CPrinter
    >>> x = sp.Symbol("x")
    >>> CPrinter().doprint(sp.sin(x) + 1.5 * x), CPrinter("float").doprint(sp.sin(x) + 1.5 * x)
    ('1.5*x + sin(x)', '1.5f*x + sinf(x)')
    """

    def __init__(self, precision: str = "double"):
        settings = {"type_aliases": {real: float32}} if precision == "float" else {}
        super().__init__(settings)
        self.precision = precision

    def literal(self, value: float) -> str:
        """``value`` as a C literal of the precision, read back exactly."""
        if self.precision == "float":
            text = str(np.float32(value))
            return (text if any(c in text for c in ".e") else f"{text}.0") + "f"
        text = repr(float(value))
        return text if any(c in text for c in ".e") else f"{text}.0"

    def _print_Float(self, expr):
        return self.literal(float(expr))

    def _print_Rational(self, expr):
        return self.literal(int(expr.p) / int(expr.q))

    def _print_Pow(self, expr):
        base, exp = expr.base, expr.exp
        if exp.is_Integer and 2 <= abs(int(exp)) <= 4:
            factor = self.parenthesize(base, precedence(sp.Mul(2, 3, evaluate=False)))
            product = "(" + "*".join([factor] * abs(int(exp))) + ")"
            return product if exp > 0 else f"{self.literal(1.0)}/{product}"
        if exp == -1:
            return f"{self.literal(1.0)}/{self.parenthesize(base, precedence(expr))}"
        return super()._print_Pow(expr)

    def _print_Piecewise(self, expr):
        if expr.args[-1].cond != True:  # noqa: E712 (a sympy boolean)
            raise ValueError("a Piecewise without a default branch cannot be printed")
        text = self._print(expr.args[-1].expr)
        for e, c in reversed(expr.args[:-1]):
            text = f"(({self._print(c)}) ? ({self._print(e)}) : ({text}))"
        return text

    def expression(self, expr: sp.Basic | float) -> str:
        """``expr`` as C, refusing what C cannot say (an undefined function)."""
        self._not_supported: set = set()
        text = self._print(sp.sympify(expr))
        if self._not_supported:
            raise ValueError(f"C cannot print {sorted(map(str, self._not_supported))}")
        return text


def c_lines(assignments: Iterable[tuple[str, sp.Basic | float, str]], ctype: str,
            printer: CPrinter, *, indent: str = "    ") -> list[str]:
    """One ``const <ctype> target = expr;`` line per assignment.

    Parameters
    ----------
    assignments : iterable
        ``(target, expr, note)`` triples (``note`` may be ``""``), in order.
    ctype : str
        The declared type.
    printer : CPrinter

    Returns
    -------
    list of str

    Examples
    --------
    >>> import sympy as sp
    >>> from hysteresis_ftc.codegen import CPrinter, c_lines
    >>> x, y = sp.symbols("x y")
    >>> c_lines([(y, sp.sin(x) + 1, "(5)")], "double", CPrinter())
    ['    const double y = sin(x) + 1;  /* (5) */']
    """
    out = []
    for target, expr, note in assignments:
        line = f"{indent}const {ctype} {target} = {printer.expression(expr)};"
        out.append(f"{line}  /* {_comment(note)} */" if note else line)
    return out


def _comment(text):
    """``text`` fit for a C comment on one line."""
    text = "".join(ch if ch.isprintable() else " " for ch in str(text))
    return text.replace("*/", "* /")


@dataclass(frozen=True)
class Field:
    """One member of the state struct: ``<name>_real name[size]``.

    Attributes
    ----------
    name : str
    size : int
    macro : str
        The suffix of the size's ``#define`` (``N_A_HAT`` for ``<NAME>_N_A_HAT``).
    doc : str
    """

    name: str
    size: int
    macro: str
    doc: str


def _groups(quantities):
    """The quantities grouped by their base name (``a_hat``, ``k_hat``), in order."""
    groups = {}
    for q in quantities:
        groups.setdefault(q.name.split("[")[0], []).append(q)
    return groups


def state_fields(step, compensated: bool) -> list[Field]:
    """The members of the state struct of ``step``, in order.

    The estimates by group (``a_hat``, ``k_hat``), their compensations with
    ``compensated`` (``<group>_c``), the last finite command ``u`` and the
    last error coordinates ``z``. A group of size 0 has no member.
    """
    groups = _groups(step.estimates)
    fields = [Field(base, len(qs), f"N_{base.upper()}",
                    qs[0].note.replace("estimate", "estimates"))
              for base, qs in groups.items()]
    if compensated:
        fields += [Field(f"{base}_c", len(qs), f"N_{base.upper()}",
                         f"the part of the increments of {base} its sum has not taken "
                         "in yet (compensated summation)") for base, qs in groups.items()]
    fields.append(Field("u", len(step.commands), "N_U", "the last finite command (11)"))
    if step.errors:
        fields.append(Field("z", len(step.errors), "N_Z",
                            "the error coordinates (5) of the last step"))
    return fields


def _signal_table(quantities, array):
    return [f" *   {array}[{i}]  {q.name}: {q.symbol}" + (f", {q.note}" if q.note else "")
            for i, q in enumerate(quantities)]


def step_sources(step, name: str, precision: str = "double", *, version: str = "",
                 compensated: bool | None = None) -> tuple[str, str]:
    """The header and the source of ``step`` for a C99 target.

    Parameters
    ----------
    step : DigitalStep
    name : str
        The prefix of every external name (``<name>_step``, ``<NAME>_N_X``).
    precision : {"double", "float"}
    version : str
        The package's version, for the banner.
    compensated : bool or None
        Sum the estimates' increments with Kahan's compensated summation;
        ``None`` does so in single precision (see the Deployment page: a
        single-precision sum stalls).

    Returns
    -------
    header, source : str
    """
    if compensated is None:
        compensated = precision == "float"
    real_t = f"{name}_real"
    N = name.upper()
    printer, dprinter = CPrinter(precision), CPrinter("double")
    fields = state_fields(step, compensated)
    groups = _groups(step.estimates)
    banner = _banner(step, name, precision, version, compensated)
    sizes = [("X", step.sizes["x"], "measured signals, x[]")]
    if step.references:
        sizes.append(("YR", len(step.references), "the reference and its derivatives, yr[]"))
    sizes += [("U", step.sizes["u"], "commands, u[]")]
    sizes += [(base.upper(), len(qs), f"estimates {base}[]") for base, qs in groups.items()]
    for base in ("a_hat", "k_hat"):
        if base not in groups:
            sizes.append((base.upper(), 0, f"estimates {base}[] (none: no update law)"))
    sizes.append(("Z", step.sizes["z"], "error coordinates z[]"))
    defines = [f"#define {N}_N_{k} {v}  /* {doc} */" for k, v, doc in sizes]
    defines += [f"#define {N}_TS {step.Ts!r}  /* the sample period, s */"]
    defines += [f"#define {N}_{v} {k}" for k, v in STATUS.items()]
    yr_arg = f"const {real_t} yr[], " if step.references else ""
    and_yr, comma_yr = (" and yr", ", yr") if step.references else ("", "")
    yr_doc = ([" * yr   the reference and its derivatives at t, "
               f"{N}_N_YR entries:", *_signal_table(step.references, "yr")]
              if step.references else [])
    members = [f"    {real_t} {f.name}[{N}_{f.macro}];  /* {_comment(f.doc)} */"
               for f in fields]
    header = "\n".join([
        banner,
        f"#ifndef {N}_H",
        f"#define {N}_H",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        f"/* The controller's arithmetic (precision=\"{precision}\"); time is double. */",
        f"typedef {PRECISIONS[precision]} {real_t};",
        "",
        *defines,
        "",
        "/*",
        " * The arrays a step reads and writes, and which signal each index is:",
        " *",
        f" * x    the measured signals at t, {N}_N_X entries:",
        *_signal_table(step.inputs, "x"),
        *yr_doc,
        f" * u    the commands, {N}_N_U entries:",
        *_signal_table(step.commands, "u"),
        *(f" * {base:<4} the estimates, {N}_N_{base.upper()} entries:\n"
          + "\n".join(_signal_table(qs, base)) for base, qs in groups.items()),
        *([f" * z    the error coordinates, {N}_N_Z entries:",
           *_signal_table(step.errors, "z")] if step.errors else []),
        " */",
        "",
        "/* The controller's state: owned by the caller, one per controller. */",
        "typedef struct {",
        *members,
        f"}} {name}_state;",
        "",
        f"/* Set the estimates to their initial values ({_initial_doc(step)}),",
        " * the held command and the error coordinates to zero. */",
        f"void {name}_init({name}_state *s);",
        "",
        "/*",
        *([f" * One sampling instant t (s): the command u at t from the measured x{and_yr}",
           " * and the current estimates, then the estimates one period Ts later",
           " * (forward Euler of the update laws (12)-(13)). Call it every"]
          if step.estimates else
          [f" * One sampling instant t (s): the command u at t from the measured x{and_yr}",
           " * (the controller does not adapt: it has no estimates). Call it every"]),
        f" * {N}_TS seconds with t = k * {N}_TS.",
        f" * Returns {N}_OK, or, when an input (t, x{comma_yr}) or a result (a",
        f" * command, an estimate) is not finite, {N}_INPUT_NOT_FINITE or",
        f" * {N}_RESULT_NOT_FINITE: u is then the last finite command and the",
        " * state is unchanged.",
        " */",
        f"int {name}_step({name}_state *s, double t, const {real_t} x[], {yr_arg}"
        f"{real_t} u[]);",
        "",
        (f"/* The estimates: a_hat[{N}_N_A_HAT] and k_hat[{N}_N_K_HAT]. */"
         if step.estimates else
         "/* The estimates: none (the controller does not adapt); writes nothing. */"),
        f"void {name}_estimates(const {name}_state *s, {real_t} a_hat[], {real_t} k_hat[]);",
        "",
        f"/* The error coordinates z[{N}_N_Z] (5) of the last step; z[0] is the",
        " * tracking error y - y_r. */",
        f"void {name}_errors(const {name}_state *s, {real_t} z[]);",
        "",
        "#ifdef __cplusplus",
        "}",
        "#endif",
        "",
        f"#endif /* {N}_H */",
        ""])
    source = "\n".join([
        banner,
        "#include <math.h>",
        "",
        f'#include "{name}.h"',
        "",
        *_init(step, name, printer, fields, groups),
        "",
        *_step_function(step, name, precision, printer, dprinter, groups, compensated,
                        yr_arg),
        "",
        *_copy_out(step, name, groups),
        ""])
    return header, source


def _initial_doc(step):
    if not step.estimates:
        return "none: the controller does not adapt"
    return ", ".join(f"{q.name} = {v:g}" for q, v in zip(step.estimates, step.initial))


def _banner(step, name, precision, version, compensated):
    lines = [
        f"{name} -- the digital controller of the loop {step.loop!r}, exported by",
        f"hysteresis_ftc {version} (hysteresis_ftc.codegen.export_c).",
        "",
        f"Controller:     {step.controller}, (5)-(11), with the update laws (12)-(13)",
        f"Design key:     {step.key}",
    ]
    if step.gain is not None:
        lines.append(f"High gain (8):  g = {step.gain}")
    lines.append("Reference:      " + ("an input: yr[k] = d^k y_r / dt^k"
                                       if step.reference is None else
                                       f"y_r = {step.reference}, printed with its derivatives"))
    kept = ""
    if precision == "float":
        kept = " (time and the functions of time alone in double"
        kept += "; the estimates' sums compensated)" if compensated else ")"
    lines += [f"Period:         Ts = {step.Ts!r} s, forward Euler for (12)-(13)",
              f"Precision:      {precision}{kept}",
              "",
              "Equation numbers are the paper's; see the Theory page of the",
              "documentation. Generated code: export the loop again rather than",
              "edit it."]
    return "/*\n" + "\n".join(f" * {_comment(x)}".rstrip() for x in lines) + "\n */\n"


def _init(step, name, printer, fields, groups):
    body = []
    k = 0
    for base, qs in groups.items():
        for i, _ in enumerate(qs):
            body.append(f"    s->{base}[{i}] = {printer.literal(step.initial[k])};")
            k += 1
    for f in fields:
        if f.name in groups:
            continue
        body += [f"    s->{f.name}[{i}] = {printer.literal(0.0)};" for i in range(f.size)]
    return [f"void {name}_init({name}_state *s)", "{", *body, "}"]


def _time_only(step):
    """The targets of the program that depend on time alone (and numbers)."""
    only = set()
    for a in step.program:
        free = a.expr.free_symbols
        if free and free <= only | {step.time}:
            only.add(a.target)
    return only


def _step_function(step, name, precision, printer, dprinter, groups, compensated, yr_arg):
    real_t, N = f"{name}_real", name.upper()
    body = ["    /* constants */"]
    body += c_lines([(q.symbol, v, q.note) for q, v in step.constants], real_t, printer)
    body.append("    /* the measured signals */")
    body += c_lines([(q.symbol, sp.Symbol(f"x[{i}]"), q.name)
                     for i, q in enumerate(step.inputs)], real_t, printer)
    if step.references:
        body.append("    /* the reference and its derivatives */")
        body += c_lines([(q.symbol, sp.Symbol(f"yr[{i}]"), q.name)
                         for i, q in enumerate(step.references)], real_t, printer)
    if step.estimates:
        body.append("    /* the current estimates */")
        for base, qs in groups.items():
            body += c_lines([(q.symbol, sp.Symbol(f"s->{base}[{i}]"), q.note)
                             for i, q in enumerate(qs)], real_t, printer)
    timed = _time_only(step) if precision == "float" else set()
    used_later = set()
    for a in step.program:
        if a.target not in timed:
            used_later |= a.expr.free_symbols & timed
    outputs = {q.symbol for q in step.commands + step.errors}
    used_later |= outputs & timed
    section = None
    for a in step.program:
        if a.block != section:
            section = a.block
            body.append(f"    /* {_section_title(step, a.block)} */")
        if a.target in timed:
            dname = sp.Symbol(f"{a.target}_d")
            dexpr = a.expr.xreplace({s: sp.Symbol(f"{s}_d") for s in a.expr.free_symbols
                                     if s in timed})
            body += c_lines([(dname, dexpr, a.note or "a function of time: in double")],
                            "double", dprinter)
            if a.target in used_later:
                body.append(f"    const {real_t} {a.target} = ({real_t}){dname};")
        else:
            body += c_lines([(a.target, a.expr, a.note)], real_t, printer)
    if step.estimates:
        body.append("    /* the estimates one period later: forward Euler"
                    + (", compensated summation */" if compensated else " */"))
        k = 0
        for base, qs in groups.items():
            for i, q in enumerate(qs):
                rate, Ts = step.rates[k], step.Ts_symbol
                if compensated:
                    inc = sp.Symbol(f"{q.symbol}_inc")
                    body += c_lines([(inc, Ts * rate - sp.Symbol(f"s->{base}_c[{i}]"), ""),
                                     (f"{q.symbol}_next", q.symbol + inc, q.note)],
                                    real_t, printer)
                else:
                    body += c_lines([(f"{q.symbol}_next", step.next_estimates[k], q.note)],
                                    real_t, printer)
                k += 1
    ins = (["isfinite(t)"] + [f"isfinite({q.symbol})" for q in step.inputs]
           + [f"isfinite({q.symbol})" for q in step.references])
    outs = ([f"isfinite({q.symbol})" for q in step.commands]
            + [f"isfinite({q.symbol}_next)" for q in step.estimates])
    body += ["    /* a step whose inputs or results are not finite changes nothing */",
             f"    const int finite_inputs = {' && '.join(ins)};",
             f"    const int finite_results = {' && '.join(outs) if outs else '1'};",
             "    if (!(finite_inputs && finite_results)) {",
             *[f"        u[{j}] = s->u[{j}];" for j in range(len(step.commands))],
             f"        return finite_inputs ? {N}_RESULT_NOT_FINITE : {N}_INPUT_NOT_FINITE;",
             "    }"]
    for base, qs in groups.items():
        for i, q in enumerate(qs):
            if compensated:
                body.append(f"    s->{base}_c[{i}] = ({q.symbol}_next - {q.symbol}) - "
                            f"{q.symbol}_inc;")
            body.append(f"    s->{base}[{i}] = {q.symbol}_next;")
    body += [f"    s->z[{i}] = {q.symbol};" for i, q in enumerate(step.errors)]
    for j, q in enumerate(step.commands):
        body += [f"    s->u[{j}] = {q.symbol};", f"    u[{j}] = {q.symbol};"]
    body.append(f"    return {N}_OK;")
    return [f"int {name}_step({name}_state *s, double t, const {real_t} x[], {yr_arg}"
            f"{real_t} u[])", "{", *body, "}"]


def _section_title(step, block):
    if block == "reference":
        return "the reference y_r = " + str(step.reference) + " and its derivatives"
    if block == "controller":
        return f"the controller ({step.controller}): (5)-(11)"
    if block == "adaptation":
        return "the update laws (12)-(13)"
    return f"block {block}"


def _copy_out(step, name, groups):
    real_t = f"{name}_real"
    est = []
    for base in ("a_hat", "k_hat"):
        qs = groups.get(base, [])
        est += [f"    {base}[{i}] = s->{base}[{i}];" for i in range(len(qs))]
        if not qs:
            est.append(f"    (void){base};")
    if not step.estimates:
        est.append("    (void)s;")
    errs = [f"    z[{i}] = s->z[{i}];" for i in range(len(step.errors))]
    if not step.errors:
        errs = ["    (void)s;", "    (void)z;"]
    return [f"void {name}_estimates(const {name}_state *s, {real_t} a_hat[], "
            f"{real_t} k_hat[])", "{", *est, "}", "",
            f"void {name}_errors(const {name}_state *s, {real_t} z[])", "{", *errs, "}"]


_C_FRAGMENTS: dict[tuple, tuple] = {}


def _c_fragment(key, stage_io, n_states, n_inputs, n_params, derivative_outputs, build,
                memory_build=None):
    """The groups of :func:`~hysteresis_ftc.codegen._fragments.block_lines`
    printed in double-precision C, in canonical names (once per structure)."""
    cache_key = (key, stage_io, n_states, n_inputs, n_params, derivative_outputs)
    hit = _C_FRAGMENTS.get(cache_key)
    if hit is None:
        printer = CPrinter("double")
        groups = block_lines(key, stage_io, n_states, n_inputs, n_params,
                             derivative_outputs, build, memory_build)
        hit = _C_FRAGMENTS[cache_key] = tuple(
            tuple((target, printer.expression(e)) for target, e in group)
            for group in groups)
    return hit


def loop_source_c(plan: CompiledLoop, *, prefix: str = "loop", static: bool = False,
                  combined: bool = False) -> tuple[str, np.ndarray]:
    """The whole loop of ``plan`` as C99 functions, in double precision.

    The same pass as the module that numba compiles
    (:func:`~hysteresis_ftc.codegen.generate_source`: the blocks' stages in
    the loop's order, the canonical names renamed alike), printed by
    :class:`CPrinter`:

    ``void <prefix>_rhs(double t, const double x[], const double p[], double dx[])``
        the state derivative;
    ``void <prefix>_outputs(double t, const double x[], const double p[], double y[])``
        the loop's outputs;

    or, with ``combined``, both in one pass:

    ``void <prefix>_eval(double t, const double x[], const double p[], double dx[], double y[])``
        the state derivative and the loop's outputs (what a Model Exchange
        FMU evaluates, :func:`hysteresis_ftc.fmi.export_fmu`).

    Parameters
    ----------
    plan : CompiledLoop
        Every block with a :class:`~hysteresis_ftc.declare.Symbolic` form.
    prefix : str
    static : bool, default=False
        Declare the functions ``static`` (internal to the file that
        includes the source).
    combined : bool, default=False
        Print ``<prefix>_eval`` instead of ``<prefix>_rhs`` and
        ``<prefix>_outputs``.

    Returns
    -------
    source : str
    params : numpy.ndarray
        The parameter vector ``p``.

    Examples
    --------
    >>> from hysteresis_ftc.codegen import CompiledLoop, loop_source_c
    >>> from hysteresis_ftc.systems import paper
    >>> source, params = loop_source_c(CompiledLoop(paper.closed_loop_case(1), "python"))
    >>> [line for line in source.splitlines() if line.startswith("void")]
    ['void loop_rhs(double t, const double x[], const double p[], double dx[])',
     'void loop_outputs(double t, const double x[], const double p[], double y[])']
    """
    loop = loop_lines(plan, _c_fragment)
    storage = "static " if static else ""

    def function(name, results, arrays):
        body = [f"    /* {_comment(src)} */" if t is None else f"    const double {t} = {src};"
                for t, src in live(loop.lines, [r for rs in results for r in rs])]
        out = [f"    {array}[{i}] = {r};" for array, rs in zip(arrays, results)
               for i, r in enumerate(rs)]
        args = ", ".join(f"double {array}[]" for array in arrays)
        return [f"{storage}void {prefix}_{name}(double t, const double x[], const double p[], "
                f"{args})", "{", "    (void)t;", "    (void)x;", "    (void)p;",
                *body, *out, "}", ""]

    functions = (function("eval", (loop.derivs, loop.rows), ("dx", "y")) if combined else
                 [*function("rhs", (loop.derivs,), ("dx",)),
                  *function("outputs", (loop.rows,), ("y",))])
    source = "\n".join(["/* The closed loop, generated by hysteresis_ftc.codegen. */",
                         "#include <math.h>", "", *functions])
    return source, loop.params
