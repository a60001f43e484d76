"""Inverting the standard odd power laws of D-types, so both law forms are available.

An orifice is usually given one way, ``across = C_R through |through|`` (the paper's Eq. 1), or
the other, ``through = G sign(across) sqrt(|across|)``. Both are bijections of the real line, so
the other form is exact:

==================================================  ==================================
given                                               other form
==================================================  ==================================
``c*x*Abs(x)`` or ``c*signed_square(x)``            ``signed_sqrt(y/c)``
``c*sign(x)*sqrt(Abs(x))`` or ``c*signed_sqrt(x)``  ``signed_square(y/c)``
==================================================  ==================================

(``c`` free of ``x``, nonzero). With both forms the normal tree can use each orifice where its
law is explicit, and a valve node with no capacitance is solved from its flow balance.

Examples
--------
>>> import sympy as sp
>>> q, p, c = sp.symbols("q p C_R")
>>> invert_law(c*q*sp.Abs(q), q, p)
signed_sqrt(p/C_R)
"""

from __future__ import annotations

import sympy as sp

from lgraph.expressions.functions import signed_sqrt, signed_square

__all__ = ["invert_law"]


def invert_law(expr: sp.Expr, x: sp.Symbol, y: sp.Symbol) -> sp.Expr | None:
    """Return ``h`` with ``y = expr(x)  <=>  x = h(y)`` for the laws above, else ``None``."""
    if x not in expr.free_symbols:
        return None
    c, rest = expr.as_independent(x, as_Add=False)
    if c == 0 or x in c.free_symbols:
        return None
    if rest in (x * sp.Abs(x), signed_square(x)):
        return signed_sqrt(y / c)
    if rest in (sp.sign(x) * sp.sqrt(sp.Abs(x)), signed_sqrt(x)):
        return signed_square(y / c)
    return None
