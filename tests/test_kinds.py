"""Element kinds are an enumeration that stays a string for users and netlists."""

from __future__ import annotations

import json
import pickle

import pytest
import sympy as sp

import lgraph
from lgraph import KINDS, Kind
from lgraph.formulation.tree import PREFERABLE_KINDS
from lgraph.graph.elements import Edge, Element
from lgraph.io import netlist

EL = "electrical"


def rc(kind_a="across_source", kind_r="D", kind_c="A"):
    g = lgraph.LinearGraph("rc")
    g.add_element("Vs", kind_a, EL, ("a", "ground"), "V_s")
    g.add_element("R", kind_r, EL, ("a", "b"), "R")
    g.add_element("C", kind_c, EL, ("b", "ground"), "C")
    return g


def test_kinds_equal_their_strings():
    assert [str(k) for k in KINDS] == ["A", "T", "D", "across_source", "through_source",
                                       "transformer", "gyrator"]
    for k in KINDS:
        assert k == k.value and Kind(k.value) is k and Kind.parse(k.value) is k
        assert hash(k) == hash(k.value) and {k.value: 1}[k] == 1
        assert f"{k}" == k.value and repr(k) == repr(k.value)
        assert json.loads(json.dumps({"kind": k})) == {"kind": k.value}
        assert pickle.loads(pickle.dumps(k)) is k
    assert Kind.parse("resistor") is None and Kind.parse(3) is None


def test_string_and_enum_kinds_build_the_same_graph():
    by_string, by_enum = rc(), rc(Kind.ACROSS_SOURCE, Kind.D, Kind.A)
    assert by_string.elements == by_enum.elements
    assert by_string.formulate() == by_enum.formulate()
    el = by_string.element("C")
    assert el.kind is Kind.A and el.kind == "A" and el.edge.kind is Kind.A
    assert by_string.to_netlist() == by_enum.to_netlist()
    assert 'kind = "across_source"' in by_string.to_netlist()


def test_directly_made_elements_and_edges_get_a_kind():
    a, f = sp.symbols("V_X I_X")
    edge = Edge("X", "X", "D", None, lgraph.DOMAINS["electrical"], "a", "b", a, f)
    assert edge.kind is Kind.D
    assert Element("X", "D", (edge,), sp.Integer(5)).kind is Kind.D
    with pytest.raises(ValueError, match=r"unknown element kind 'R'.*across_source"):
        Element("X", "R", (edge,), sp.Integer(5))


def test_unknown_kind_is_named_with_every_allowed_kind():
    g = lgraph.LinearGraph()
    with pytest.raises(lgraph.ElementError, match=r"element 'X': unknown kind 'resistor'; use "
                       r"one of A, T, D, across_source, through_source, transformer, gyrator"):
        g.add_element("X", "resistor", EL, ("a", "ground"), 1.0)


def test_kinds_carry_law_value_and_tree_rule():
    assert Kind.A.law == "through = C d(across)/dt" and Kind.T.state == "through"
    assert Kind.GYRATOR.is_two_port and Kind.THROUGH_SOURCE.is_source
    assert (Kind.A.value_name, Kind.TRANSFORMER.value_name) == ("capacitance", "ratio")
    assert Kind.ACROSS_SOURCE.tree.placement == "branch"
    assert Kind.THROUGH_SOURCE.tree.placement == "link"
    assert set(PREFERABLE_KINDS) == {"A", "D", "T"}
    # the normal tree's order: across sources, A, two-ports, D, T, through sources
    order = sorted(KINDS, key=lambda k: k.tree.weight)
    assert order.index(Kind.A) < order.index(Kind.D) < order.index(Kind.T)
    for k in PREFERABLE_KINDS:  # a preference moves an element within its kind's rank only
        assert k.tree.first < k.tree.weight < k.tree.last
    assert Kind.A.tree.last < Kind.TRANSFORMER.tree.weight < Kind.D.tree.first
    assert Kind.D.tree.last < Kind.T.tree.first


def test_law_form_replaces_weight_codes():
    g = lgraph.LinearGraph()
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("Rl", "hydraulic", ("s", "a"), "R")
    g.add_D("Ri", "hydraulic", ("a", "b"), law="k*through**3")  # not inverted (a cube root)
    g.add_D("Rq", "hydraulic", ("b", "c"), law="k*through*Abs(through)")  # inverted exactly
    g.add_D("Ra", "hydraulic", ("c", "ground"), admittance="G*tanh(across)")
    forms = {el.name: el.law_form for el in g.elements}
    assert forms == {"Ps": None, "Rl": "both", "Ri": "impedance", "Rq": "both",
                     "Ra": "admittance"}
    tree = g.normal_tree()  # each law where it is explicit
    assert tree.is_branch("Ri") and not tree.is_branch("Ra")


def test_netlist_kind_strings_keep_working():
    nl = netlist.parse({"name": "n", "element": [
        {"name": "Vs", "kind": "across_source", "domain": EL, "nodes": ["a", "ground"],
         "value": "V_s"},
        {"name": "R", "kind": "D", "domain": EL, "nodes": ["a", "b"], "value": 2.0},
        {"name": "C", "kind": "A", "domain": EL, "nodes": ["b", "ground"], "value": 0.5},
    ]})
    assert [el.kind for el in nl.graph.elements] == ["across_source", "D", "A"]
    (got,), (want,) = nl.graph.formulate().rhs, rc().formulate().subs({"R": 2.0, "C": 0.5}).rhs
    assert sp.simplify(got - want) == 0


def test_draw_colours_are_found_by_string_or_kind():
    from lgraph.display.draw import KIND_COLOURS

    assert KIND_COLOURS["A"] == KIND_COLOURS[Kind.A] and set(KIND_COLOURS) == set(KINDS)
