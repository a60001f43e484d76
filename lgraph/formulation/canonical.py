"""Sympy operations a formulation makes by the thousand, done fast and to the same trees.

``sympy.Add(*terms)`` and ``sympy.Mul(*factors)`` run ``flatten``: it collects like terms and
powers, distributes numbers over sums, and asks the assumption system about every new
number (``coeff.is_zero`` on each ``Float`` it makes: a fresh fact base per number). For the
plain sums and products a formulation builds thousands of (signed sums of variables, a law
divided by its element value, a number times a product of symbols) the result is known in
advance: the numbers multiplied (or added) in the order ``flatten`` would, the other
arguments sorted canonically. :func:`add` and :func:`mul` build that result directly when the
arguments are of such a plain form, and call sympy otherwise; either way the expression is
the one sympy builds (the same tree, not merely an equal value: the tests compare the two on
random arguments of every accepted form). :func:`replace` is ``expr.xreplace(rule)`` with a
memo shared between calls and these constructors; :func:`insert_numbers` puts the element
values' numbers in place of their placeholders; :func:`free_symbols` and :func:`non_finite`
walk many expressions that share subexpressions, each shared part once.

Sympy's global switches are honoured: inside ``sympy.evaluate(False)`` (or with
``distribute(False)``) every call goes to sympy itself.

Examples
--------
>>> import sympy as sp
>>> from lgraph import canonical
>>> x, y = sp.symbols("x y")
>>> canonical.add([x, -y, sp.Float(2.0) * x * y]) == sp.Add(x, -y, sp.Float(2.0) * x * y)
True
>>> canonical.mul([x + y, sp.Pow(y, -1)]) == (x + y) / y
True
"""

from __future__ import annotations

import sympy as sp
from sympy.core.parameters import global_parameters

from lgraph.equations import sympy_fast

__all__ = ["add", "free_symbols", "insert_numbers", "inverse", "mul", "non_finite", "replace"]

_SYMBOLS = (sp.Symbol, sp.Dummy)
_ONE, _ZERO, _MINUS_ONE = sp.S.One, sp.S.Zero, sp.S.NegativeOne
_Add, _Mul, _Pow, _Float = sp.Add, sp.Mul, sp.Pow, sp.Float


def _plain_number(c) -> bool:
    """A number ``flatten`` treats as an ordinary coefficient: a finite nonzero ``Float``
    (mantissa not zero: not 0, inf or nan) or a nonzero ``Rational``."""
    if type(c) is _Float:
        return c._mpf_[1] != 0
    return isinstance(c, sp.Rational) and c.p != 0


# One function on purpose (McCabe 22): it runs for every sum the formulation builds, and its
# branches are the checks that decide whether sympy's own Add may be skipped; a call per
# check costs more than the check (the formulation's 10,000-state timings).
def add(terms) -> sp.Expr:
    """``sympy.Add(*terms)``, built directly where the terms are plain.

    Plain: numbers (finite), symbols, function applications, powers of a non-number base, and
    products (a number times the rest), with no two terms alike (``2*x`` and ``3*x`` would
    combine), all commutative; a nested sum is opened as sympy opens it.
    """
    if not (sympy_fast.TREES and global_parameters.evaluate and global_parameters.distribute):
        return _Add(*terms)
    seq = [a for a in terms if a is not _ZERO]
    n = len(seq)
    if n < 2:
        return seq[0] if n else _ZERO
    if n == 2:  # sympy's two-argument shortcut: a rational and a product stay as they are
        a, b = seq
        if b.is_Rational:
            a, b = b, a
        if a.is_Rational:
            if b.is_Mul and b.is_commutative:
                return sympy_fast.add_sorted([b], a)
            return _Add(*terms)
    coeff = _ZERO
    out: list = []
    seen: set = set()
    i = 0
    while i < len(seq):  # like flatten: a nested sum's terms go to the end of the queue
        o = seq[i]
        i += 1
        t = type(o)
        if t is _Add:
            seq.extend(o.args)
            continue
        if o.is_Number:
            if not _plain_number(o):
                return _Add(*terms)
            coeff = coeff + o
            continue
        if t is _Mul:
            c, s = o.as_coeff_Mul()
            if c is _ONE:
                term = s
            elif not _plain_number(c):
                return _Add(*terms)
            elif s.is_Mul:
                term = sympy_fast.mul_raw(s, (c, *s.args))
            elif s.is_Add:
                term = _Mul(c, s, evaluate=False)
            elif (type(s) in _SYMBOLS or (type(s) is _Pow and type(s.base) in _SYMBOLS)) \
                    and len(o.args) == 2:
                term = o
            else:
                return _Add(*terms)
        elif t in _SYMBOLS or isinstance(o, sp.Function):
            s = term = o
        elif t is _Pow and not o.base.is_Number:
            s = term = o
        else:
            return _Add(*terms)
        if s in seen or s.is_commutative is not True:
            return _Add(*terms)
        seen.add(s)
        out.append(term)
    if not out or (coeff is not _ZERO and not _plain_number(coeff)):
        return _Add(*terms)
    return sympy_fast.add_sorted(out, coeff)


