"""The private sympy parts that make lgraph's sums, products and sparse matrices fast, guarded.

:mod:`lgraph.formulation.canonical`, :mod:`lgraph.equations.linear` and
:mod:`lgraph.equations.sparse_sympy` build sympy's trees directly where the result is known in
advance, through parts of sympy that are not its public interface (``_addsort``, ``_mulsort``,
``Add._from_args``, ``Mul._from_args``, ``Mul._new_rawargs``, ``_node_count``,
``ImmutableSparseMatrix._smat_to_DomainMatrix`` and ``Basic.__new__`` of ``Dict`` and
``ImmutableSparseMatrix``). A sympy release may rename or change them, so this module is the
one place that imports them, inside ``try``, and checks once, at import, that the fast
constructors build what the public ones build on a small reference (a few sums, products and
a sparse matrix: the same type, ``args`` and hash). Where a part is missing or builds
something else, the flag of its group is false, every fast path of the group goes to the
public constructor (``sympy.Add(*terms)``, ``sympy.Mul(*factors)``,
``sympy.ImmutableSparseMatrix(rows, cols, entries)``) and one ``logging`` debug line says why:
lgraph is then slower on large models, never wrong, and ``import lgraph`` keeps working.

Flags (read at every call by the users, so a test may switch them off):

- :data:`TREES`: :func:`add_sorted`, :func:`mul_sorted` and :func:`mul_raw` are sympy's own.
- :data:`SPARSE`: :func:`sparse_matrix` assembles sympy's own matrix.

Examples
--------
>>> import sympy as sp
>>> from lgraph.equations import sympy_fast
>>> x, y = sp.symbols("x y")
>>> sympy_fast.add_sorted([y, x], sp.Integer(2)) == sp.Add(2, x, y)
True
>>> sympy_fast.sparse_matrix(2, 2, {(1, 0): x}) == sp.ImmutableSparseMatrix(2, 2, {(1, 0): x})
True
"""

from __future__ import annotations

import logging

import sympy as sp

__all__ = ["SPARSE", "TREES", "add_sorted", "mul_raw", "mul_sorted", "sparse_matrix",
           "sympify_strict"]

_log = logging.getLogger(__name__)
_ZERO, _ONE = sp.S.Zero, sp.S.One

try:  # the parts of sympy's Add and Mul constructors used (sympy >= 1.9)
    from sympy.core.add import _addsort
    from sympy.core.mul import _mulsort

    _add_from_args, _mul_from_args = sp.Add._from_args, sp.Mul._from_args
    _new_rawargs = sp.Mul._new_rawargs
    _trees_missing = ""
except (ImportError, AttributeError) as exc:
    _trees_missing = f"{type(exc).__name__}: {exc}"

try:  # the parts of sympy's ImmutableSparseMatrix constructor used (sympy >= 1.9)
    from sympy.core.basic import Basic
    from sympy.core.sorting import _node_count

    _to_rep = sp.ImmutableSparseMatrix._smat_to_DomainMatrix
    if not callable(_to_rep) or not hasattr(sp.ImmutableSparseMatrix, "_fromrep"):
        raise AttributeError("ImmutableSparseMatrix._smat_to_DomainMatrix or _fromrep")
    _sparse_missing = ""
except (ImportError, AttributeError) as exc:
    _sparse_missing = f"{type(exc).__name__}: {exc}"

try:
    from sympy.core.sympify import _sympify as _strict
except ImportError:  # pragma: no cover - a reorganised sympy
    def _strict(v):
        return sp.sympify(v, strict=True)


def sympify_strict(v) -> sp.Basic:
    """``sympy.sympify(v, strict=True)`` (a number or sympy object; text is refused)."""
    return _strict(v)


def add_sorted(terms: list, coeff: sp.Expr) -> sp.Expr:
    """``sympy.Add(coeff, *terms)`` for terms no two of which combine, none a number or a sum;
    ``terms`` is sorted in place."""
    if not TREES:
        return sp.Add(coeff, *terms)
    _addsort(terms)
    if coeff is not _ZERO:
        terms.insert(0, coeff)
    return _add_from_args(terms, True)


def mul_sorted(factors: list, coeff: sp.Expr) -> sp.Expr:
    """``sympy.Mul(coeff, *factors)`` for commutative factors no two of which combine, none a
    number or a product, and no sum next to a number; ``factors`` is sorted in place."""
    if not TREES:
        return sp.Mul(coeff, *factors)
    _mulsort(factors)
    if coeff is not _ONE:
        factors.insert(0, coeff)
    return _mul_from_args(factors, True)


