"""Bad input: every ill-posed graph raises one lgraph error that names every problem.

Topology problems can only be seen on the whole graph, so ``validate()`` (and ``formulate()``)
must raise exactly one :class:`~lgraph.errors.TopologyError` listing them all. Element problems
may be caught when the element is added or at ``validate()``; either way each must raise an
:class:`~lgraph.errors.ElementError` naming the element, and a netlist with several bad elements
must raise one error listing all of them. No raw sympy/networkx exception may escape.
"""

from __future__ import annotations

import pytest

import lgraph
from lgraph.errors import ElementError, LGraphError, TopologyError

GND = "ground"


def _raises_once(call, family):
    """Run ``call``; it must raise ``family`` (an LGraphError); return its problems."""
    try:
        call()
    except LGraphError as exc:
        assert type(exc) is family, f"expected {family.__name__}, got {type(exc).__name__}: {exc}"
        assert exc.problems and all(isinstance(p, str) for p in exc.problems)
        assert str(exc)
        return exc.problems
    except Exception as exc:  # pragma: no cover - the failure we are guarding against
        pytest.fail(f"raw {type(exc).__name__} escaped instead of an lgraph error: {exc}")
    pytest.fail(f"no {family.__name__} raised")


def _named(problems, *names):
    """True if one problem line names every one of ``names``."""
    return any(all(n in p for n in names) for p in problems)


def _topology(graph):
    """validate() and formulate() must both raise one TopologyError; return its problems."""
    problems = _raises_once(graph.validate, TopologyError)
    assert _raises_once(graph.formulate, TopologyError) == problems
    return problems


def _base(name="bad"):
    """A valid circuit on node ``a`` that bad elements are added beside."""
    g = lgraph.LinearGraph(name)
    g.add_across_source("Vs", "electrical", ("a", GND), "V_s")
    g.add_D("Rload", "electrical", ("a", GND), "R_load")
    return g


# ------------------------------------------------------------------------------ topology
def test_loop_of_across_sources():
    g = _base()
    g.add_across_source("Vloop1", "electrical", ("x", GND), "V_1")
    g.add_across_source("Vloop2", "electrical", ("x", "y"), "V_2")
    g.add_across_source("Vloop3", "electrical", ("y", GND), "V_3")
    problems = _topology(g)
    assert _named(problems, "Vloop1", "Vloop2", "Vloop3"), problems


def test_cutset_of_through_sources():
    g = _base()
    g.add_through_source("Icut1", "electrical", (GND, "c"), "I_1")
    g.add_through_source("Icut2", "electrical", ("c", "d"), "I_2")
    g.add_D("Rd", "electrical", ("d", GND), "R_d")
    problems = _topology(g)
    assert _named(problems, "Icut1", "Icut2"), problems


def test_node_touching_two_domains():
    g = lgraph.LinearGraph("mixed")
    g.add_across_source("Vs", "electrical", ("mixed_node", GND), "V_s")
    g.add_D("Re", "electrical", ("mixed_node", GND), "R_e")
    g.add_across_source("Ps", "hydraulic", ("mixed_node", GND), "P_s")
    g.add_D("Rh", "hydraulic", ("mixed_node", GND), "R_h")
    problems = _topology(g)
    assert _named(problems, "mixed_node"), problems


def test_dangling_node():
    g = _base()
    g.add_D("Rdangle", "electrical", ("a", "loose_end"), "R_x")
    problems = _topology(g)
    assert _named(problems, "loose_end"), problems


def test_part_without_reference():
    g = _base()
    g.add_D("Rfloat", "electrical", ("fa", "fb"), "R_f")
    g.add_A("Cfloat", "electrical", ("fa", "fb"), "C_f")
    problems = _topology(g)
    assert any(n in p for p in problems for n in ("Rfloat", "Cfloat", "fa", "fb")), problems


def test_several_topology_problems_listed_together():
    g = _base()
    g.add_across_source("Vloop1", "electrical", ("x", GND), "V_1")
    g.add_across_source("Vloop2", "electrical", ("x", GND), "V_2")
    g.add_through_source("Icut1", "electrical", (GND, "c"), "I_1")
    g.add_through_source("Icut2", "electrical", ("c", "d"), "I_2")
    g.add_D("Rd", "electrical", ("d", GND), "R_d")
    g.add_D("Rdangle", "electrical", ("a", "loose_end"), "R_x")
    problems = _topology(g)
    assert len(problems) >= 3, problems
    assert _named(problems, "Vloop1", "Vloop2"), problems
    assert _named(problems, "Icut1", "Icut2"), problems
    assert _named(problems, "loose_end"), problems


def test_domain_and_reference_problems_listed_together():
    g = _base()
    g.add_D("Rmix", "electrical", ("mixed_node", GND), "R_m")
    g.add_A("Cmix", "hydraulic", ("mixed_node", GND), "C_m")
    g.add_D("Rfloat", "translational", ("fa", "fb"), "R_f")
    g.add_A("Mfloat", "translational", ("fa", "fb"), "M_f")
    problems = _topology(g)
    assert len(problems) >= 2, problems
    assert _named(problems, "mixed_node"), problems
    assert any(n in p for p in problems for n in ("Rfloat", "Mfloat", "fa", "fb")), problems


def test_valid_graph_validates():
    g = _base("fine")
    g.add_A("C", "electrical", ("a", GND), "C")
    g.validate()  # no error


