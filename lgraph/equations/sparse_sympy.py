"""``sympy.ImmutableSparseMatrix`` built from its non-zero entries in time linear in their number.

sympy's own constructor orders the entries of the matrix's ``Dict`` argument with
``sympy.ordered``, whose tie-breaker computes the full ``default_sort_key`` of every entry (its
expression included): for the matrices of a model with 10,000 states that is most of the cost
of ``to_matrices()``. The order it settles on is known in advance: entries grouped by node count
(``sympy.core.sorting._nodes``, which counts a ``Tuple`` with
``_node_count``) and, within a group, by position ``(row, column)``, because the
positions are distinct and come first in the sort key. :func:`immutable_sparse` sorts by exactly
that and assembles the same object sympy would (same arguments in the same order, so the same
hash, the same internal ``DomainMatrix``) through :mod:`lgraph.equations.sympy_fast`; with a
sympy whose internals differ from the ones relied upon, that falls back to the plain
constructor.

Examples
--------
>>> import sympy as sp
>>> from lgraph.equations.sparse_sympy import immutable_sparse
>>> R, C = sp.symbols("R C")
>>> m = immutable_sparse(2, 2, {(0, 0): -1 / (R * C), (1, 0): R})
>>> m == sp.ImmutableSparseMatrix(2, 2, {(0, 0): -1 / (R * C), (1, 0): R})
True
>>> m.args == sp.ImmutableSparseMatrix(2, 2, {(0, 0): -1 / (R * C), (1, 0): R}).args
True
"""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp
from sympy.core.basic import Basic

from lgraph.equations import sympy_fast

__all__ = ["immutable_sparse"]


def immutable_sparse(rows: int, cols: int,
                     entries: Mapping[tuple[int, int], sp.Expr]) -> sp.ImmutableSparseMatrix:
    """``sympy.ImmutableSparseMatrix(rows, cols, entries)``, without its quadratic-cost sort.

    Parameters
    ----------
    rows, cols : int
        Shape.
    entries : mapping
        ``(i, j)`` (Python ints, ``0 <= i < rows``, ``0 <= j < cols``) -> sympy expression;
        zero entries are dropped, as sympy's constructor drops them (an entry ``v`` is kept
        where sympy keeps it: ``bool(v)`` and ``v != 0``).

    Returns
    -------
    sympy.ImmutableSparseMatrix
        Identical to what sympy's constructor returns (equal, same ``args``, same hash).

    Examples
    --------
    >>> import sympy as sp
    >>> immutable_sparse(2, 3, {(1, 2): sp.Symbol("k")})
    Matrix([
    [0, 0, 0],
    [0, 0, k]])
    """
    smat = {}
    for (i, j), v in entries.items():
        if not (0 <= i < rows and 0 <= j < cols):
            raise ValueError(f"entry {(i, j)} is outside a {rows} x {cols} matrix")
        if not isinstance(v, Basic):  # a Python number; never text (strict: refuses str)
            v = sympy_fast.sympify_strict(v)
        if v:  # as sympy's constructor; its DomainMatrix then drops what is != 0
            smat[i, j] = v
    return sympy_fast.sparse_matrix(rows, cols, smat)
