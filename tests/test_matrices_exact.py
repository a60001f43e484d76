"""The shortcuts that make symbolic ``to_matrices()`` fast build exactly what sympy builds.

- :func:`lgraph.equations.sparse_sympy.immutable_sparse` against ``sympy.ImmutableSparseMatrix``:
the same
  object (equal, same ``args`` in the same order, same hash, same internal ``DomainMatrix``
  and domain) for random shapes and entries (integers only, rationals only, floats including
  a float zero, symbols, products, sums, functions, derivatives).
- The product and sum helpers of :mod:`lgraph.equations.linear` against ``a * b``, ``sympy.Mul`` and
  ``sympy.Add`` on random factors (rationals, floats, symbols with and without assumptions,
  non-commutative symbols, dummies, powers with integer and fractional exponents, repeated
  bases, sums, functions).
- ``to_matrices()`` of RLC ladders and fluid lines with symbolic parameters against the
  matrices differentiated independently (``d f_i / d v_j``): identical entries, not only
  equal ones, in identical sparse matrices.
"""

from __future__ import annotations

import dataclasses
import gc

import pytest
import sympy as sp
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from test_sparse_matrices import NAMES, _line, reference

import lgraph
from lgraph.equations.linear import _product, _sum, _times
from lgraph.equations.sparse_sympy import immutable_sparse
from lgraph.errors import FormulationError

SYMBOLS = [*sp.symbols("a b c x y R1 R10 R2 L_1 C_k I_L1 V_C1"), sp.Symbol("p", positive=True),
           sp.Symbol("q", real=True), sp.Symbol("n", commutative=False), sp.Dummy("d")]
NUMBERS = [sp.S.Zero, sp.S.One, sp.S.NegativeOne, sp.Integer(2), sp.Integer(-3), sp.S.Half,
           sp.Rational(-2, 3), sp.Float(2.5), sp.Float(1.0), sp.Float(0.0), sp.pi, sp.I]
EXPONENTS = [-1, 2, -2, 3, sp.S.Half, -sp.S.Half]

symbols = st.sampled_from([s for s in SYMBOLS if s.is_commutative])
atoms = st.one_of(st.sampled_from(NUMBERS), st.sampled_from(SYMBOLS))
powers = st.builds(lambda s, e: s**e, st.sampled_from(SYMBOLS), st.sampled_from(EXPONENTS))
others = st.one_of(
    st.builds(lambda s: s + 1, symbols), st.builds(sp.sin, symbols),
    st.builds(lambda s: 2 * s + 2, symbols), st.just(sp.sqrt(2)),
    st.builds(lambda s: sp.Derivative(sp.Function("f")(s), s), symbols))
factors = st.one_of(atoms, atoms, powers, powers, others)
products = st.builds(lambda fs: sp.Mul(*fs), st.lists(factors, min_size=1, max_size=4))


def same(got, want) -> bool:
    return (type(got) is type(want) and got == want and got.args == want.args
            and hash(got) == hash(want))


entries = st.one_of(
    st.integers(-3, 3).map(sp.Integer),
    st.builds(sp.Rational, st.integers(-3, 3), st.integers(1, 4)),
    st.sampled_from([sp.Float(0.0), sp.Float(1.5), sp.Float(-2.0)]),
    products, st.builds(lambda a, b: a + b, products, products))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(shape=st.tuples(st.integers(0, 9), st.integers(0, 9)), data=st.data(),
       kind=st.sampled_from(["integer", "rational", "any"]))
def test_immutable_sparse_is_sympys(shape, data, kind):
    rows, cols = shape
    values = {"integer": st.integers(-2, 2).map(sp.Integer),
              "rational": st.builds(sp.Rational, st.integers(-2, 2), st.integers(1, 3)),
              "any": entries}[kind]
    positions = st.tuples(st.integers(0, max(rows - 1, 0)), st.integers(0, max(cols - 1, 0)))
    d = data.draw(st.dictionaries(positions, values, max_size=rows * cols)) if rows * cols else {}
    got, want = immutable_sparse(rows, cols, d), sp.ImmutableSparseMatrix(rows, cols, d)
    assert same(got, want)
    assert got.shape == want.shape and got.todok() == want.todok()
    assert got._rep == want._rep and got._rep.domain == want._rep.domain
    assert got.args[2]._dict == want.args[2]._dict
    assert got.args[2].elements == want.args[2].elements
    assert same(got + want, want + want) and same(got.T, want.T)


def test_immutable_sparse_takes_numbers_and_refuses_outside_entries():
    k = sp.Symbol("k")
    m = immutable_sparse(2, 2, {(0, 0): 2, (1, 1): k, (0, 1): 0})
    assert same(m, sp.ImmutableSparseMatrix(2, 2, {(0, 0): 2, (1, 1): k}))
    with pytest.raises(ValueError, match=r"\(2, 0\) is outside a 2 x 2 matrix"):
        immutable_sparse(2, 2, {(2, 0): k})


@settings(max_examples=400, deadline=None)
@given(a=products, b=products, fs=st.lists(factors, min_size=1, max_size=4),
       ts=st.lists(products, max_size=3))
@example(a=sp.S.One, b=sp.Float(0.0), fs=[sp.Float(0.0)], ts=[])  # 1 * 0.0 is Integer 0
@example(a=sp.Float(0.0), b=sp.S.NegativeOne, fs=[sp.S.One], ts=[sp.Float(0.0)])
def test_products_and_sums_are_sympys(a, b, fs, ts):
    assert same(_times(a, b), a * b)
    assert same(_product(fs), sp.Mul(*fs))
    assert same(_sum(ts), sp.Add(*ts))


def _ladder(states: int) -> lgraph.StateEquations:
    g = lgraph.LinearGraph(f"ladder {states}")
    g.add_across_source("Vs", "electrical", ("n0", "ground"), sp.Symbol("V_s"))
    for k in range(1, states // 2 + 1):
        g.add_D(f"R{k}", "electrical", (f"n{k - 1}", f"a{k}"), sp.Symbol(f"R{k}"))
        g.add_T(f"L{k}", "electrical", (f"a{k}", f"n{k}"), sp.Symbol(f"L{k}"))
        g.add_A(f"C{k}", "electrical", (f"n{k}", "ground"), sp.Symbol(f"C{k}"))
    return g.formulate()


@pytest.mark.parametrize("eqs", [_ladder(60), _line(25, False)], ids=["ladder", "line"])
def test_symbolic_matrices_identical_to_differentiated(eqs):
    ref = reference(eqs)
    m = eqs.to_matrices()
    for k in NAMES:
        got, want = getattr(m, k), sp.ImmutableSparseMatrix(ref[k])
        assert isinstance(got, sp.ImmutableSparseMatrix), k
        assert same(got, want), k
    assert m.A.nnz() == 5 * (eqs.order // 2) - 2  # 5 per rung but the two ends


def test_collector_state_restored():
    eqs = _ladder(6)
    assert gc.isenabled()
    eqs.to_matrices()
    assert gc.isenabled()
    gc.disable()
    try:
        eqs.to_matrices()
        assert not gc.isenabled()
    finally:
        gc.enable()
    x = eqs.state_symbols[0]
    bad = dataclasses.replace(eqs, rhs=(x**2, *eqs.rhs[1:]))
    with pytest.raises(FormulationError, match="not linear"):
        bad.to_matrices()
    assert gc.isenabled()
