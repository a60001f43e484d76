"""Physical dimensions of expressions, term by term (a units check).

A unit is written as a string of unit names (``"Pa s/m^3"``, ``"m**3/(s*Pa**(1/2))"``); it is
read by :func:`lgraph.expressions.units.parse_unit` (the safe expression parser, names mapped onto
:mod:`sympy.physics.units`, whose SI dimension system gives its base dimensions).
:func:`dimension_problems` walks an expression whose symbols have units and reports every sum
whose terms disagree and every function whose argument is not dimensionless.

Examples
--------
>>> import sympy as sp
>>> P, R, Q = sp.symbols("P R Q")
>>> units = {"P": "Pa", "R": "Pa*s/m**3", "Q": "m**3/s"}
>>> format_dimension(dimension_of(P / R, units))
'm^3 s^-1'
>>> dimension_problems(Q - R * P, units)
['terms of -P*R + Q differ in dimension: Q is m^3 s^-1, -P*R is kg^2 m^-5 s^-3']
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache

import sympy as sp

from lgraph.expressions.units import UnitProblem, format_dimension, parse_unit

__all__ = ["DimensionError", "dimension_of", "dimension_problems", "format_dimension",
           "unit_dimension"]

Dim = tuple[tuple[str, sp.Rational], ...]
DIMENSIONLESS: Dim = ()


class DimensionError(ValueError):
    """A unit string could not be read."""


@cache
def unit_dimension(unit: str) -> Dim:
    """Base dimensions of a unit string, e.g. ``"Pa"`` -> mass 1, length -1, time -2.

    Unit strings are read by :func:`lgraph.expressions.units.parse_unit` (``"m^3/(s Pa)"``, ``"N
    m"``).

    Raises
    ------
    DimensionError
        If the string names a unit that is not in :func:`lgraph.expressions.units.known_units` or
        is not a unit.
    """
    try:
        return parse_unit(unit).dimension
    except UnitProblem as exc:
        raise DimensionError(str(exc)) from None


def _mul(a: Dim, b: Dim, k=1) -> Dim:
    out = dict(a)
    for name, v in b:
        out[name] = out.get(name, 0) + k * v
    return tuple(sorted((n, v) for n, v in out.items() if v != 0))


def _scale(a: Dim, k) -> Dim:
    return tuple((n, v * k) for n, v in a if v * k != 0)


class _Walker:
    def __init__(self, units: Mapping[str, str]):
        self.units = units
        self.problems: list[str] = []

    def dim(self, e: sp.Expr) -> Dim:
        if e.is_Number or e in (sp.pi, sp.E):
            return DIMENSIONLESS
        if e.is_Symbol:
            if e.name not in self.units:
                raise DimensionError(f"no unit known for {e.name!r}")
            return unit_dimension(self.units[e.name])
        if e.is_Add:
            dims = [(a, self.dim(a)) for a in e.args]
            first = dims[0][1]
            if any(d != first for _, d in dims):
                desc = ", ".join(f"{a} is {format_dimension(d)}" for a, d in dims)
                self.problems.append(f"terms of {e} differ in dimension: {desc}")
            return first
        if e.is_Mul:
            out = DIMENSIONLESS
            for a in e.args:
                out = _mul(out, self.dim(a))
            return out
        if e.is_Pow:
            base, ex = e.args
            if not ex.is_number:
                self._dimensionless(ex, e)
                self._dimensionless(base, e)
                return DIMENSIONLESS
            return _scale(self.dim(base), sp.Rational(ex))
        if isinstance(e, (sp.Abs, sp.Max, sp.Min)) or type(e).__name__ in (
                "signed_sqrt", "reg_signed_sqrt"):
            dims = [self.dim(a) for a in e.args]
            if type(e).__name__ in ("signed_sqrt", "reg_signed_sqrt"):
                return _scale(dims[0], sp.Rational(1, 2))
            if any(d != dims[0] for d in dims):
                self.problems.append(f"arguments of {e} differ in dimension")
            return dims[0]
        if isinstance(e, sp.sign):
            self.dim(e.args[0])
            return DIMENSIONLESS
        if isinstance(e, sp.Function):
            for a in e.args:
                self._dimensionless(a, e)
            return DIMENSIONLESS
        raise DimensionError(f"cannot check the dimension of {e} ({type(e).__name__})")

    def _dimensionless(self, a, where) -> None:
        d = self.dim(a)
        if d:
            self.problems.append(f"argument {a} of {where} is {format_dimension(d)}, "
                                 "not dimensionless")


def _expr(e) -> sp.Expr:
    """A sympy expression or a plain number (never text: parse that first)."""
    if isinstance(e, sp.Basic):
        return e
    if isinstance(e, (int, float)) and not isinstance(e, bool):
        return sp.Float(e)
    raise DimensionError(f"expected a sympy expression, got {type(e).__name__}")


def dimension_of(expr: sp.Expr, units: Mapping[str, str]) -> Dim:
    """Dimension of ``expr`` given the unit of every symbol (by name).

    Sums take the dimension of their first term (see :func:`dimension_problems` for the check).
    """
    return _Walker(units).dim(_expr(expr))


def dimension_problems(expr: sp.Expr, units: Mapping[str, str]) -> list[str]:
    """Every sum with terms of different dimensions and every transcendental function of a
    dimensioned argument in ``expr``; empty when the expression is consistent."""
    w = _Walker(units)
    w.dim(_expr(expr))
    return w.problems
