"""Named intermediate expressions of state equations (``G_PA``, ``Q_R1``...).

A :class:`Definition` ``symbol = expr`` keeps a subexpression under its own name in the
printed equations instead of expanding it inline in every use. Definitions are ordered: each
may use states, inputs, parameters, time, algebraic unknowns and earlier definitions; the
right-hand sides, residuals and outputs may use any of them. They come from two places:

- ``LinearGraph.define(name, expr, ...)``: a user's (or a component's) name for an expression
  of parameters, inputs, time, displacements and earlier definitions, used in element values
  and laws like any symbol (a valve's land conductance ``G_PA(i)`` shared by two orifices);
- ``LinearGraph.keep(*variables)``: element variables the formulation keeps under their own
  name instead of substituting them (the flow of an orifice).

``StateEquations.expand()`` substitutes them all (the fully inlined form, the one that is
differentiated: Jacobians and linearisations see through every definition);
:func:`lgraph.numerics.compile` compiles the expanded form with common-subexpression
elimination, so each intermediate is computed once per evaluation.

Examples
--------
>>> import lgraph
>>> g = lgraph.LinearGraph("tank")
>>> _ = g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
>>> _ = g.add_D("R1", "hydraulic", ("s", "n"), "R")
>>> _ = g.add_A("C1", "hydraulic", ("n", "ground"), "C")
>>> g.keep("Q_R1")
>>> eqs = g.formulate()
>>> eqs.definitions[0].symbol, eqs.definitions[0].expr
(Q_R1, (-P_C1 + P_s)/R)
>>> eqs.rhs
(Q_R1/C,)
>>> eqs.expand().rhs
((-P_C1 + P_s)/(C*R),)
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import sympy as sp

__all__ = ["Definition", "expansion", "substitute_all"]


@dataclass(frozen=True)
class Definition:
    """A named intermediate ``symbol = expr``.

    Attributes
    ----------
    symbol : sympy.Symbol
        Its name, e.g. ``G_PA``.
    expr : sympy.Expr
        Its value (may use earlier definitions).
    unit : str
        SI unit (``""`` if not known).
    description : str
        One line: what it is.
    element : str or None
        The element whose variable it is (for kept element variables), else ``None``.
    """

    symbol: sp.Symbol
    expr: sp.Expr
    unit: str = ""
    description: str = ""
    element: str | None = None

    @property
    def name(self) -> str:
        """The symbol's name."""
        return self.symbol.name


def expansion(definitions: Sequence[Definition]) -> dict[sp.Symbol, sp.Expr]:
    """Each definition's symbol -> its fully expanded expression (no definition symbols
    left), in definition order."""
    full: dict[sp.Symbol, sp.Expr] = {}
    for d in definitions:
        full[d.symbol] = d.expr.xreplace(full) if full else d.expr
    return full


def substitute_all(exprs: Iterable[sp.Expr], definitions: Sequence[Definition]) -> list:
    """``exprs`` with every definition substituted."""
    full = expansion(definitions)
    return [e.xreplace(full) if full else e for e in exprs]
