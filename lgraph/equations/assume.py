"""Expressions under stated inequalities: ``sign``, ``Abs``, ``signed_sqrt``, ``Heaviside``,
``Min``/``Max`` and ``Piecewise`` conditions settled where the inequalities decide them.

A derived law is written for every sign of its arguments (an orifice flow is
``sign(P_1 - P_s)*sqrt(Abs(P_1 - P_s))``); a paper states the operating region it assumes
(``0 < P_1 < P_s``) and prints the branch that holds there (``-sqrt(P_s - P_1)``).
:func:`under` makes that step by code, and only where it is valid: the assumptions are affine
inequalities on known symbols; the sign of an argument is decided by exact linear programming
over the region they describe (:func:`sympy.solvers.simplex.lpmin` / ``lpmax``, rational
arithmetic, no floating-point tolerance), and an argument the region does not decide (one that
is not affine in the assumed symbols, or that changes sign inside the region) is left as it
is. The result equals the original at every point of the region (``tests/test_assume.py``
checks it at random points), not outside it.

The laws of :mod:`lgraph.expressions.functions` written with ``sign`` and ``Abs``
(``signed_sqrt(x) = sign(x) sqrt(|x|)``, ``signed_square``) are rewritten so when the sign of
their argument is decided.

Decisions:

- ``a < 0`` when the supremum of ``a`` over the closed region is negative, or is zero while
  every assumption is strict (the region is then open, and a non-constant affine function
  does not reach its supremum on an open set); ``a > 0`` alike; ``a = 0`` when ``a`` is zero
  over the whole region.
- ``a <= 0`` (for ``Abs``, ``Min``/``Max`` and non-strict conditions) when the supremum over
  the closed region is at most zero.

Examples
--------
>>> import sympy as sp
>>> P_1, P_s = sp.symbols("P_1 P_s")
>>> q = sp.sign(P_1 - P_s) * sp.sqrt(sp.Abs(P_1 - P_s))
>>> under(q, ["0 < P_1 < P_s"])
-sqrt(-P_1 + P_s)
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

import sympy as sp
from sympy.core.relational import Relational
from sympy.solvers.simplex import InfeasibleLPError, UnboundedLPError, lpmax, lpmin

from lgraph.errors import LGraphError
from lgraph.expressions.parser import ValueProblem, parse_value

__all__ = ["AssumptionError", "Region", "parse_assumptions", "under"]

_OPS = re.compile(r"(<=|>=|<|>|==|!=|=)")


class AssumptionError(LGraphError):
    """Assumptions that are not affine inequalities on known symbols, or that contradict
    each other."""


def _affine(e: sp.Expr, syms: Sequence[sp.Symbol]) -> bool:
    """``e`` is affine in ``syms`` with numeric coefficients (and no other symbol)."""
    if e.free_symbols - set(syms):
        return False
    try:
        poly = sp.Poly(e, *syms) if syms else None
    except sp.PolynomialError:
        return False
    return poly is None or poly.total_degree() <= 1


def _exact(e: sp.Expr) -> sp.Expr:
    """Floats as the exact rationals they are (the linear programs are solved exactly)."""
    return e.xreplace({f: sp.Rational(f) for f in e.atoms(sp.Float)})


def _split(text: str) -> list[str]:
    return [p.strip() for p in _OPS.split(text)]


def parse_assumptions(assumptions: Iterable[str | Relational], *,
                      symbols: Iterable[sp.Symbol | str] | None = None) -> list[Relational]:
    """Read inequalities (``"0 < P_1 < P_s"``, ``"i_sv > 0"`` or sympy relationals) into
    sympy relationals ``lhs op rhs`` with ``op`` one of ``<``, ``<=``, ``>``, ``>=``.

    Text goes through lgraph's one safe parser, side by side (a chain ``a < b < c`` is the two
    inequalities ``a < b`` and ``b < c``); nothing is evaluated.

    Parameters
    ----------
    assumptions : iterable of str or sympy relational
    symbols : iterable of symbols or names, optional
        The known symbols; an assumption on any other name is refused (a misspelt name would
        otherwise assume nothing). Default: any symbol.

    Returns
    -------
    list of sympy relationals

    Raises
    ------
    AssumptionError
        Naming every assumption that is an equality, not an inequality, not affine, or names
        an unknown symbol (all at once).

    Examples
    --------
    >>> parse_assumptions(["0 < P_1 < P_s"])
    [0 < P_1, P_1 < P_s]
    """
    known = None if symbols is None else {str(s) for s in symbols}
    out, problems = [], []
    for a in assumptions:
        rels, why = _read(a)
        if why:
            problems.append(f"assumption {str(a)!r}: {why}")
            continue
        for r in rels:
            names = sorted(s.name for s in r.free_symbols)
            unknown = [n for n in names if known is not None and n not in known]
            if unknown:
                problems.append(f"assumption {str(a)!r}: {', '.join(unknown)} "
                                f"{'is not a symbol' if len(unknown) == 1 else 'are not symbols'}"
                                " of these expressions; known symbols are "
                                f"{', '.join(sorted(known)) or 'none'}")
            elif not _affine(r.lhs - r.rhs, sorted(r.free_symbols, key=str)):
                problems.append(f"assumption {str(a)!r}: {r} is not affine in its symbols; "
                                "write linear inequalities such as 0 < P_1 < P_s")
            elif not r.free_symbols:
                problems.append(f"assumption {str(a)!r}: {r} names no symbol")
            else:
                out.append(r)
    if problems:
        raise AssumptionError(list(dict.fromkeys(problems)))
    return out


def _read(a: str | Relational) -> tuple[list[Relational], str]:
    if isinstance(a, Relational):
        if not isinstance(a, (sp.StrictLessThan, sp.LessThan, sp.StrictGreaterThan,
                              sp.GreaterThan)):
            return [], "an equality is not an inequality (use <, <=, > or >=)"
        return [a], ""
    if not isinstance(a, str):
        return [], f"expected an inequality as text or a sympy relational, got {type(a).__name__}"
    parts = _split(a)
    if len(parts) < 3:
        return [], "not an inequality: write e.g. 0 < P_1 < P_s"
    sides, ops = parts[0::2], parts[1::2]
    bad = [o for o in ops if o not in ("<", "<=", ">", ">=")]
    if bad:
        return [], f"{bad[0]!r} is not an inequality (use <, <=, > or >=)"
    try:
        exprs = [parse_value(s) for s in sides]
    except ValueProblem as exc:
        return [], str(exc)
    make = {"<": sp.StrictLessThan, "<=": sp.LessThan, ">": sp.StrictGreaterThan,
            ">=": sp.GreaterThan}
    return [make[o](exprs[k], exprs[k + 1], evaluate=False) for k, o in enumerate(ops)], ""


class Region:
    """The set of points where inequalities hold, and the sign of affine functions on it.

    Parameters
    ----------
    inequalities : sequence of sympy relationals
        From :func:`parse_assumptions`.

    Raises
    ------
    AssumptionError
        If no point satisfies them all.

    Examples
    --------
    >>> import sympy as sp
    >>> r = Region(parse_assumptions(["0 < x < y"]))
    >>> r.sign(sp.Symbol("x") - sp.Symbol("y")), r.sign(sp.Symbol("x") - 1)
    (-1, None)
    """

    def __init__(self, inequalities: Sequence[Relational]):
        self.inequalities = tuple(inequalities)
        self.symbols = tuple(sorted(set().union(*(r.free_symbols for r in self.inequalities)),
                                    key=lambda s: s.name))
        self._le: list[tuple[sp.Expr, bool]] = []  # (g, strict): g < 0 or g <= 0
        for r in self.inequalities:
            g = _exact(r.lhs - r.rhs) if r.rel_op in ("<", "<=") else _exact(r.rhs - r.lhs)
            self._le.append((sp.expand(g), r.rel_op in ("<", ">")))
        self.open = all(s for _, s in self._le)
        self._closed = [sp.Le(g, 0) for g, _ in self._le]
        self._check_feasible()
        self._cache: dict[sp.Expr, tuple] = {}

    def _check_feasible(self) -> None:
        t = sp.Dummy("t")
        cons = [sp.Le(g + (t if strict else 0), 0) for g, strict in self._le] + [sp.Le(t, 1)]
        try:
            best, _ = lpmax(t, cons)
        except (InfeasibleLPError, UnboundedLPError):
            best = None
        if best is None or best <= 0:  # strict ones need room: t > 0
            raise AssumptionError("the assumptions " + ", ".join(map(str, self.inequalities))
                                  + " contradict each other: no point satisfies them all")

    def bounds(self, a: sp.Expr) -> tuple[sp.Expr | None, sp.Expr | None] | None:
        """``(inf, sup)`` of ``a`` over the closed region (None for an unbounded side), or
        None when ``a`` is not affine in the region's symbols."""
        a = sp.expand(_exact(a))
        if a in self._cache:
            return self._cache[a]
        out = None
        if _affine(a, self.symbols):
            lo = hi = None
            try:
                lo = lpmin(a, self._closed)[0]
            except UnboundedLPError:
                pass
            try:
                hi = lpmax(a, self._closed)[0]
            except UnboundedLPError:
                pass
            out = (lo, hi)
        self._cache[a] = out
        return out

    def sign(self, a: sp.Expr) -> int | None:
        """``-1``, ``0`` or ``1`` where ``a`` has that sign at every point of the region,
        else None."""
        b = self.bounds(a)
        if b is None:
            return None
        lo, hi = b
        if lo == hi == 0:
            return 0
        if hi is not None and (hi < 0 or (hi == 0 and self.open)):
            return -1
        if lo is not None and (lo > 0 or (lo == 0 and self.open)):
            return 1
        return None

    def nonpositive(self, a: sp.Expr) -> bool:
        """``a <= 0`` at every point of the region."""
        b = self.bounds(a)
        return b is not None and b[1] is not None and b[1] <= 0


