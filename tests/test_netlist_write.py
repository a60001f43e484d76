"""Netlist writer: load -> write -> load gives the same graph and the same equations, for every
example netlist, the servo rig made of component kinds and every textbook graph; format_version."""

import inspect
import random
from pathlib import Path

import pytest
import sympy as sp

import lgraph
from lgraph.errors import NetlistError
from lgraph.io import netlist

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))


def _doubles(e):
    """Floats as doubles (a decimal read back from text may carry more mantissa bits)."""
    if not isinstance(e, sp.Basic):
        return e
    return e.xreplace({f: sp.Float(float(f)) for f in e.atoms(sp.Float)})


RNG = random.Random(12)


def _equal(x, y) -> bool:
    """Same expression: structurally, or (a canonical form may differ after reading text back)
    at random points of its symbols to 1e-11 relative."""
    x, y = _doubles(x), _doubles(y)
    if x == y:
        return True
    if x is None or y is None or x.free_symbols != y.free_symbols:
        return False
    for _ in range(4):
        point = {s: sp.Float(RNG.uniform(0.01, 0.05)) for s in x.free_symbols}
        vx, vy = complex(sp.N(x.xreplace(point), 30)), complex(sp.N(y.xreplace(point), 30))
        if abs(vx - vy) > 1e-11 * max(abs(vx), abs(vy), 1e-300):
            return False
    return True


def _same_equations(a, b):
    assert [s.name for s in a.states] == [s.name for s in b.states]
    assert [(s.element, s.variable) for s in a.states] == [(s.element, s.variable)
                                                            for s in b.states]
    assert a.inputs == b.inputs and set(a.parameters) == set(b.parameters)
    for x, y in zip(a.rhs, b.rhs, strict=True):
        assert _equal(x, y)
    assert [o.symbol for o in a.outputs] == [o.symbol for o in b.outputs]
    for x, y in zip(a.outputs, b.outputs, strict=True):
        assert _equal(x.expr, y.expr), x.symbol
    assert [blk.unknowns for blk in a.algebraic] == [blk.unknowns for blk in b.algebraic]
    for p, q in zip(a.algebraic, b.algebraic, strict=True):
        assert all(_equal(r, s) for r, s in zip(p.residuals, q.residuals, strict=True))


def _same_graph(g, h):
    assert [e.name for e in g.elements] == [e.name for e in h.elements]
    for x, y in zip(g.elements, h.elements, strict=True):
        assert (x.kind, x.edges) == (y.kind, y.edges)
        for attr in ("value", "law", "admittance"):
            assert _equal(getattr(x, attr), getattr(y, attr)), (x.name, attr)
    assert g.displacements == h.displacements
    assert g.declared_inputs == h.declared_inputs
    assert g.variable_names == h.variable_names
    assert g.tree_preferences == h.tree_preferences


def _round_trip(nl):
    text = nl.dumps()
    back = netlist.loads(text)
    _same_graph(nl.graph, back.graph)
    assert back.parameters == nl.parameters and back.name == nl.name
    assert back.description == nl.description
    _same_equations(nl.formulate(), back.formulate())
    # reading canonicalises expressions once (sympy distributes numeric factors); from then on
    # writing and reading is a fixed point
    again = back.dumps()
    assert netlist.loads(again).dumps() == again
    return back


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_netlists_round_trip(path):
    _round_trip(netlist.load(path))


def test_component_netlist_round_trips_as_primitive_elements():
    from test_components_netlist import RIG

    nl = netlist.loads(RIG)
    back = _round_trip(nl)
    # provenance is kept in the element descriptions
    text = nl.dumps()
    assert 'description = "from component hydraulic.Servovalve' in text
    assert all("." not in str(el.kind) for el in back.graph.elements)


def _textbook_graphs(monkeypatch):
    import test_textbook

    graphs = []
    real = lgraph.LinearGraph.formulate

    def recording(self, **kw):
        graphs.append(self)
        return real(self, **kw)

    monkeypatch.setattr(lgraph.LinearGraph, "formulate", recording)
    for name, fn in vars(test_textbook).items():
        if name.startswith("test_") and not inspect.signature(fn).parameters:
            fn()
    monkeypatch.undo()
    return graphs


