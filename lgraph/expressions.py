"""Reading element values and laws: numbers, strings or sympy expressions.

Strings are parsed with sympy in a closed namespace: the functions listed in
:data:`FUNCTIONS` (and those of :mod:`lgraph.functions`) and the constant ``pi`` are known;
every other name becomes a plain :class:`sympy.Symbol`. So ``I``, ``E``, ``N``, ``S`` or ``beta``
are symbols (a current, a modulus, a ratio), never sympy's imaginary unit, Euler's number or
functions. ``^`` means power. In an element's value or law, ``across`` and ``through`` stand for
the element's own variables.

Examples
--------
>>> parse_value("C_R*through*Abs(through)")
C_R*through*Abs(through)
>>> parse_value("N^2")
N**2
"""

from __future__ import annotations

import io
import keyword
import math
import numbers
import tokenize

import sympy as sp
from sympy.parsing.sympy_parser import convert_xor, parse_expr, standard_transformations

__all__ = ["ACROSS", "FUNCTIONS", "THROUGH", "ValueProblem", "parse_value"]

#: Placeholder for an element's own across variable in values and laws.
ACROSS = sp.Symbol("across")
#: Placeholder for an element's own through variable in values and laws.
THROUGH = sp.Symbol("through")

FUNCTIONS: dict[str, object] = {
    "Abs": sp.Abs, "abs": sp.Abs, "sign": sp.sign, "sqrt": sp.sqrt, "exp": sp.exp,
    "log": sp.log, "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "tanh": sp.tanh,
    "sinh": sp.sinh, "cosh": sp.cosh, "atan": sp.atan, "atan2": sp.atan2, "asin": sp.asin,
    "acos": sp.acos, "Min": sp.Min, "Max": sp.Max, "min": sp.Min, "max": sp.Max,
    "Heaviside": sp.Heaviside, "Piecewise": sp.Piecewise, "pi": sp.pi,
}


class ValueProblem(ValueError):
    """A value or law could not be read; the message says why."""


def _functions() -> dict[str, object]:
    names = dict(FUNCTIONS)
    try:
        from . import functions as lf
    except ImportError:  # pragma: no cover - optional module
        return names
    for n in getattr(lf, "__all__", ()):
        names[n] = getattr(lf, n)
    return names


def _names(text: str) -> set[str]:
    out = set()
    try:
        for tok in tokenize.generate_tokens(io.StringIO(text).readline):
            if tok.type == tokenize.NAME and not keyword.iskeyword(tok.string):
                out.add(tok.string)
    except (tokenize.TokenError, IndentationError, SyntaxError) as exc:
        reason = exc.args[0] if exc.args else exc
        raise ValueProblem(f"cannot read {text!r}: incomplete expression ({reason})") from None
    return out


def parse_value(value: object) -> sp.Expr:
    """Turn a number, string or sympy expression into a sympy expression.

    Parameters
    ----------
    value : int, float, str or sympy.Expr
        The value. Strings may use ``across``/``through`` for the element's own variables.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ValueProblem
        If the value is not finite, not real, of the wrong type or not a valid expression.
    """
    if isinstance(value, bool) or value is None:
        raise ValueProblem(f"expected a number or an expression, got {value!r}")
    if isinstance(value, sp.Basic):
        if not isinstance(value, sp.Expr):
            raise ValueProblem(f"expected an expression, got {type(value).__name__} {value}")
        if value.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
            raise ValueProblem(f"{value} is not finite")
        return value
    if isinstance(value, numbers.Real):
        if not math.isfinite(float(value)):
            raise ValueProblem(f"{value!r} is not finite")
        return sp.Integer(value) if isinstance(value, numbers.Integral) else sp.Float(value)
    if isinstance(value, numbers.Number):
        raise ValueProblem(f"{value!r} is not a real number")
    if not isinstance(value, str):
        raise ValueProblem(f"expected a number or an expression string, got {type(value).__name__}")
    text = value.strip()
    if not text:
        raise ValueProblem("empty expression")
    if "__" in text or "lambda" in text or ";" in text:
        raise ValueProblem(f"{text!r} is not an expression (no '__', 'lambda' or ';' allowed)")
    funcs = _functions()
    local = {n: sp.Symbol(n) for n in _names(text) if n not in funcs}
    glob = {"__builtins__": {}, "Integer": sp.Integer, "Float": sp.Float,
            "Rational": sp.Rational, "Symbol": sp.Symbol, **funcs}
    try:
        expr = parse_expr(text, local_dict=local, global_dict=glob,
                          transformations=(*standard_transformations, convert_xor))
    except Exception as exc:  # sympy raises many types (SyntaxError, TypeError, TokenError...)
        raise ValueProblem(f"cannot read {text!r}: {type(exc).__name__}: {exc}") from None
    if isinstance(expr, numbers.Number) and not isinstance(expr, sp.Basic):
        expr = sp.sympify(expr)
    if not isinstance(expr, sp.Expr):
        raise ValueProblem(f"{text!r} is not an algebraic expression")
    if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        raise ValueProblem(f"{text!r} is not finite")
    if expr.is_number and not expr.is_extended_real:
        raise ValueProblem(f"{text!r} is not a real number")
    return expr
