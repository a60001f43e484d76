"""Linear structure of expressions, found in one walk over each expression tree.

:func:`linear_form` writes an expression as ``sum(c_v * v) + offset`` over a set of variables,
with coefficients free of the variables, or says that it is not of that form. The cost is
proportional to the size of the expression (its number of terms and factors): no symbolic
differentiation, no index rebuilt per expression, no simplification except of a non-zero
offset. :func:`split_linear` does the same but sets aside, instead of refusing, the terms that
are not linear (the nonlinear remainder of a model, kept symbolic).

Examples
--------
>>> import sympy as sp
>>> from lgraph.equations.linear import linear_form
>>> x, y, R, C = sp.symbols("x y R C")
>>> coeffs, offset = linear_form((x - y) / (R * C), {x, y})
>>> coeffs[x], coeffs[y], offset
(1/(C*R), -1/(C*R), 0)
"""

from __future__ import annotations

from collections.abc import Collection

import sympy as sp

from lgraph.equations import sympy_fast

__all__ = ["Nonlinear", "linear_form", "split_linear"]


class Nonlinear(ValueError):
    """The expression is not linear in the variables (or uses a forbidden symbol)."""


# One function on purpose (McCabe 26): the recursive walk of every expression of a linear
# split, where each call and each dispatch costs (10,000-state models, docs/numerics.md);
# atoms are handled inline, without a call, because that halved the cost. Splitting the
# cases into functions adds a call per node.
def _walk(e: sp.Expr, variables: Collection, forbidden: Collection):
    """``(coeffs, offset)``: ``coeffs`` maps a variable to a list of terms, ``offset`` is a list
    of terms; a subexpression free of the variables is returned whole as one offset term.

    Arguments that are atoms (a variable, a symbol, a number) are handled in place, without a
    recursive call: most arguments are, and the calls were half the cost."""
    if e in variables:
        return {e: [sp.S.One]}, []
    if not e.args:
        if e in forbidden:
            raise Nonlinear(f"uses {e}")
        return None, [e]
    if isinstance(e, sp.Derivative):
        raise Nonlinear(f"contains the derivative {e}")
    if isinstance(e, sp.Add):
        coeffs: dict = {}
        offset: list = []
        for a in e.args:
            if a in variables:
                coeffs.setdefault(a, []).append(sp.S.One)
                continue
            if not a.args:
                if a in forbidden:
                    raise Nonlinear(f"uses {a}")
                offset.append(a)
                continue
            c, o = _walk(a, variables, forbidden)
            if c:
                for v, terms in c.items():
                    coeffs.setdefault(v, []).extend(terms)
            offset.extend(o)
        return (coeffs, offset) if coeffs else (None, [e])
    if isinstance(e, sp.Mul):
        linear = None
        consts = []
        for a in e.args:
            if a in variables:
                c, o = {a: [sp.S.One]}, []
            elif not a.args:
                if a in forbidden:
                    raise Nonlinear(f"uses {a}")
                consts.append(a)
                continue
            else:
                c, o = _walk(a, variables, forbidden)
            if c:
                if linear is not None:
                    raise Nonlinear(f"{e} is a product of variables")
                linear = (c, o)
            else:
                consts.extend(o)
        if linear is None:
            return None, [e]
        scale = _product(consts)
        c, o = linear
        if scale is sp.S.One or (scale.is_Number and scale == 1):  # scale == 1, faster
            return c, o
        return ({v: [_times(scale, _sum(terms))] for v, terms in c.items()},
                [_times(scale, _sum(o))] if o else [])
    # a power, a function, a piecewise ...: linear only if no argument uses a variable
    for a in e.args:
        if a in variables:
            raise Nonlinear(f"{e} is not linear in {a}")
        if not a.args:
            if a in forbidden:
                raise Nonlinear(f"uses {a}")
            continue
        c, _ = _walk(a, variables, forbidden)
        if c:
            raise Nonlinear(f"{e} is not linear in {', '.join(map(str, c))}")
    return None, [e]


def linear_form(expr: sp.Expr, variables: Collection[sp.Symbol], *,
                forbidden: Collection[sp.Symbol] = ()) -> tuple[dict[sp.Symbol, sp.Expr], sp.Expr]:
    """``expr`` as ``sum(coeffs[v] * v) + offset``.

    Parameters
    ----------
    expr : sympy.Expr
    variables : collection of sympy.Symbol
        A set (or anything with fast membership).
    forbidden : collection of sympy.Symbol
        Symbols that may not appear at all (time, algebraic unknowns): their appearance raises
        :class:`Nonlinear`.

    Returns
    -------
    coeffs : dict
        Variable -> its coefficient (free of the variables), only the variables that appear;
        a coefficient may be zero when terms cancel.
    offset : sympy.Expr
        The part free of the variables.

    Raises
    ------
    Nonlinear
        If ``expr`` is not affine in ``variables`` (a product of two variables, a variable
        inside a function or a power, a derivative) or uses a forbidden symbol.

    Examples
    --------
    >>> import sympy as sp
    >>> x, u, k = sp.symbols("x u k")
    >>> linear_form(k * (u - x) + 2, {x, u})
    ({u: k, x: -k}, 2)
    """
    c, o = _walk(expr, variables, frozenset(forbidden))
    return ({v: _sum(terms) for v, terms in (c or {}).items()}, _sum(o))