def mul(factors) -> sp.Expr:
    """``sympy.Mul(*factors)``, built directly where the factors are plain.

    Plain: numbers (finite, nonzero), symbols, rational powers of symbols and sums, with no
    base repeated (``x*x`` would combine) and no sum next to a number (``2*(x + y)`` would be
    distributed); nested products are opened as sympy opens them, the numbers multiplied in
    the order sympy multiplies them.
    """
    if not (sympy_fast.TREES and global_parameters.evaluate and global_parameters.distribute):
        return _Mul(*factors)
    seq = [a for a in factors if a is not _ONE]
    n = len(seq)
    if n < 2:
        return seq[0] if n else _ONE
    coeff = _ONE
    numbers = sums = False
    out: list = []
    bases: set = set()
    i = 0
    while i < len(seq):  # like flatten: a nested product's factors go to the end
        o = seq[i]
        i += 1
        t = type(o)
        if t is _Mul:
            if o.is_commutative is not True:
                return _Mul(*factors)
            seq.extend(o.args)
            continue
        if o.is_Number:
            if not _plain_number(o):
                return _Mul(*factors)
            numbers = True
            coeff = coeff * o
            continue
        if t in _SYMBOLS:
            base = o
        elif t is _Add:
            base = o
            sums = True
        elif t is _Pow and type(o.base) in _SYMBOLS and o.exp.is_Rational:
            base = o.base
        else:
            return _Mul(*factors)
        if base in bases or o.is_commutative is not True:
            return _Mul(*factors)
        bases.add(base)
        out.append(o)
    if (numbers and sums) or not _plain_number(coeff):
        return _Mul(*factors)
    return sympy_fast.mul_sorted(out, coeff)


def inverse(x: sp.Expr) -> sp.Expr:
    """``sympy.Pow(x, -1)``; a finite nonzero ``Float`` is inverted without the assumption
    queries ``Pow`` makes (the same number: ``Float._eval_power``, sign handled as ``Pow``
    handles it)."""
    if type(x) is _Float and x._mpf_[1] != 0 and global_parameters.evaluate:
        if x._mpf_[0]:  # negative: Pow returns -Pow(-x, -1)
            return -((-x)._eval_power(_MINUS_ONE))
        return x._eval_power(_MINUS_ONE)
    return _Pow(x, _MINUS_ONE)


def rebuild(func, args) -> sp.Expr:
    """``func(*args)`` (sympy's evaluation), by :func:`add` and :func:`mul` for sums and
    products."""
    if func is _Add:
        return add(args)
    if func is _Mul:
        return mul(args)
    return func(*args)


#: In a memo: the subexpression does not change (the caller keeps its own instance of it).
_SAME = object()