def test_every_textbook_graph_round_trips(monkeypatch):
    graphs = _textbook_graphs(monkeypatch)
    assert len({id(g) for g in graphs}) >= 20
    seen = set()
    for g in graphs:
        if id(g) in seen:
            continue
        seen.add(id(g))
        back = netlist.loads(g.to_netlist())
        _same_graph(g, back.graph)
        _same_equations(g.formulate(), back.formulate())


def test_numbers_and_laws_read_back_exactly():
    g = lgraph.LinearGraph("odd numbers")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), 0.1 + 0.2)
    g.add_D("O", "hydraulic", ("s", "n"), law="(1/3)*through*Abs(through) + exp(1)*0")
    g.add_D("Q", "hydraulic", ("n", "m"), admittance=f"{1 / 3!r}*sign(across)*sqrt(Abs(across))")
    g.add_A("C", "hydraulic", ("m", "ground"), "E*x/3")  # E is a symbol, not Euler's number
    g.add_displacement("x", "hydraulic", ("m", "ground"))
    text = g.to_netlist(parameters={"E": 2.5e9})
    assert 'value = 0.30000000000000004' in text and '"E*x/3"' in text
    back = netlist.loads(text)
    _same_graph(g, back.graph)
    assert float(back.graph.element("Ps").value) == 0.1 + 0.2
    assert back.graph.element("C").value.free_symbols == {sp.Symbol("E"), sp.Symbol("x")}


def test_format_version():
    base = netlist.load(EXAMPLES[0]).dumps()
    assert base.startswith("format_version = 1\n")
    body = base.split("\n", 1)[1]
    for bad in ("2", "0", '"1"', "true", "1.5"):
        with pytest.raises(NetlistError, match=r"format_version = .* is not supported.*"
                                               r"format_version = 1"):
            netlist.loads(f"format_version = {bad}\n{body}")
    assert netlist.loads(body).graph.elements  # the key is optional


def _docs_netlist_example() -> str:
    text = (ROOT / "docs" / "netlist.md").read_text()
    return text.split("```toml\n", 1)[1].split("```", 1)[0]


def test_the_netlist_example_in_the_docs_is_a_valid_netlist():
    nl = netlist.loads(_docs_netlist_example(), source="docs/netlist.md")
    eqs = nl.formulate()
    assert [u.name for u in eqs.inputs] == ["P_s", "i_sv"]
    assert {s.name for s in eqs.states} == {"P_Ca", "v_M", "x_p"}
    assert {p.name for p in eqs.parameters} == {"K_v", "V_0", "A_p", "beta", "M"}
    # the chamber's flow balance, derived by hand: C(x) P' = Q_valve - P/R1 - A_p v
    P, v, x, i, Ps = sp.symbols("P_Ca v_M x_p i_sv P_s")
    Kv, V0, Ap, beta = sp.symbols("K_v V_0 A_p beta")
    q_valve = Kv * i * sp.sign(Ps - P) * sp.sqrt(sp.Abs(Ps - P))
    expected = (q_valve - P / 5.0e11 - Ap * v) * beta / (V0 + Ap * x)
    assert sp.simplify(eqs.derivative("P_Ca") - expected) == 0
    assert eqs.derivative("x_p") == v
    _round_trip(nl)


def test_names_and_tree_preferences_round_trip():
    g = lgraph.LinearGraph("series resistors")
    g.add_across_source("Ps", "hydraulic", ("s", "ground"), "P_s")
    g.add_D("Ra", "hydraulic", ("s", "m"), "R_a")
    g.add_D("Rb", "hydraulic", ("m", "n"), "R_b")
    g.add_A("C", "hydraulic", ("n", "ground"), "C")
    g.prefer_in_tree("Rb")
    g.prefer_as_link("Ra")
    g.name_variables({"P_C": "P_tank", "Q_Ra": "Q_in"})
    text = g.to_netlist()
    assert "[names]\nP_C = \"P_tank\"\nQ_Ra = \"Q_in\"\n" in text
    assert 'prefer_tree = ["Rb"]' in text and 'prefer_link = ["Ra"]' in text
    back = netlist.loads(text).graph
    _same_graph(g, back)
    assert back.normal_tree().branches == ("Ps", "Rb", "C")
    _same_equations(g.formulate(), back.formulate())
    assert back.formulate().states[0].name == "P_tank"