def _truth(rel: Relational, region: Region) -> bool | None:
    if rel.rel_op in ("==", "!="):
        s = region.sign(rel.lhs - rel.rhs)
        if s is None:
            return None
        return (s == 0) == (rel.rel_op == "==")
    g = rel.lhs - rel.rhs if rel.rel_op in ("<", "<=") else rel.rhs - rel.lhs
    if rel.rel_op in ("<", ">"):
        s = region.sign(g)
        return None if s is None else s < 0
    if region.nonpositive(g):
        return True
    s = region.sign(g)
    return False if s == 1 else None


def _pick(e: sp.Expr, region: Region) -> sp.Expr | None:
    """The argument of ``Min``/``Max`` ``e`` that is the extreme one everywhere, or None."""
    lower = isinstance(e, sp.Min)
    for a in e.args:
        if all(region.nonpositive(a - b if lower else b - a) for b in e.args if b is not a):
            return a
    return None


def _step(expr: sp.Expr, region: Region) -> sp.Expr:
    def settle(node):
        if isinstance(node, sp.sign):
            s = region.sign(node.args[0])
            return node if s is None else sp.Integer(s)
        if isinstance(node, sp.Abs):
            a = node.args[0]
            if region.nonpositive(-a):
                return a
            return -a if region.nonpositive(a) else node
        if isinstance(node, sp.Heaviside):
            s = region.sign(node.args[0])
            return node if s in (None, 0) else sp.Integer(1 if s > 0 else 0)
        if isinstance(node, (sp.Min, sp.Max)):
            a = _pick(node, region)
            return node if a is None else a
        if isinstance(node, Relational):
            v = _truth(node, region)
            return node if v is None else sp.true if v else sp.false
        if _signed(node) and all(region.sign(a) is not None for a in node.args):
            return node.rewrite(sp.Abs)  # signed_sqrt(x) -> sign(x)*sqrt(Abs(x)), settled next
        return node

    kinds = (sp.sign, sp.Abs, sp.Heaviside, sp.Min, sp.Max, Relational)
    return expr.replace(lambda n: isinstance(n, kinds) or _signed(n), settle)


