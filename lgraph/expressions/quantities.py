"""Quantities in expression text: ``"70 bar"``, ``"19 L/min"``, sympy unit expressions.

:func:`lgraph.expressions.builder.parse_text` reads expressions; where its text does not parse
as one, :func:`split_unit` looks for ``<number expression> <unit>`` and signals it with
:class:`Quantity`. :func:`quantity_value` then checks the unit against the expected one and
converts the number to SI (through :mod:`lgraph.expressions.units`, which maps unit names onto
:mod:`sympy.physics.units`). Use :func:`lgraph.expressions.parser.parse_value`; the names here are
internal.
"""

from __future__ import annotations

import ast
import math
import re
import sys
import warnings

import sympy as sp

from lgraph.expressions.builder import ValueProblem, _short, parse_text

__all__ = ["Quantity", "no_unit_here", "quantity_value", "split_unit", "sympy_units"]


class Quantity(Exception):
    """Raised by :func:`~lgraph.expressions.builder.parse_text` for ``<number expression>
    <unit>``."""

    def __init__(self, number: sp.Expr, unit: str):
        super().__init__(unit)
        self.number, self.unit = number, unit


#: Where a unit may start: a space after something that ends an expression, then a letter.
_UNIT_START = re.compile(r"(?<=[A-Za-z0-9_.)])\s+(?=[A-Za-z])")


def split_unit(text: str, shown: str) -> None:
    """Raise :class:`Quantity` if ``text`` is ``<number expression> <unit>``.

    The split is at the first space (followed by a letter) whose head is a valid expression,
    among those that leave at most ``MAX_CHARACTERS`` of :mod:`lgraph.expressions.units` for the
    unit
    (which bounds the attempts); the head must be a number (no names other than ``pi`` and
    functions)."""
    from lgraph.expressions.units import MAX_CHARACTERS

    for m in _UNIT_START.finditer(text):
        head, tail = text[:m.start()], text[m.end():]
        if len(tail) > MAX_CHARACTERS:
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                ast.parse(head.replace("^", "**"), mode="eval")
        except (SyntaxError, ValueError, RecursionError, MemoryError):
            continue
        number = parse_text(head, units=False)
        if not number.is_number:
            names = ", ".join(sorted(s.name for s in number.free_symbols))
            raise ValueProblem(f"cannot read {shown!r}: a unit ({tail!r}) may only follow a "
                               f"number, but {_short(head, 40)!r} uses {names}; write the "
                               "expression in SI units without a unit")
        raise Quantity(number, tail.strip())


def sympy_units(value: sp.Basic) -> bool:
    """True if ``value`` holds :mod:`sympy.physics.units` quantities (loaded only if used)."""
    if "sympy.physics.units" not in sys.modules:
        return False
    from sympy.physics.units.quantities import Quantity as SympyQuantity

    return bool(value.atoms(SympyQuantity))


def no_unit_here(text: str, unit_text: str) -> ValueProblem:
    """The error for a unit written where no unit is expected."""
    return ValueProblem(f"cannot read {_short(text, 80)!r}: a unit ({unit_text!r}) is accepted "
                        "only where the expected unit is known (a component parameter, an "
                        "element's value, a netlist parameter, --set); here write the value "
                        "in SI units, without a unit")


def quantity_value(q: Quantity, text: str, unit: str | None) -> sp.Expr:
    """The SI value of the quantity ``q`` (read from ``text``), checked against ``unit``."""
    if unit is None:
        raise no_unit_here(text, q.unit)
    from lgraph.expressions.units import quantity_to_si

    try:
        number = complex(q.number)
    except (TypeError, ValueError, OverflowError):
        raise ValueProblem(f"cannot read {_short(text, 80)!r}: not a real number") from None
    if number.imag != 0 or not math.isfinite(number.real):
        raise ValueProblem(f"cannot read {_short(text, 80)!r}: not a finite real number")
    return sp.Float(quantity_to_si(number.real, q.unit, expected=unit, shown=_short(text, 80)))
