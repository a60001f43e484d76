"""The expressions wing: the one safe reader of text, with units, dimensions and functions.

Every string that reaches lgraph from a netlist, a parameter file or the command line is read
here and nowhere else (:mod:`lgraph.expressions.parser`, an AST whitelist built by
:mod:`lgraph.expressions.builder`); quantities with units (``"70 bar"``) are read by
:mod:`lgraph.expressions.quantities` and :mod:`lgraph.expressions.units`, dimensions checked by
:mod:`lgraph.expressions.dimensions`. :mod:`lgraph.expressions.functions` holds the functions an
expression may call (``signed_sqrt``, ``reg_signed_sqrt``, ...) and
:mod:`lgraph.expressions.inverse` inverts the odd power laws.

Layer: above the foundation only (``docs/architecture.md``, "Layers").

Examples
--------
>>> from lgraph.expressions import parse_value
>>> parse_value("C_R*through*Abs(through)")
C_R*through*Abs(through)
"""

from lgraph.expressions.parser import (
    ACROSS,
    FUNCTIONS,
    LIMITS,
    THROUGH,
    TIME,
    ValueProblem,
    parse_number,
    parse_value,
    unit_of,
)

__all__ = ["ACROSS", "FUNCTIONS", "LIMITS", "THROUGH", "TIME", "ValueProblem", "parse_number",
           "parse_value", "unit_of"]
