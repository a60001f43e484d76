"""Reading element values and laws: numbers, strings or sympy expressions.

Strings are untrusted (they come from netlists and parameter files): they are read by a
small parser of their own, never evaluated. The text is parsed into a Python syntax tree
(:mod:`ast`) and only these constructs are accepted; the sympy expression is built from the
tree node by node:

- names (ASCII letters, digits and ``_``, starting with a letter): every name is a plain
  :class:`sympy.Symbol`, except ``pi`` and ``t`` (time). So ``I``, ``E``, ``N``, ``S`` or
  ``beta`` are symbols (a current, a modulus, a ratio), never sympy's imaginary unit, Euler's
  number or functions;
- integer and decimal literals (``2``, ``1.5e-3``);
- ``+ - * / **`` and ``^`` (also power, with the precedence of ``**``), unary ``-``, ``+``;
- calls, by bare name with positional arguments, of the functions in :data:`FUNCTIONS` and
  of :mod:`lgraph.expressions.functions`;
- comparisons (``<``, ``<=``, ``>``, ``>=``, ``==``, ``!=``) and ``True``, only as the
  condition of a ``Piecewise((expr, condition), ..., (expr, True))`` pair.

Everything else (strings, attribute access, subscripts, lambdas, comprehensions, ``if``
expressions, ``and``/``or``/``not``, keyword or starred arguments, ``%``, ``//``, bit
operators) is refused with a :class:`ValueProblem` that says what is not allowed. The work is
bounded: the text length, the number of syntax nodes, the nesting depth and the magnitude of
numeric exponents are limited, and numeric subexpressions must stay within floating-point
range (``1e-400``, ``10**10**10`` and ``exp(exp(exp(100)))`` are refused, not computed).

In an element's value or law, ``across`` and ``through`` stand for the element's own
variables.

This module is the public face; the whitelist builder is :mod:`lgraph.expressions.builder` and
the reading of quantities with units (``"70 bar"``) :mod:`lgraph.expressions.quantities`.

Examples
--------
>>> parse_value("C_R*through*Abs(through)")
C_R*through*Abs(through)
>>> parse_value("N^2")
N**2
>>> parse_value("Piecewise((k*x, x > 0), (0, True))")
Piecewise((k*x, x > 0), (0, True))
>>> parse_value("sqrt('x')")
Traceback (most recent call last):
...
lgraph.expressions.ValueProblem: cannot read "sqrt('x')": a string literal is not allowed
"""

from __future__ import annotations

import math
import numbers

import sympy as sp

from lgraph.expressions.builder import (
    ACROSS,
    FUNCTIONS,
    LIMITS,
    THROUGH,
    TIME,
    ValueProblem,
    _short,
)
from lgraph.expressions.builder import parse_text as _parse_text
from lgraph.expressions.quantities import Quantity as _Quantity
from lgraph.expressions.quantities import quantity_value as _quantity
from lgraph.expressions.quantities import sympy_units as _sympy_units

__all__ = [
    "ACROSS", "FUNCTIONS", "LIMITS", "THROUGH", "TIME", "ValueProblem", "parse_number",
    "parse_value", "unit_of",
]