def mul_raw(like: sp.Mul, args: tuple) -> sp.Mul:
    """The product of ``args`` as they stand (no evaluation), commutative as ``like``."""
    if not TREES:
        return sp.Mul(*args, evaluate=False)
    return _new_rawargs(like, *args)


def _first(pair):
    return pair[0]


def sparse_matrix(rows: int, cols: int, smat: dict) -> sp.ImmutableSparseMatrix:
    """``sympy.ImmutableSparseMatrix(rows, cols, smat)`` for ``smat`` of nonzero sympy
    entries at valid positions, without the constructor's sort by full sort keys.

    sympy's constructor: ``rep = _smat_to_DomainMatrix(...)``, then ``_fromrep(rep)`` builds
    ``Basic.__new__(cls, Integer(rows), Integer(cols), Dict(rep.to_sympy().to_dok()))``,
    ``Dict`` ordering its items with ``sympy.ordered``: by node count, ties by
    ``default_sort_key``, whose first distinct component is the position. The same order is
    reached here by a stable sort on the node count of entries already in position order.
    """
    if not SPARSE:
        return sp.ImmutableSparseMatrix(rows, cols, smat)
    rep = _to_rep(rows, cols, smat)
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
    keyed.sort(key=_first)
    items = [item for _, item in keyed]
    d = Basic.__new__(sp.Dict, *items)
    d.elements = frozenset(items)
    d._dict = dict(items)
    obj = Basic.__new__(sp.ImmutableSparseMatrix, sp.Integer(rows), sp.Integer(cols), d)
    obj._rows, obj._cols, obj._rep = rows, cols, rep
    return obj


def _identical(got, want) -> bool:
    return (type(got) is type(want) and got == want and got.args == want.args
            and hash(got) == hash(want))


def _check_trees() -> str:
    """Why the fast sums and products differ from sympy's on the reference ("" if they agree)."""
    x, y, z = sp.symbols("x y z")
    half, two = sp.Rational(1, 2), sp.Float(2.5)
    sums = [([y, x], _ZERO), ([z, two * x * y, -y], sp.Integer(3)), ([sp.sin(x), y**2, x], half)]
    products = [([y, x], _ONE), ([z**-1, x, y + 1], _ONE), ([y, x**2, z], two)]
    for terms, c in sums:
        if not _identical(add_sorted(list(terms), c), sp.Add(c, *terms)):
            return f"Add of {terms} and {c}"
    for factors, c in products:
        if not _identical(mul_sorted(list(factors), c), sp.Mul(c, *factors)):
            return f"Mul of {factors} and {c}"
    raw = mul_raw(x * y, (two, x, y))
    if not _identical(raw, sp.Mul(two, x, y)) or raw.is_commutative is not True:
        return "Mul._new_rawargs"
    return ""


def _check_sparse() -> str:
    """Why the fast sparse matrix differs from sympy's on the reference ("" if it agrees)."""
    x, y = sp.symbols("x y")
    smat = {(0, 0): -1 / (x * y), (1, 0): x, (0, 2): sp.Float(1.5), (1, 1): x + 2 * y,
            (1, 2): sp.Integer(3)}
    got, want = sparse_matrix(2, 3, smat), sp.ImmutableSparseMatrix(2, 3, smat)
    if not (_identical(got, want) and got._rep == want._rep
            and got.args[2]._dict == want.args[2]._dict):
        return "ImmutableSparseMatrix of a 2 x 3 reference"
    return ""


def _guard(missing: str, check) -> bool:
    """Whether a group's fast path may be used: its parts import and pass ``check``."""
    if missing:
        why = f"a private part is missing ({missing})"
    else:
        try:
            why = check()
        except Exception as exc:  # any failure of a private part: do not use it
            why = f"{type(exc).__name__}: {exc}"
        why = why and f"the fast constructor builds another tree ({why})"
    if why:
        _log.debug("sympy %s: %s; using the public sympy constructors (%s)",
                   sp.__version__, why, check.__name__.removeprefix("_check_"))
        return False
    return True


TREES: bool = True
SPARSE: bool = True
TREES = _guard(_trees_missing, _check_trees)
SPARSE = _guard(_sparse_missing, _check_sparse)