# ------------------------------------------------------------------------------ elements
def _element_problems(*steps):
    """Apply builder steps beside a valid circuit and collect every ElementError problem.

    A bad element may be refused when added (one ElementError per step) or accepted and
    reported by ``validate()`` (one ElementError for all); any other error fails the test.
    """
    g = _base()
    problems = []
    for step in steps:
        try:
            step(g)
        except LGraphError as exc:
            assert type(exc) is ElementError, f"{type(exc).__name__}: {exc}"
            problems += exc.problems
        except Exception as exc:
            pytest.fail(f"raw {type(exc).__name__} escaped from the builder: {exc}")
    try:
        g.validate()
    except LGraphError as exc:
        assert type(exc) is ElementError, f"{type(exc).__name__}: {exc}"
        problems += exc.problems
    except Exception as exc:
        pytest.fail(f"raw {type(exc).__name__} escaped from validate(): {exc}")
    assert problems, "no ElementError raised"
    return problems


def test_duplicate_names():
    problems = _element_problems(
        lambda g: g.add_D("Rdup", "electrical", ("a", GND), 5.0),
        lambda g: g.add_D("Rdup", "electrical", ("a", GND), 7.0),
        lambda g: g.add_A("Vs", "electrical", ("a", GND), 1e-6),  # clashes with the source
    )
    assert _named(problems, "Rdup") and _named(problems, "Vs"), problems


def test_unknown_kind():
    problems = _element_problems(
        lambda g: g.add_element("X1", "capacitor", "electrical", ("a", GND), 1e-6),
        lambda g: g.add_element("X2", "Z", "electrical", ("a", GND), 1.0),
    )
    assert _named(problems, "X1", "capacitor") and _named(problems, "X2"), problems


@pytest.mark.parametrize(
    ("kind", "value"),
    [("A", 0), ("A", -1e-6), ("T", 0), ("T", -2e-3), ("D", 0), ("D", -5.0), ("A", 0.0)],
)
def test_non_physical_number(kind, value):
    problems = _element_problems(
        lambda g: g.add_element("Xbad", kind, "electrical", ("a", GND), value)
    )
    assert _named(problems, "Xbad"), problems


def test_several_non_physical_values_all_named():
    problems = _element_problems(
        lambda g: g.add_A("Czero", "electrical", ("a", GND), 0),
        lambda g: g.add_T("Lneg", "electrical", ("a", GND), -1e-3),
        lambda g: g.add_D("Rneg", "electrical", ("a", GND), -50.0),
    )
    for n in ("Czero", "Lneg", "Rneg"):
        assert _named(problems, n), (n, problems)


def test_malformed_expressions():
    problems = _element_problems(
        lambda g: g.add_A("Cbad", "electrical", ("a", GND), "2*/C"),
        lambda g: g.add_D("Rlaw", "electrical", ("a", GND), law="C_R*through*Abs(through"),
        lambda g: g.add_D("Radm", "electrical", ("a", GND), admittance="G*sqrt(across))"),
        lambda g: g.add_through_source("Ibad", "electrical", (GND, "a"), "I_s +* 3"),
    )
    for n in ("Cbad", "Rlaw", "Radm", "Ibad"):
        assert _named(problems, n), (n, problems)


# ------------------------------------------------------------------------------ netlists
def _netlist(elements):
    base = [
        {"name": "Vs", "kind": "across_source", "domain": "electrical", "nodes": ["a", GND],
         "value": "V_s"},
        {"name": "Rload", "kind": "D", "domain": "electrical", "nodes": ["a", GND],
         "value": "R_load"},
    ]
    return {"name": "bad", "element": base + elements}


def _parse_problems(elements, family):
    from lgraph.io import netlist

    return _raises_once(lambda: netlist.parse(_netlist(elements)).graph.validate(), family)


def _el(name, kind, value, **extra):
    return {"name": name, "kind": kind, "domain": "electrical", "nodes": ["a", GND],
            "value": value, **extra}


def test_netlist_lists_every_element_problem_once():
    problems = _parse_problems(
        [_el("Czero", "A", 0), _el("Lneg", "T", -1e-3), _el("Rneg", "D", -50.0)], ElementError
    )
    for n in ("Czero", "Lneg", "Rneg"):
        assert _named(problems, n), (n, problems)


def test_netlist_lists_names_kinds_and_expressions_once():
    problems = _parse_problems(
        [_el("Rdup", "D", 5.0), _el("Rdup", "D", 7.0), _el("X1", "capacitor", 1e-6),
         _el("Cbad", "A", "2*/C")],
        ElementError,
    )
    for n in ("Rdup", "X1", "Cbad"):
        assert _named(problems, n), (n, problems)


def test_netlist_topology_problems_once():
    elements = [
        {"name": "Vloop1", "kind": "across_source", "domain": "electrical", "nodes": ["x", GND],
         "value": "V_1"},
        {"name": "Vloop2", "kind": "across_source", "domain": "electrical", "nodes": ["x", GND],
         "value": "V_2"},
        {"name": "Rdangle", "kind": "D", "domain": "electrical", "nodes": ["a", "loose_end"],
         "value": "R_x"},
    ]
    problems = _parse_problems(elements, TopologyError)
    assert _named(problems, "Vloop1", "Vloop2") and _named(problems, "loose_end"), problems