def replace(expr: sp.Expr, rule, memo: dict) -> sp.Expr:
    """``expr.xreplace(rule)`` with ``memo`` kept between calls that use the same ``rule``.

    As ``xreplace``: a subexpression is rebuilt only where a key of ``rule`` occurs in it, and
    returned as it is otherwise. Sums and products are rebuilt by :func:`add` and
    :func:`mul`, any other compound by its own class (``xreplace`` itself below a function)."""
    out = _replace(expr, rule, memo)
    return expr if out is _SAME else out


def _replace(expr, rule, memo):
    out = memo.get(expr)
    if out is not None:
        return out
    if expr in rule:
        out = rule[expr]
    elif not expr.args:
        out = _SAME
    else:
        func = expr.func
        if func is not _Add and func is not _Mul and func is not _Pow:
            new = expr.xreplace(rule)
            out = _SAME if new is expr else new
        else:
            old = expr.args
            args = [_replace(a, rule, memo) for a in old]
            if all(a is _SAME for a in args):
                out = _SAME
            else:
                out = rebuild(func, [o if a is _SAME else a
                                     for a, o in zip(args, old, strict=True)])
    memo[expr] = out
    return out


def insert_numbers(expr: sp.Expr, numbers: dict, memo: dict) -> sp.Expr:
    """Replace placeholders (``numbers``: placeholder -> number) by their numbers, evaluating
    everything except a number times a sum (``(Q_1 - Q_2)/2.0e-13`` stays as written:
    distributing it is slow and less readable).

    One walk over the expression (no free-symbol queries), ``memo`` shared between calls; a
    subexpression without placeholders is returned as it is, never rebuilt."""
    out = _insert(expr, numbers, memo)
    return expr if out is _SAME else out


def _insert(expr, numbers, memo):
    out = memo.get(expr)
    if out is not None:
        return out
    if not expr.args:
        out = numbers.get(expr, _SAME)
    else:
        new = [_insert(a, numbers, memo) for a in expr.args]
        if all(a is _SAME for a in new):
            out = _SAME
        else:
            args = [o if a is _SAME else a for a, o in zip(new, expr.args, strict=True)]
            if isinstance(expr, _Mul) and any(isinstance(a, _Add) for a in args):
                num = [a for a in args if a.is_Number]
                rest = [a for a in args if not a.is_Number]
                coeff = mul(num) if num else _ONE
                rest_expr = _Mul(*rest, evaluate=False) if len(rest) > 1 else rest[0]
                out = rest_expr if coeff == 1 else _Mul(coeff, rest_expr, evaluate=False)
            elif expr.func is _Pow and args[1] is _MINUS_ONE:
                out = inverse(args[0])
            else:
                out = rebuild(expr.func, args)
    memo[expr] = out
    return out


_WALKED = (_Add, _Mul, _Pow)


def free_symbols(exprs, seen: set | None = None) -> set:
    """The union of the ``free_symbols`` of ``exprs``, a compound subexpression shared
    between them visited once (``seen``: the compounds already visited, for a later call)."""
    seen = set() if seen is None else seen
    out: set = set()
    stack = list(exprs)
    while stack:
        e = stack.pop()
        t = type(e)
        if t in _SYMBOLS:
            out.add(e)
        elif not e.args:
            if not e.is_Number:
                out |= e.free_symbols
        elif e not in seen:
            seen.add(e)
            if t in _WALKED:
                stack.extend(e.args)
            else:
                out |= e.free_symbols
    return out


_NON_FINITE = (sp.S.ComplexInfinity, sp.S.NaN, sp.S.Infinity, sp.S.NegativeInfinity)


def non_finite(expr: sp.Expr, seen: set) -> bool:
    """``expr.has(zoo, nan, oo, -oo)``; compound subexpressions in ``seen`` (known finite)
    are skipped, and the finite ones added to it."""
    stack = [expr]
    visited = []
    while stack:
        e = stack.pop()
        if not e.args:
            if any(e is n for n in _NON_FINITE):  # singletons
                return True
        elif e not in seen:
            visited.append(e)
            if type(e) in _WALKED:
                stack.extend(e.args)
            elif e.has(*_NON_FINITE):
                return True
    seen.update(visited)
    return False
