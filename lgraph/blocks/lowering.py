"""The closed loop's named block outputs, substituted or compiled once; compile errors blamed.

:func:`expand_definitions` substitutes every named intermediate (what ``StateEquations.expand``
does, with ``Min``/``Max`` rebuilt unevaluated so a controller inside a valve's saturation does
not take minutes). :func:`lower_definitions` turns each named block output ``pd.u = e`` into a
one-unknown algebraic block with the residual ``pd.u - e``: linear in its unknown, so Newton's
method solves it exactly in one step, and the compiler's implicit derivatives give the
Jacobian's chain rule through it. The output is computed once per evaluation and the plant's
expressions keep the symbol, instead of a copy of the controller in every use of the valve
current. Outputs that depend on the plant's algebraic unknowns are substituted (a residual
may need them inside its own Newton iteration), and so are outputs that only the results use
(they are evaluated on the output grid, where no derivative is taken).

:func:`blame` turns a :class:`~lgraph.numerics.CompileError` about generated code into one
that names the block and the expression its user wrote.
"""

from __future__ import annotations

from dataclasses import replace

import sympy as sp

from lgraph.blocks.assemble import substitute
from lgraph.equations.state_equations import AlgebraicBlock, StateEquations
from lgraph.numerics.errors import CompileError
from lgraph.numerics.printer import ScalarPrinter

__all__ = ["blame", "expand_definitions", "lower_definitions"]


def _full(eqs: StateEquations, which=None) -> dict[sp.Symbol, sp.Expr]:
    full: dict[sp.Symbol, sp.Expr] = {}
    memo: dict = {}
    for d in eqs.definitions:
        if which is None or d.symbol in which:
            full[d.symbol] = substitute(d.expr, full, memo)
    return full


def _apply(eqs: StateEquations, full: dict) -> StateEquations:
    """``eqs`` without its named intermediates, ``full`` substituted into every expression."""
    memo: dict = {}
    return replace(eqs, definitions=()).map(lambda e: substitute(e, full, memo))


def expand_definitions(eqs: StateEquations) -> StateEquations:
    """``eqs`` with every named intermediate substituted (``eqs.expand()``)."""
    if not eqs.definitions:
        return eqs
    return _apply(eqs, _full(eqs))


#: Functions that sympy re-evaluates by comparing or factoring their arguments (costly for a
#: large argument, every time an expression around them is rebuilt).
_COMPARED = (sp.Min, sp.Max, sp.Abs, sp.sign, sp.Heaviside, sp.Piecewise,
             sp.core.relational.Relational)


def _outlined(sym: sp.Symbol, expr: sp.Expr) -> list[tuple[sp.Symbol, sp.Expr]]:
    """``[(aux, e), ..., (sym, expr')]``: every non-trivial argument of a Min, Max, Abs,
    Piecewise, comparison... in ``expr`` named ``<sym>:<k>`` (computed once, before its use),
    so that rebuilding the expression never compares large arguments."""
    out: list[tuple[sp.Symbol, sp.Expr]] = []
    names: dict[sp.Expr, sp.Symbol] = {}

    def name(e):
        if e.is_Atom or sp.count_ops(e) <= 4:
            return e
        if e not in names:
            names[e] = sp.Symbol(f"{sym.name}:{len(names) + 1}")
            out.append((names[e], e))
        return names[e]

    def rec(e):
        if e.is_Atom or not isinstance(e, sp.Basic):
            return e
        args = [rec(a) for a in e.args]
        if isinstance(e, _COMPARED):
            if isinstance(e, sp.Piecewise):
                args = [sp.Tuple(name(a.args[0]), a.args[1]) for a in args]
            elif not isinstance(e, sp.logic.boolalg.BooleanAtom):
                args = [name(a) for a in args]
            return e.func(*args, evaluate=False)
        if all(a is b for a, b in zip(args, e.args, strict=True)):
            return e
        return e.func(*args)

    top = rec(expr)
    return [*out, (sym, top)]


def _no_ite(e):
    """``ITE(c, a, b)`` (what sympy makes of a comparison of a Piecewise, ``Piecewise(...) >
    0.5``) as ``(c & a) | (~c & b)``, which the code generator prints."""
    if not isinstance(e, sp.Basic) or not e.has(sp.ITE):
        return e
    return e.replace(sp.ITE, lambda c, a, b: sp.Or(sp.And(c, a), sp.And(sp.Not(c), b)))


def lower_definitions(eqs: StateEquations) -> StateEquations:
    """Named intermediates as leading one-unknown algebraic blocks (see the module notes)."""
    eqs = eqs.map(_no_ite)
    if not eqs.definitions:
        return eqs
    zs = set(eqs.algebraic_symbols)
    on_z: set[sp.Symbol] = set()
    for d in eqs.definitions:
        if d.expr.free_symbols & (zs | on_z):
            on_z.add(d.symbol)
    used: set[sp.Symbol] = set()  # needed by the right-hand side (not only by outputs)
    for e in [*eqs.rhs, *(r for b in eqs.algebraic for r in b.residuals)]:
        used |= e.free_symbols
    for d in reversed(eqs.definitions):
        if d.symbol in used:
            used |= d.expr.free_symbols
    inline = on_z | {d.symbol for d in eqs.definitions if d.symbol not in used}
    full = _full(eqs, inline)
    blocks = []
    for d in eqs.definitions:
        if d.symbol in inline:
            continue
        for sym, e in _outlined(d.symbol, d.expr):
            blocks.append(AlgebraicBlock((sym,), (sym - e,), (d.element,) if d.element else ()))
    lowered = _apply(eqs, full)
    return replace(lowered, algebraic=(*blocks, *lowered.algebraic))


def blame(closed_loop, exc: CompileError) -> CompileError:
    """``exc``, or a CompileError naming each block whose expression cannot be compiled."""
    problems = []
    for blk in closed_loop.diagram.blocks.values():
        exprs = [(f"output {p}[{i}]" if len(es) > 1 else f"output {p}", e)
                 for p, es in getattr(blk, "outputs", {}).items() for i, e in enumerate(es)]
        exprs += [(f"derivative of {s}", f) for s, f in zip(getattr(blk, "states", ()),
                                                           getattr(blk, "rhs", ()),
                                                           strict=False)]
        for what, e in exprs:
            names = {f: f"_s{i}" for i, f in enumerate(sorted(e.free_symbols, key=str))}
            try:
                ScalarPrinter(names).doprint(e)
            except Exception as err:
                problems.append(f"block {blk.name!r}, {what} = {e}: cannot generate numeric "
                                f"code ({err}); write it with functions lgraph can compile "
                                "(see docs/numerics.md)")
    if not problems:
        return exc
    return CompileError(problems)