def _signed(node) -> bool:
    """A function of lgraph's laws written with ``sign``/``Abs`` (``signed_sqrt``,
    ``signed_square``: :mod:`lgraph.expressions.functions`)."""
    return (isinstance(node, sp.Function) and not isinstance(node, (sp.sign, sp.Abs))
            and hasattr(type(node), "_eval_rewrite_as_Abs"))


def under(expr: sp.Expr, assumptions: Iterable[str | Relational] | Region, *,
          symbols: Iterable[sp.Symbol | str] | None = None) -> sp.Expr:
    """``expr`` with every ``sign``, ``Abs``, ``Heaviside``, ``Min``/``Max`` and ``Piecewise``
    condition that the assumptions decide replaced by its value there.

    Parameters
    ----------
    expr : sympy.Expr
    assumptions : iterable of str or sympy relational, or Region
        Affine inequalities (``"0 < P_1 < P_s"``, ``"i_sv > 0"``); see the module.
    symbols : iterable of symbols or names, optional
        The known symbols; an assumption on another name is refused. By default every
        assumption must name at least one symbol of ``expr`` (``0 < P_1 < P_s`` for an
        expression in ``P_1``), the others it names bound those.

    Returns
    -------
    sympy.Expr
        Equal to ``expr`` wherever the assumptions hold.

    Raises
    ------
    AssumptionError
        Assumptions that are not affine inequalities on known symbols, or that contradict
        each other.

    Examples
    --------
    >>> import sympy as sp
    >>> P_1, P_2, P_s = sp.symbols("P_1 P_2 P_s")
    >>> under(sp.sign(P_2) * sp.sqrt(sp.Abs(P_2)) - sp.Max(P_1, P_s),
    ...       ["0 < P_1 < P_s", "0 < P_2 < P_s"])
    sqrt(P_2) - P_s
    """
    if isinstance(assumptions, Region):
        region = assumptions
    elif symbols is not None:
        region = Region(parse_assumptions(assumptions, symbols=symbols))
    else:
        assumptions = list(assumptions)
        off = [str(a) for a in assumptions
               if not {s.name for r in _read(a)[0] for s in r.free_symbols}
               & {s.name for s in expr.free_symbols}]
        if off and all(_read(a)[0] for a in assumptions):
            raise AssumptionError([f"assumption {a!r} names no symbol of the expression "
                                   f"({', '.join(sorted(map(str, expr.free_symbols)))}); "
                                   "pass symbols= to allow other names" for a in off])
        region = Region(parse_assumptions(assumptions))
    out = expr
    for _ in range(8):  # settling an inner Abs can decide an outer sign
        new = _step(out, region)
        if new == out:
            break
        out = new
    return out