def parse_value(value: object, *, unit: str | None = None) -> sp.Expr:
    """Turn a number, string or sympy expression into a sympy expression.

    Strings are parsed by the safe parser described in this module (nothing is evaluated).
    Where the expected unit is known (``unit``), a string may also be a quantity: a number
    expression, a space and a unit (``"70 bar"``, ``"19 L/min"``, ``"2*pi rad/s"``; see
    :mod:`lgraph.expressions.units`), checked against ``unit`` and converted to SI. A
    :mod:`sympy.physics.units` expression is converted the same way. Everything else is in SI.

    Parameters
    ----------
    value : int, float, str or sympy.Expr
        The value. Strings may use ``across``/``through`` for the element's own variables.
    unit : str, optional
        The SI unit the value is expected in (``"Pa"``, ``"m^3/s"``); without it a unit in the
        text is refused.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ValueProblem
        If the value is not finite, not real, of the wrong type, not a valid expression, uses
        a construct that is not allowed or exceeds a limit of :data:`LIMITS`.

    Examples
    --------
    >>> parse_value("2*x^2 + sqrt(y)")
    2*x**2 + sqrt(y)
    >>> parse_value(1.5)
    1.50000000000000
    >>> parse_value("70 bar", unit="Pa")
    7000000.00000000
    """
    if isinstance(value, bool) or value is None:
        raise ValueProblem(f"expected a number or an expression, got {value!r}")
    if isinstance(value, sp.Basic):
        if not isinstance(value, sp.Expr):
            raise ValueProblem(f"expected an expression, got {type(value).__name__} {value}")
        if value.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
            raise ValueProblem(f"{value} is not finite")
        if _sympy_units(value):
            if unit is None:
                raise ValueProblem(f"{value}: a quantity with units is accepted only where "
                                   "the expected unit is known; here give the value in SI")
            from lgraph.expressions.units import sympy_quantity_to_si

            return sp.Float(sympy_quantity_to_si(value, expected=unit))
        return value
    if isinstance(value, numbers.Real):
        try:
            f = float(value)
        except OverflowError:
            raise ValueProblem(f"{_short(str(value))} is beyond floating-point range") from None
        if not math.isfinite(f):
            raise ValueProblem(f"{value!r} is not finite")
        return sp.Integer(value) if isinstance(value, numbers.Integral) else sp.Float(f)
    if isinstance(value, numbers.Number):
        raise ValueProblem(f"{value!r} is not a real number")
    if not isinstance(value, str):
        raise ValueProblem(f"expected a number or an expression string, got {type(value).__name__}")
    text = value.strip()
    if not text:
        raise ValueProblem("empty expression")
    try:
        expr = _parse_text(text)
    except _Quantity as q:
        return _quantity(q, text, unit)
    if not isinstance(expr, sp.Expr):
        raise ValueProblem(f"{_short(text, 80)!r} is not an algebraic expression")
    if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan):
        raise ValueProblem(f"{_short(text, 80)!r} is not finite")
    if expr.is_number and not expr.is_extended_real:
        raise ValueProblem(f"{_short(text, 80)!r} is not a real number")
    return expr


def unit_of(value: object) -> str | None:
    """The unit of a quantity written as text (``"70 bar"`` -> ``"bar"``), else ``None``.

    Only the split is done (with the same rules as :func:`parse_value`); the unit is not
    checked.

    Examples
    --------
    >>> unit_of("19 L/min"), unit_of("2*L")
    ('L/min', None)
    """
    if not isinstance(value, str) or len(value) > LIMITS["characters"]:
        return None
    try:
        _parse_text(value.strip())
    except _Quantity as q:
        return q.unit
    except ValueProblem:
        return None
    return None


def parse_number(value: object, *, unit: str | None = None) -> float:
    """A finite real number from a number, a numeric string or a numeric sympy expression.

    Strings go through the same safe parser as :func:`parse_value` (``"2*pi"``, ``"1e-3"``;
    with ``unit``, also a quantity such as ``"70 bar"``, converted to SI).

    Raises
    ------
    ValueProblem
        If the value is not a finite real number (a symbol, a string that does not parse, an
        infinity, a complex number).

    Examples
    --------
    >>> parse_number("2^10")
    1024.0
    >>> parse_number("2.5 MPa", unit="Pa")
    2500000.0
    """
    if isinstance(value, float) and math.isfinite(value):  # (numpy floats too) nothing to read
        return float(value)
    e = parse_value(value, unit=unit)
    if not e.is_number:
        names = ", ".join(sorted(str(s) for s in e.free_symbols))
        raise ValueProblem(f"{_short(str(value), 80)!r} is not a number (it uses {names})")
    try:
        c = complex(e)
    except (TypeError, ValueError, OverflowError):
        raise ValueProblem(f"{_short(str(value), 80)!r} is not a real number") from None
    if c.imag != 0:
        raise ValueProblem(f"{_short(str(value), 80)!r} is not a real number")
    if not math.isfinite(c.real):
        raise ValueProblem(f"{_short(str(value), 80)!r} is beyond floating-point range")
    return c.real
