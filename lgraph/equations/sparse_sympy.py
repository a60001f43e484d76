"""``sympy.ImmutableSparseMatrix`` built from its non-zero entries in time linear in their number.

sympy's own constructor orders the entries of the matrix's ``Dict`` argument with
``sympy.ordered``, whose tie-breaker computes the full ``default_sort_key`` of every entry (its
expression included): for the matrices of a model with 10,000 states that is most of the cost
of ``to_matrices()``. The order it settles on is known in advance: entries grouped by node count
(``sympy.core.sorting._nodes``, which counts a ``Tuple`` with
``_node_count``) and, within a group, by position ``(row, column)``, because the
positions are distinct and come first in the sort key. :func:`immutable_sparse` sorts by exactly
that and assembles the same object sympy would (same arguments in the same order, so the same
hash, the same internal ``DomainMatrix``); with a sympy whose internals differ from the ones
relied upon, it falls back to the plain constructor.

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
from sympy.core.sympify import _sympify

__all__ = ["immutable_sparse"]

try:  # the pieces of sympy's constructor used below (sympy >= 1.9)
    from sympy.core.sorting import _node_count

    _CLS = sp.ImmutableSparseMatrix
    _TO_REP = _CLS._smat_to_DomainMatrix
    _FAST = callable(_TO_REP) and hasattr(_CLS, "_fromrep")
except (ImportError, AttributeError):  # pragma: no cover - older or reorganised sympy
    _FAST = False


def _first(pair):
    return pair[0]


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
            v = _sympify(v)
        if v:  # as sympy's constructor; its DomainMatrix then drops what is != 0
            smat[i, j] = v
    if not _FAST:  # pragma: no cover
        return sp.ImmutableSparseMatrix(rows, cols, smat)
    # sympy: rep = _smat_to_DomainMatrix(...); _fromrep(rep) builds
    # Basic.__new__(cls, Integer(rows), Integer(cols), Dict(rep.to_sympy().to_dok()))
    rep = _TO_REP(rows, cols, smat)
    dok = rep.to_sympy().to_dok()
    Tup, Int = sp.Tuple, sp.Integer
    columns: dict[int, sp.Integer] = {}
    keyed = []
    row, zi = None, None
    for i, j in sorted(dok):
        if i != row:
            row, zi = i, Int(i)
        zj = columns.get(j)
        if zj is None:
            zj = columns[j] = Int(j)
        v = dok[i, j]
        # _nodes of the item Tuple((i, j), v) is 4 + _node_count(v)
        keyed.append((_node_count(v), Tup(Tup(zi, zj, sympify=False), v, sympify=False)))
    # Dict sorts its items with sympy.ordered: by _nodes, then (ties) by default_sort_key,
    # whose first distinct component here is the position; the sort is stable, and the
    # entries are in position order already
    keyed.sort(key=_first)
    items = [item for _, item in keyed]
    d = Basic.__new__(sp.Dict, *items)
    d.elements = frozenset(items)
    d._dict = dict(items)
    obj = Basic.__new__(_CLS, sp.Integer(rows), sp.Integer(cols), d)
    obj._rows, obj._cols, obj._rep = rows, cols, rep
    return obj
