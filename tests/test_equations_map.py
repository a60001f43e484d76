"""``StateEquations.map``: the one transform of equations reaches every field.

The fields are walked generically (``dataclasses.fields``, recursively into tuples, lists and
dicts), so that a field added later that ``map`` does not transform fails these tests.
"""

import dataclasses

import pytest
import sympy as sp

import lgraph
from lgraph.blocks.lowering import expand_definitions
from lgraph.expressions.functions import reg_signed_sqrt, signed_sqrt
from lgraph.numerics.symbolic import realify, regularized_equations

H = "hydraulic"

#: Fields that describe the graph the equations come from, not the equations themselves.
PROVENANCE = {"derivation"}
#: Names of the fields that hold symbols (transformed only with ``symbols=True``).
SYMBOL_FIELDS = {"symbol", "inputs", "input_derivatives", "parameters", "unknowns", "time"}


@pytest.fixture(scope="module")
def eqs():
    """Equations with every kind of field populated."""
    g = lgraph.LinearGraph("all")
    g.add_across_source("Ps", H, ("s", "ground"), "P_s")
    g.add_A("C0", H, ("s", "ground"), "C0")  # driven by the source: an input derivative
    g.define("G", "1/R", unit="m^3/(s Pa)", description="line conductance")
    g.add_D("R1", H, ("s", "m"), law="c1*through*Abs(through)")
    g.add_D("R2", H, ("m", "n"), admittance="G*sign(across)*sqrt(Abs(across))")
    g.add_A("C", H, ("n", "ground"), "C")
    e = g.formulate()
    assert e.states and e.rhs and e.inputs and e.input_derivatives and e.parameters
    assert e.algebraic and e.outputs and e.definitions and e.constraints
    return e


def leaves(obj, path=()):
    """``(path, sympy object)`` for every sympy object inside ``obj``; ``path`` names the
    fields (and positions) on the way."""
    if isinstance(obj, sp.Basic):
        yield path, obj
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            if f.name not in PROVENANCE:
                yield from leaves(getattr(obj, f.name), (*path, f.name))
    elif isinstance(obj, dict):
        for i, (k, v) in enumerate(obj.items()):
            yield from leaves(k, (*path, ("key", i)))
            yield from leaves(v, (*path, ("value", i)))
    elif isinstance(obj, (tuple, list, frozenset, set)):
        for i, v in enumerate(obj):
            yield from leaves(v, (*path, i))


def field_name(path):
    """The innermost field name on ``path``."""
    return next(p for p in reversed(path) if isinstance(p, str))


def test_map_with_symbols_leaves_no_old_symbol_anywhere(eqs):
    old = set().union(*(e.free_symbols for _, e in leaves(eqs)))
    assert len(old) > 10
    rep = {s: sp.Symbol(f"M_{s.name}") for s in old}
    mapped = eqs.map(lambda e: e.xreplace(rep), symbols=True)
    found = list(leaves(mapped))
    assert len(found) == len(list(leaves(eqs)))
    for path, e in found:
        stale = e.free_symbols & old
        assert not stale, f"field {path} was not transformed by map: {stale}"


def test_map_transforms_every_expression_and_no_symbol(eqs):
    M = sp.Function("M")
    mapped = eqs.map(M)
    before, after = list(leaves(eqs)), list(leaves(mapped))
    assert [p for p, _ in before] == [p for p, _ in after]
    wrapped = 0
    for (path, e), (_, m) in zip(before, after, strict=True):
        if field_name(path) in SYMBOL_FIELDS:
            assert m == e, f"symbol field {path} changed without symbols=True"
        else:
            assert m == M(e), f"expression field {path} was not transformed by map"
            wrapped += 1
    assert wrapped == len(eqs.expressions())
    seen = []
    eqs.map(lambda e: seen.append(e) or e)
    assert seen == list(eqs.expressions())


def test_derivation_and_graph_facts_are_kept(eqs):
    mapped = eqs.map(lambda e: e, symbols=True)
    assert mapped.derivation is eqs.derivation
    assert mapped.graph_symbols == eqs.graph_symbols and mapped.input_units == eqs.input_units
    assert mapped == eqs


def test_the_rewrites_reach_every_expression(eqs):
    G, R = sp.Symbol("G"), sp.Symbol("R")
    for expanded in (eqs.expand(), expand_definitions(eqs)):
        assert not expanded.definitions
        assert all(G not in e.free_symbols for _, e in leaves(expanded))
        assert any(R in e.free_symbols for e in expanded.rhs)
    subs = eqs.subs({"R": 2, "C": 3})
    assert all(not {R, sp.Symbol("C")} & e.free_symbols for _, e in leaves(subs))
    real, back = realify(eqs)
    assert all(s.is_real for _, e in leaves(real) for s in e.free_symbols if s in back)
    assert {str(s) for s in back.values()} >= {"G", "R", "C", "C0", "P_s", "P_s_dot", "t"}
    assert any(e.has(signed_sqrt) for b in eqs.algebraic for e in b.residuals)
    reg = regularized_equations(eqs, 1e3)
    assert not any(e.has(signed_sqrt) for e in reg.expressions())
    assert all(a.free_symbols <= set(eqs.parameters)  # only constant factors keep a sign
               for e in reg.expressions() for a in e.atoms(sp.sign))
    assert all(e.has(reg_signed_sqrt) for e in [*reg.rhs, *reg.algebraic[0].residuals])
