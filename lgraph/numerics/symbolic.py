"""Symbolic preparation of equations for code generation: the regularised laws, the same
equations over real symbols, residual scales, and the total derivatives through algebraic
blocks (implicit-function derivatives) that the Jacobians use."""

from __future__ import annotations

import sympy as sp

from lgraph.equations.state_equations import StateEquations
from lgraph.numerics.codegen import Assign, LinSolve
from lgraph.numerics.regularize import regularize as _regularize

__all__ = ["implicit_derivative", "realify", "regularized_equations", "residual_scale"]


def regularized_equations(eqs: StateEquations, transition: float) -> StateEquations:
    def r(e):
        return _regularize(e, transition, eqs.parameters)

    return eqs.map(r)


def realify(eqs: StateEquations) -> tuple[StateEquations, dict]:
    """The same equations over real symbols (so ``d|x|/dx = sign(x)``, not ``re``/``im``
    terms); returns them and the map real symbol -> original symbol."""
    syms: set[sp.Symbol] = {eqs.time, *eqs.state_symbols, *eqs.inputs, *eqs.parameters,
                            *eqs.input_derivatives.values(), *eqs.algebraic_symbols}
    for e in eqs.expressions():
        syms |= {f for f in e.free_symbols if isinstance(f, sp.Symbol)}
    rep = {s: sp.Symbol(s.name, real=True) for s in syms if not s.is_real}
    back = {v: k for k, v in rep.items()}
    real = eqs.map(lambda e: e.xreplace(rep), symbols=True)
    return real, back


def residual_scale(expr: sp.Expr) -> sp.Expr:
    """Sum of the absolute values of the top-level terms (residual scale for convergence)."""
    return sp.Add(*(sp.Abs(a) for a in sp.Add.make_args(expr)))


def implicit_derivative(blocks, targets, variables, *, symbolic: bool = False):
    """Total derivatives of ``targets`` w.r.t. ``variables`` through the algebraic ``blocks``.

    Parameters
    ----------
    blocks : sequence of (unknowns, residuals)
    targets : sequence of sympy.Expr
    variables : sequence of sympy.Symbol
    symbolic : bool
        If true, return ``(None, matrix)`` with ``dz/dv`` substituted symbolically (small block
        inverses); else ``(steps, matrix)`` where ``steps`` compute ``dz/dv`` into dummies.

    Returns
    -------
    steps, rows
        ``rows[i][j] = d targets[i] / d variables[j]``.
    """
    D: dict[sp.Symbol, list[sp.Expr]] = {}
    steps: list = []
    vset = set(variables)
    vindex = {v: j for j, v in enumerate(variables)}

    def total(expr) -> list[sp.Expr]:
        row = [sp.S.Zero] * len(variables)
        fs = expr.free_symbols
        for v in fs & vset:
            row[vindex[v]] = sp.diff(expr, v)
        for z in (f for f in fs if f in D):
            dz = D[z]
            if all(d == 0 for d in dz):
                continue
            c = sp.diff(expr, z)
            if c == 0:
                continue
            for j, d in enumerate(dz):
                if d != 0:
                    row[j] = row[j] + c * d
        return row

    for zs, gs in blocks:
        zs, gs = list(zs), list(gs)
        n = len(zs)
        J = [[sp.diff(g, z) for z in zs] for g in gs]
        M = [total(g) for g in gs]
        cols = [j for j in range(len(variables)) if any(M[i][j] != 0 for i in range(n))]
        if symbolic:
            if cols:
                sol = -sp.Matrix(J).LUsolve(sp.Matrix([[M[i][j] for j in cols] for i in range(n)]))
            for i, z in enumerate(zs):
                D[z] = [sp.S.Zero] * len(variables)
                for k, j in enumerate(cols):
                    D[z][j] = sol[i, k]
            continue
        if not cols:
            for z in zs:
                D[z] = [sp.S.Zero] * len(variables)
            continue
        tg = [[sp.Dummy(f"d{z.name}_{variables[j].name}") for j in cols] for z in zs]
        if n == 1:
            steps.append(Assign(tg[0], [-M[0][j] / J[0][0] for j in cols]))
        else:
            steps.append(LinSolve(tg, J, [[-M[i][j] for j in cols] for i in range(n)]))
        for i, z in enumerate(zs):
            D[z] = [sp.S.Zero] * len(variables)
            for k, j in enumerate(cols):
                D[z][j] = tg[i][k]
    rows = [total(f) for f in targets]
    return (None if symbolic else steps), rows
