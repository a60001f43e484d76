"""The steps of a generated function, in one protocol that every flavour emits.

A generated function (:meth:`lgraph.numerics.codegen.CodeModule.add_function`) is a prologue,
a list of steps and a result. Each step defines some symbols (:meth:`assigned`) from the
expressions it needs (:meth:`exprs`), and can be rewritten expression by expression
(:meth:`hoisted`, which the constant hoister uses). Its :attr:`kind` names the emitter method
that writes it (``step_<kind>`` of :class:`lgraph.numerics.flavours.base.Emitter`):

- :class:`Newton` (``"newton"``): solve an algebraic block, or assign its explicit solution;
- :class:`Assign` (``"assign"``): ``targets = exprs``;
- :class:`LinSolve` (``"linsolve"``): ``targets = J^-1 M`` for a small dense ``J``.

Example
-------
>>> import sympy as sp
>>> a, b = sp.symbols("a b")
>>> step = Assign([a], [2*b])
>>> step.kind, step.assigned(), step.hoisted(lambda e: e + 1).exprs()
('assign', [a], [2*b + 1])
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import sympy as sp

__all__ = ["Assign", "LinSolve", "Newton", "Step", "explicit_solution"]

Rewrite = Callable[[sp.Expr], sp.Expr]

#: Newton stops when a step is below RTOL*|z| or a residual below RRES*(sum of its |terms|).
RTOL = 1e-11
RRES = 1e-12
#: Newton iterations before the fallback (bracketing for scalar blocks, damped Newton else).
MAXIT = 20


@dataclass
class Newton:
    """Solve block ``index``: ``residuals(unknowns) = 0`` with Jacobian ``jacobian``."""

    index: int
    unknowns: list[sp.Symbol]
    residuals: list[sp.Expr]
    jacobian: list[list[sp.Expr]]
    scales: list[sp.Expr]
    earlier: list[sp.Symbol]  # unknowns of earlier blocks (passed to the fallback)
    #: ``[c0, a1, s1, b1, a2, s2, b2]`` of a two-root scalar block (see ``roots.py``): the
    #: iteration starts from the closed-form root.
    closed: list[sp.Expr] | None = None
    #: The unknown's value, for a one-unknown block explicit in it (:func:`explicit_solution`):
    #: assigned, no iteration (a named intermediate lowered to a block is one).
    solution: sp.Expr | None = None

    kind: ClassVar[str] = "newton"

    def exprs(self) -> list[sp.Expr]:
        if self.solution is not None:
            return [self.solution]
        return [*self.residual_exprs(), *(self.closed or ())]

    def residual_exprs(self) -> list[sp.Expr]:
        """Residuals, their Jacobian (row-major) and the residuals' scales."""
        return [*self.residuals, *(e for row in self.jacobian for e in row), *self.scales]

    def targets(self) -> list[sp.Symbol]:
        return list(self.unknowns)

    def assigned(self) -> list[sp.Symbol]:
        return list(self.unknowns)

    def hoisted(self, h: Rewrite) -> Newton:
        return Newton(
            self.index,
            self.unknowns,
            [h(e) for e in self.residuals],
            [[h(e) for e in r] for r in self.jacobian],
            [h(e) for e in self.scales],
            self.earlier,
            None if self.closed is None else [h(e) for e in self.closed],
            None if self.solution is None else h(self.solution),
        )


def explicit_solution(residual: sp.Expr, unknown: sp.Symbol, slope: sp.Expr) -> sp.Expr | None:
    """``z`` from ``residual = slope*z + rest = 0`` when ``slope = d residual/dz`` is a nonzero
    number and ``rest`` is free of ``z`` (one Newton step would be exact), else None."""
    if not (slope.is_Number and slope != 0):
        return None
    value = -(residual - slope * unknown) / slope
    return None if value.has(unknown) else value


@dataclass
class Assign:
    """``targets[i] = exprs[i]``."""

    targets: list[sp.Symbol]
    exprs_: list[sp.Expr]

    kind: ClassVar[str] = "assign"

    def exprs(self) -> list[sp.Expr]:
        return list(self.exprs_)

    def assigned(self) -> list[sp.Symbol]:
        return list(self.targets)

    def hoisted(self, h: Rewrite) -> Assign:
        return Assign(self.targets, [h(e) for e in self.exprs_])


@dataclass
class LinSolve:
    """``targets`` (n x m, row-major) = ``J^-1 M`` for a small dense ``J`` (n x n)."""

    targets: list[list[sp.Symbol]]
    J: list[list[sp.Expr]]
    M: list[list[sp.Expr]]

    kind: ClassVar[str] = "linsolve"

    def exprs(self) -> list[sp.Expr]:
        return [e for row in self.J for e in row] + [e for row in self.M for e in row]

    def flat_targets(self) -> list[sp.Symbol]:
        return [s for row in self.targets for s in row]

    def assigned(self) -> list[sp.Symbol]:
        return self.flat_targets()

    def hoisted(self, h: Rewrite) -> LinSolve:
        return LinSolve(self.targets, [[h(e) for e in r] for r in self.J],
                        [[h(e) for e in r] for r in self.M])


Step = Newton | Assign | LinSolve
