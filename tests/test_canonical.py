"""The fast sum and product constructors build exactly sympy's trees.

``lgraph.formulation.canonical.add``/``mul``/``inverse``/``replace`` replace ``sympy.Add``,
``sympy.Mul``,
``sympy.Pow(x, -1)`` and ``xreplace`` in the formulation; the equations must not change in the
least, so every result is compared with sympy's own, tree for tree (``srepr`` and the argument
tuples), on random arguments of every form (plain ones built directly, the others handed to
sympy).
"""

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from lgraph.formulation import canonical

x, y, z = sp.symbols("x y z")
d = sp.Dummy("d")
k = sp.Symbol("k", positive=True)
SYMBOLS = [x, y, z, d, k]

finite = st.one_of(
    st.integers(-3, 3).map(sp.Integer),
    st.tuples(st.integers(-5, 5), st.integers(1, 4)).map(lambda pq: sp.Rational(*pq)),
    st.floats(allow_nan=False, allow_infinity=False, width=64).map(sp.Float),
    st.sampled_from([sp.Float(0.0), sp.Float(1.0), sp.Float(-1.0), sp.Float("0.1", 30)]),
)
numbers = st.one_of(finite, st.sampled_from([sp.oo, -sp.oo, sp.zoo, sp.nan, sp.pi, sp.I]))
symbols = st.sampled_from(SYMBOLS)


@st.composite
def atoms(draw):
    return draw(st.one_of(symbols, numbers, st.builds(sp.sin, symbols),
                          st.builds(sp.exp, symbols)))


@st.composite
def sums(draw, depth=1):
    return sp.Add(*draw(st.lists(terms(depth - 1) if depth > 0 else atoms(), min_size=2,
                                 max_size=4)))


@st.composite
def products(draw, depth=1):
    return sp.Mul(*draw(st.lists(factors(depth - 1) if depth > 0 else atoms(), min_size=2,
                                 max_size=4)))


@st.composite
def powers(draw):
    base = draw(st.one_of(symbols, sums(0), numbers))
    e = draw(st.sampled_from([sp.S.NegativeOne, sp.Integer(2), sp.Rational(1, 2),
                              sp.Rational(-3, 2), y, sp.Float(0.5)]))
    return sp.Pow(base, e)


@st.composite
def unevaluated(draw):
    """The forms the number insertion builds: ``c*(sum)`` and ``c*(a*(sum))`` unevaluated."""
    c = draw(finite)
    s = sp.Add(*draw(st.lists(symbols, min_size=2, max_size=3, unique=True)))
    inner = draw(st.sampled_from([s, sp.Mul(sp.Pow(z, -1), s, evaluate=False)]))
    return sp.Mul(c, inner, evaluate=False)


def terms(depth=1):
    return st.one_of(atoms(), products(depth) if depth > 0 else atoms(), powers(),
                     unevaluated(), sums(0) if depth > 0 else atoms())


def factors(depth=1):
    return st.one_of(atoms(), powers(), sums(0), unevaluated(),
                     products(depth) if depth > 0 else atoms())


def same_tree(a, b) -> bool:
    """The same tree: types, arguments (in order) and flags all the way down (``==`` alone
    compares the hashable content, which is the arguments for a compound)."""
    if type(a) is not type(b) or a != b:
        return False
    if a.is_commutative != b.is_commutative:
        return False
    return all(same_tree(p, q) for p, q in zip(a.args, b.args, strict=True))


def show(*exprs) -> str:
    out = []
    for e in exprs:
        try:
            out.append(sp.srepr(e))
        except TypeError:  # sympy cannot print some products with nan
            out.append(repr(type(e)))
    return "\n".join(out)


@pytest.mark.slow
@settings(max_examples=1500, deadline=None)
@given(st.lists(terms(), max_size=6))
def test_add_builds_sympys_sum(args):
    want = sp.Add(*args)
    got = canonical.add(list(args))
    assert same_tree(got, want), show(args, got, want)


@pytest.mark.slow
@settings(max_examples=1500, deadline=None)
@given(st.lists(factors(), max_size=6))
def test_mul_builds_sympys_product(args):
    want = sp.Mul(*args)
    got = canonical.mul(list(args))
    assert same_tree(got, want), show(args, got, want)


def test_plain_forms_take_the_direct_path(monkeypatch):
    """The forms a formulation builds by the thousand do not reach sympy's flatten (the
    point of the module), and still give sympy's trees."""
    f = sp.Float(2.5e-7)
    cases_add = [[x, -y, z], [x, sp.Mul(-f, y), d], [sp.Mul(f, x, y), -z],
                 [x + y, -z], [f, x, -y]]
    cases_mul = [[x - y, sp.Pow(d, -1)], [-1, d, x], [f, x], [sp.Mul(-1, d), x, sp.Pow(y, -1)]]
    want_add = [sp.Add(*c) for c in cases_add]
    want_mul = [sp.Mul(*c) for c in cases_mul]

    def refuse(*args, **kwargs):  # pragma: no cover - reached only on a regression
        raise AssertionError("flatten called")

    monkeypatch.setattr(sp.Add, "flatten", classmethod(refuse))
    monkeypatch.setattr(sp.Mul, "flatten", classmethod(refuse))
    got_add = [canonical.add(list(c)) for c in cases_add]
    got_mul = [canonical.mul([sp.sympify(a) for a in c]) for c in cases_mul]
    monkeypatch.undo()
    for g, w in zip(got_add + got_mul, want_add + want_mul, strict=True):
        assert same_tree(g, w), (g, w)


@settings(max_examples=500, deadline=None)
@given(st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64).map(sp.Float),
    st.sampled_from([sp.Float("-3.3", 40), sp.Float("1e-300"), sp.Float("7", 15)]),
    numbers, symbols, sums(0)))
def test_inverse_is_pow_minus_one(v):
    assert same_tree(canonical.inverse(v), sp.Pow(v, -1))


@settings(max_examples=500, deadline=None)
@given(st.lists(st.one_of(terms(), factors()), min_size=1, max_size=3),
       st.dictionaries(symbols, st.one_of(numbers, symbols, sums(0), products(0)),
                       max_size=3))
def test_replace_is_xreplace(parts, rule):
    memo: dict = {}
    exprs = [sp.Add(*parts), sp.Mul(*parts), *parts]
    for e in exprs:  # one memo for several expressions, as the formulation shares it
        assert same_tree(canonical.replace(e, rule, memo), e.xreplace(rule))
