"""The parts of a formulation's result: states, outputs, algebraic blocks and time.

:class:`State` (a state variable and its element), :class:`Output` (an element variable as an
expression), :class:`AlgebraicBlock` (algebraic unknowns solved together) and the time symbol
:data:`t` used in every expression. :class:`lgraph.StateEquations` is made of them; they are
importable from :mod:`lgraph.equations.state_equations` and :mod:`lgraph` as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = ["AlgebraicBlock", "Output", "State", "t"]

#: The time symbol used in every expression.
t = sp.Symbol("t")


@dataclass(frozen=True)
class State:
    """A state variable and where it comes from.

    Attributes
    ----------
    symbol : sympy.Symbol
        The state, e.g. ``P_C1``.
    element : str
        The element (or displacement declaration) that owns it.
    variable : str
        ``"across"`` (A-type in the tree), ``"through"`` (T-type link) or ``"displacement"``.
    domain : str
        The element's domain.
    unit : str
        SI unit of the state.
    """

    symbol: sp.Symbol
    element: str
    variable: str
    domain: str
    unit: str

    @property
    def name(self) -> str:
        """The state's symbol name."""
        return self.symbol.name


@dataclass(frozen=True)
class Output:
    """An element variable available as an output.

    Attributes
    ----------
    symbol : sympy.Symbol
        The variable's symbol, e.g. ``Q_R1``.
    element : str
        Owning element.
    variable : str
        ``"across"`` or ``"through"``.
    port : int or None
        1 or 2 for a two-port, ``None`` for a one-port.
    expr : sympy.Expr
        Its value in terms of states, algebraic unknowns, inputs (and input derivatives), time.
    unit : str
        SI unit.
    """

    symbol: sp.Symbol
    element: str
    variable: str
    port: int | None
    expr: sp.Expr
    unit: str


@dataclass(frozen=True)
class AlgebraicBlock:
    """One block of algebraic unknowns solved together: ``0 = residuals(unknowns, ...)``.

    Attributes
    ----------
    unknowns : tuple of sympy.Symbol
        The block's unknowns ``z`` (element variables kept implicit).
    residuals : tuple of sympy.Expr
        As many residuals as unknowns; they may use states, inputs, time, the block's
        unknowns and unknowns of earlier blocks.
    elements : tuple of str
        Elements whose laws make up the block.
    """

    unknowns: tuple[sp.Symbol, ...]
    residuals: tuple[sp.Expr, ...]
    elements: tuple[str, ...] = ()

    @property
    def size(self) -> int:
        """Number of unknowns."""
        return len(self.unknowns)

    def jacobian(self) -> sp.Matrix:
        """Symbolic Jacobian ``d residuals / d unknowns``."""
        return sp.Matrix(self.residuals).jacobian(sp.Matrix(self.unknowns))