# The helpers below give exactly what ``sp.Add(*terms)``, ``sp.Mul(*factors)`` and
# ``scale * e`` give (the same expression, not just an equal one), skipping sympy's constructor
# where its result is known: a sum of one term is the term, a product with a factor one is the
# other factor, minus a plain symbol (or a power of one) is the unevaluated ``Mul(-1, x)``
# that ``-x`` builds directly, and a product of rational numbers and powers of distinct
# symbols is their canonically ordered ``Mul`` (what ``Mul.flatten`` returns for them).
# sympy's ``Mul`` costs tens of microseconds; coefficients of a 10,000-state model need tens
# of thousands of such products.
def _sum(terms: list) -> sp.Expr:
    """``sp.Add(*terms)``."""
    if len(terms) == 1:
        return terms[0]
    return sp.Add(*terms) if terms else sp.S.Zero


def _negatable(e: sp.Expr) -> bool:
    """Whether ``-e`` (``Mul(-1, e)`` unevaluated) is what ``sp.Mul(-1, e)`` evaluates to: a
    commutative symbol, or one raised to an integer power."""
    if type(e) is sp.Pow:
        if not e.exp.is_Integer:
            return False
        e = e.base
    return type(e) is sp.Symbol and e.is_commutative is True


def _times(scale: sp.Expr, e: sp.Expr) -> sp.Expr:
    """``scale * e``."""
    if _special_float(scale) or _special_float(e):  # 1 * Float(0.0) is Integer 0 in sympy
        return scale * e
    if scale is sp.S.One:
        return e
    if e is sp.S.One:
        return scale
    if e is sp.S.NegativeOne and _negatable(scale):
        return -scale
    if scale is sp.S.NegativeOne and _negatable(e):
        return -e
    a = _monomial(scale)
    b = _monomial(e) if a is not None else None
    if b is None or not a[1].keys().isdisjoint(b[1]):
        return scale * e
    # what Mul.flatten makes of such factors: the product of the numbers first, then the
    # powers in its canonical order (none combines: their bases are distinct)
    coeff, factors = a[0] * b[0], [*a[1].values(), *b[1].values()]
    if not factors:
        return coeff
    return sympy_fast.mul_sorted(factors, coeff)


def _special_float(e: sp.Expr) -> bool:
    """A ``Float`` zero, infinity or nan (mantissa 0): sympy's ``*`` rewrites it."""
    return type(e) is sp.Float and e._mpf_[1] == 0


def _monomial(e: sp.Expr) -> tuple[sp.Rational, dict[sp.Symbol, sp.Expr]] | None:
    """``(number, {base: factor})`` of a product of a non-zero rational number and powers of
    distinct symbols (see :func:`_negatable`), else ``None``."""
    number, factors = sp.S.One, {}
    for f in (e.args if type(e) is sp.Mul else (e,)):
        if f.is_Rational:
            if f is sp.S.Zero:
                return None
            number = number * f
        elif _negatable(f):
            base = f.base if type(f) is sp.Pow else f
            if base in factors:
                return None
            factors[base] = f
        else:
            return None
    return number, factors


def _product(factors: list) -> sp.Expr:
    """``sp.Mul(*factors)``."""
    if len(factors) == 1:
        return factors[0]
    if len(factors) == 2:
        return _times(*factors)
    return sp.Mul(*factors)


def split_linear(expr: sp.Expr, variables: Collection[sp.Symbol], *,
                 constant: Collection[sp.Symbol]) -> tuple[dict[sp.Symbol, sp.Expr], sp.Expr]:
    """Split ``expr`` into ``sum(coeffs[v] * v) + remainder``, the remainder holding every term
    that is not linear in ``variables`` with coefficients made of ``constant`` symbols only.

    A product of constants and a sum is split term by term, so ``(k*x + sqrt(y))/C`` gives
    ``{x: k/C}`` and remainder ``sqrt(y)/C``.

    Parameters
    ----------
    expr : sympy.Expr
    variables : collection of sympy.Symbol
        The variables of the linear part (states, inputs).
    constant : collection of sympy.Symbol
        Symbols a coefficient may use (parameters); any other symbol (time, algebraic
        unknowns) makes its term part of the remainder.

    Returns
    -------
    coeffs : dict
        Variable -> coefficient (the variables that appear in linear terms).
    remainder : sympy.Expr
        ``expr - sum(coeffs[v] * v)``, the linear offset included.

    Examples
    --------
    >>> import sympy as sp
    >>> x, y, k, C = sp.symbols("x y k C")
    >>> split_linear((k * x + sp.sqrt(y)) / C, {x, y}, constant={k, C})
    ({x: k/C}, sqrt(y)/C)
    """
    coeffs: dict = {}
    rest: list = []

    def is_constant(e):
        return e.free_symbols <= constant

    def go(e, scale):
        if isinstance(e, sp.Add):
            for a in e.args:
                go(a, scale)
            return
        if isinstance(e, sp.Mul):
            sums = [a for a in e.args if isinstance(a, sp.Add) and not is_constant(a)]
            if len(sums) == 1:
                others = [a for a in e.args if a is not sums[0]]
                if all(is_constant(a) for a in others):
                    go(sums[0], _times(scale, sp.Mul(*others)))
                    return
        fs = e.free_symbols
        if fs <= constant:
            rest.append(_times(scale, e))
            return
        if all(s in constant or s in variables for s in fs):  # no union of big sets
            try:
                c, o = _walk(e, variables, ())
            except Nonlinear:
                pass
            else:
                for v, terms in (c or {}).items():
                    coeffs.setdefault(v, []).append(_times(scale, sp.Add(*terms)))
                rest.extend(_times(scale, t) for t in o)
                return
        rest.append(_times(scale, e))

    constant = frozenset(constant)
    variables = frozenset(variables)
    go(expr, sp.S.One)
    return {v: sp.Add(*terms) for v, terms in coeffs.items()}, sp.Add(*rest)
