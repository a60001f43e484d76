"""Linear matrices of state equations: ``A, B, C, D, E, F`` read off their linear structure.

:class:`LinearMatrices` holds the matrices of ``x' = A x + B u + E u'``,
``y = C x + D u + F u'``; :func:`linear_matrices` extracts them from
:class:`lgraph.StateEquations` (what ``StateEquations.to_matrices`` returns) in one walk over
each expression (:func:`lgraph.equations.linear.linear_form`): cost proportional to the number of
terms,
no symbolic differentiation, numeric matrices built from coordinate lists (``scipy.sparse`` when
asked for), symbolic ones assembled by :func:`lgraph.equations.sparse_sympy.immutable_sparse`
(sympy's
own constructor sorts the entries at a cost that dominated at 10,000 states).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import sympy as sp

from lgraph.collector import collector_paused
from lgraph.equations.linear import Nonlinear, linear_form
from lgraph.equations.sparse_sympy import immutable_sparse
from lgraph.errors import FormulationError
from lgraph.progress import slow

if TYPE_CHECKING:  # pragma: no cover
    from lgraph.equations.state_equations import StateEquations

__all__ = ["LinearMatrices", "is_linear", "linear_matrices"]


@dataclass(frozen=True)
class LinearMatrices:
    """Matrices of a linear model ``x' = A x + B u + E u'``, ``y = C x + D u + F u'``.

    Attributes
    ----------
    A, B, C, D, E, F : sympy.ImmutableSparseMatrix or numpy.ndarray
        Symbolic, or numeric arrays once every parameter has a value.
    states, inputs, outputs : tuple of str
        Row/column names.
    """

    A: Any
    B: Any
    C: Any
    D: Any
    E: Any
    F: Any
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def _repr_markdown_(self) -> str:
        from lgraph.display.render import matrices_markdown

        mats = {k: v.toarray() if hasattr(v, "toarray") else v for k, v in vars(self).items()}
        return matrices_markdown("Linear matrices", mats, self.states, self.inputs,
                                 self.outputs)


def _linear_coefficients(expr: sp.Expr, variables, forbidden=()) -> dict[sp.Symbol, sp.Expr] | None:
    """Coefficients of ``expr`` in ``variables`` (a set) if ``expr`` is linear in them with no
    offset, else ``None`` (one walk over the expression,
    :func:`lgraph.equations.linear.linear_form`)."""
    try:
        coeffs, offset = linear_form(expr, variables, forbidden=forbidden)
    except Nonlinear:
        return None
    if offset is not sp.S.Zero and offset != 0 and sp.simplify(offset) != 0:
        return None
    # c != 0, which only a number can fail
    return {v: c for v, c in coeffs.items() if not c.is_Number or c != 0}


def is_linear(eqs: StateEquations) -> bool:
    """Whether ``eqs`` has no algebraic unknowns and its right-hand sides and outputs are
    linear in states, inputs and input derivatives with no offset (``StateEquations.linear``)."""
    if eqs.algebraic:
        return False
    if eqs.definitions:
        return is_linear(eqs.expand())
    variables = {*eqs.state_symbols, *eqs.inputs, *eqs.input_derivative_symbols}
    exprs = [*eqs.rhs, *(o.expr for o in eqs.outputs)]
    return all(_linear_coefficients(e, variables, (eqs.time,)) is not None for e in exprs)


#: CPU seconds per expression (right-hand side or output) read by :func:`linear_matrices`
#: (measured on the symbolic RLC ladder, 10,000 states, 40,002 expressions: 2-4 s on a
#: shared machine): the basis of the logged estimate.
SECONDS_PER_EXPRESSION = 1e-4


def _describe(eqs: StateEquations, *_, **__) -> str:
    n = eqs.order + len(eqs.outputs)
    return (f"reading the linear matrices of {eqs.name!r} ({n} expressions; expected at most "
            f"about {n * SECONDS_PER_EXPRESSION:.0f} s of CPU)")


@slow(_describe)
def linear_matrices(eqs: StateEquations, values: Mapping[str | sp.Symbol, Any] | None = None,
                    *, sparse: bool = False) -> LinearMatrices:
    """The matrices of ``eqs`` (see :meth:`lgraph.StateEquations.to_matrices`, which calls
    this).

    Examples
    --------
    >>> import lgraph
    >>> from lgraph.equations.matrices import linear_matrices
    >>> g = lgraph.LinearGraph("RC")
    >>> _ = g.add_across_source("Vs", "electrical", ("a", "ground"), "V_s")
    >>> _ = g.add_D("R", "electrical", ("a", "b"), "R")
    >>> _ = g.add_A("C", "electrical", ("b", "ground"), "C")
    >>> linear_matrices(g.formulate(), {"R": 2.0, "C": 0.5}).A
    array([[-1.]])
    """
    with collector_paused():
        return _linear_matrices(eqs, values, sparse=sparse)


def _linear_matrices(eqs: StateEquations, values, *, sparse: bool) -> LinearMatrices:
    eqs = (eqs.subs(values) if values else eqs).expand()
    x, u = list(eqs.state_symbols), list(eqs.inputs)
    ud = [eqs.input_derivatives.get(s, sp.Symbol(f"{s.name}_dot")) for s in u]
    nx, nu = len(x), len(u)
    column = {v: j for j, v in enumerate([*x, *u, *ud])}
    problems = []
    if eqs.algebraic:
        problems.append(
            "the equations keep algebraic unknowns "
            f"{[z.name for z in eqs.algebraic_symbols]} (nonlinear resistive laws)"
        )

    def blocks(exprs, name):
        """The coefficients of ``exprs`` as three ``{(row, column): value}`` blocks: the
        columns of states, of inputs, of input derivatives."""
        parts: tuple[dict, dict, dict] = ({}, {}, {})
        state, inp, der = parts
        for i, e in enumerate(exprs):
            c = _linear_coefficients(e, column, (eqs.time,))
            if c is None:
                problems.append(f"{name(i)} = {e} is not linear in states and inputs")
                continue
            for v, value in c.items():
                j = column[v]
                if j < nx:
                    state[i, j] = value
                elif j < nx + nu:
                    inp[i, j - nx] = value
                else:
                    der[i, j - nx - nu] = value
        return parts

    ax, bx, ex = blocks(eqs.rhs, lambda i: f"d{x[i]}/dt")
    cy, dy, fy = blocks([o.expr for o in eqs.outputs], lambda i: eqs.outputs[i].symbol.name)
    if problems:
        raise FormulationError(["to_matrices() needs linear equations:", *problems])
    ny = len(eqs.outputs)
    shapes = {"A": (ax, nx, nx), "B": (bx, nx, nu), "E": (ex, nx, nu),
              "C": (cy, ny, nx), "D": (dy, ny, nu), "F": (fy, ny, nu)}
    if eqs.parameters:
        mats = {k: immutable_sparse(r, c, part) for k, (part, r, c) in shapes.items()}
    else:
        mats = {k: _numeric_block(part, r, c, sparse=sparse)
                for k, (part, r, c) in shapes.items()}
    return LinearMatrices(
        **mats,
        states=tuple(s.name for s in x),
        inputs=tuple(s.name for s in u),
        outputs=tuple(o.symbol.name for o in eqs.outputs),
    )


def _numeric_block(part: dict, rows: int, cols: int, *, sparse: bool):
    import numpy as np

    n = len(part)
    i = np.fromiter((k[0] for k in part), dtype=np.intp, count=n)
    j = np.fromiter((k[1] for k in part), dtype=np.intp, count=n)
    data = np.fromiter((float(v) for v in part.values()), dtype=float, count=n)
    if sparse:
        from scipy.sparse import csr_array

        return csr_array((data, (i, j)), shape=(rows, cols))
    out = np.zeros((rows, cols))
    out[i, j] = data
    return out


def _as_rows(m) -> list[list[Any]]:
    if hasattr(m, "toarray"):
        m = m.toarray()
    return m.tolist() if hasattr(m, "tolist") else list(m)
